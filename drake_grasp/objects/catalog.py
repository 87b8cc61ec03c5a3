"""The built-in objects: the six HFTS evaluation objects and three primitives.

Masses of the six paper objects are the empty weights of HFTS Fig. 15 ("Weight", in
grams): bottle1 34 g, bottle2 39 g, jug 112 g, rivella 24 g, milk 34 g, spray 63 g. The
paper gives no dimensions (only photographs, Fig. 12), so the sizes below are our
estimates of typical real products of each kind, chosen to be graspable by an Allegro
hand (fingertip radius 12 mm, span about 0.2 m). The primitives' sizes and masses are
ours. All lengths in m, masses in kg.

=========  ==============================================  ===============  ========
name       shape (our estimate)                            size x*y*z (mm)  mass (g)
=========  ==============================================  ===============  ========
bottle1    round 0.5 l bottle: body r 33, shoulder, neck,  66 x 66 x 205    34 (HFTS)
           cap r 15
bottle2    oval shampoo-type bottle 70 x 48, flip cap      70 x 48 x 190    39 (HFTS)
jug        1.5 l jug, body r 50, neck r 30, D handle with  155 x 100 x 200  112 (HFTS)
           a 36 mm x ~75 mm hole (a fingertip hooks it)
rivella    0.5 l PET soda bottle r 32 with a grip waist    64 x 64 x 216    24 (HFTS)
milk       1 l gable-top carton 70 x 70, gable + top fin   70 x 70 x 230    34 (HFTS)
spray      500 ml trigger sprayer, oval body 80 x 56,      98 x 56 x 262    63 (HFTS)
           head, nozzle, trigger lever
box        box 60 x 60 x 120                               60 x 60 x 120    100
cylinder   cylinder r 33, h 120                            66 x 66 x 120    100
sphere     sphere r 40                                     80 x 80 x 80     60
=========  ==============================================  ===============  ========

Each object is a list of convex parts (:mod:`drake_grasp.objects.shapes`); its planner
mesh is their union (manifold3d), its collision geometry the parts themselves.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import trimesh

from drake_grasp.errors import MeshError, UnknownNameError
from drake_grasp.objects import shapes
from drake_grasp.objects.mesh_object import GraspObject

PAPER_OBJECTS = ("bottle1", "bottle2", "jug", "rivella", "milk", "spray")
"""The six evaluation objects of HFTS (Figs. 12-15)."""

PAPER_MASSES = {
    "bottle1": 0.034, "bottle2": 0.039, "jug": 0.112, "rivella": 0.024, "milk": 0.034, "spray": 0.063,
}
"""Empty masses (kg) from HFTS Fig. 15."""

JUG_HANDLE_HOLE_CENTRE = np.array([0.068, 0.0, 0.100])
"""A point (m, jug frame) in the middle of the jug handle's hole: outside the solid, inside its hull."""

JUG_HOLE_CLEARANCE = 0.036
"""Horizontal gap (m) between the jug body and the handle's inner edge at the hole centre height."""


def _bottle1() -> list[trimesh.Trimesh]:
    profile = [
        (0.000, 0.030), (0.004, 0.033), (0.120, 0.033), (0.135, 0.031), (0.150, 0.026),
        (0.165, 0.018), (0.175, 0.0135), (0.185, 0.0135),
        (0.185, 0.0150), (0.205, 0.0150),  # cap
    ]
    return shapes.revolved(profile)


def _bottle2() -> list[trimesh.Trimesh]:
    profile = [
        (0.000, 0.032), (0.005, 0.035), (0.130, 0.035), (0.145, 0.032), (0.158, 0.024),
        (0.165, 0.018), (0.165, 0.020), (0.190, 0.019),  # flip cap, slightly tapered
    ]
    return shapes.scaled(shapes.revolved(profile), (1.0, 48.0 / 70.0, 1.0))


def _jug() -> list[trimesh.Trimesh]:
    body = shapes.revolved([
        (0.000, 0.045), (0.006, 0.050), (0.110, 0.050), (0.140, 0.046), (0.160, 0.038),
        (0.175, 0.030), (0.190, 0.030), (0.190, 0.032), (0.200, 0.032),
    ])
    # Centre line x = 0.030 + 0.065 cos t, z = 0.100 + 0.055 sin t: outermost at x = 0.095;
    # past t = +-pi/2 the ends turn back into the body wall (x ~ 0.011 at the ends).
    handle = shapes.arc_handle(
        center_xz=(0.030, 0.100), semi_axes_xz=(0.065, 0.055), angles=(-np.pi / 2 - 0.3, np.pi / 2 + 0.3),
        width=0.022, thickness=0.018, n_segments=14,
    )
    return body + handle


def _rivella() -> list[trimesh.Trimesh]:
    profile = [
        (0.000, 0.029), (0.005, 0.032), (0.070, 0.032), (0.080, 0.029),  # grip waist
        (0.100, 0.029), (0.110, 0.032), (0.135, 0.032), (0.155, 0.027), (0.175, 0.019),
        (0.190, 0.0135), (0.196, 0.0135),
        (0.196, 0.0165), (0.199, 0.0165),  # neck ring
        (0.199, 0.0150), (0.216, 0.0150),  # cap
    ]
    return shapes.revolved(profile)


def _milk() -> list[trimesh.Trimesh]:
    half, body_h, ridge_h = 0.035, 0.190, 0.220
    body = shapes.box((2 * half, 2 * half, body_h), (0.0, 0.0, body_h / 2))
    gable = shapes.prism_xz([(-half, body_h), (half, body_h), (0.0, ridge_h)], -half, half)
    # The fin starts 2 mm below the ridge, where the gable is 4.7 mm wide: its base is inside.
    fin = shapes.box((0.004, 2 * half, 0.012), (0.0, 0.0, ridge_h - 0.002 + 0.006))
    return [body, gable, fin]


def _spray() -> list[trimesh.Trimesh]:
    body = shapes.scaled(
        shapes.revolved([
            (0.000, 0.036), (0.005, 0.040), (0.150, 0.040), (0.170, 0.036), (0.185, 0.024),
            (0.195, 0.016),
        ]),
        (1.0, 0.70, 1.0),
    )
    neck = shapes.cylinder(0.190, 0.206, 0.015)
    collar = shapes.cylinder(0.205, 0.222, 0.019)
    head = shapes.prism_xz(
        [(-0.028, 0.221), (0.030, 0.221), (0.045, 0.250), (0.040, 0.262), (-0.020, 0.262), (-0.030, 0.245)],
        -0.014, 0.014,
    )
    nozzle = shapes.box((0.018, 0.018, 0.016), (0.049, 0.0, 0.251))
    trigger = shapes.prism_xz([(0.030, 0.241), (0.044, 0.241), (0.052, 0.200), (0.042, 0.198)], -0.008, 0.008)
    return [*body, neck, collar, head, nozzle, trigger]


def _box() -> list[trimesh.Trimesh]:
    return [shapes.box((0.06, 0.06, 0.12), (0.0, 0.0, 0.06))]


def _cylinder() -> list[trimesh.Trimesh]:
    return [shapes.cylinder(0.0, 0.12, 0.033, segments=64)]


def _sphere() -> list[trimesh.Trimesh]:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    sphere.apply_translation([0.0, 0.0, 0.04])
    return [sphere]


_BUILDERS: dict[str, tuple[Callable[[], list[trimesh.Trimesh]], float]] = {
    "bottle1": (_bottle1, PAPER_MASSES["bottle1"]),
    "bottle2": (_bottle2, PAPER_MASSES["bottle2"]),
    "jug": (_jug, PAPER_MASSES["jug"]),
    "rivella": (_rivella, PAPER_MASSES["rivella"]),
    "milk": (_milk, PAPER_MASSES["milk"]),
    "spray": (_spray, PAPER_MASSES["spray"]),
    "box": (_box, 0.100),
    "cylinder": (_cylinder, 0.100),
    "sphere": (_sphere, 0.060),
}


def object_names() -> list[str]:
    """Names of the built-in objects, sorted."""
    return sorted(_BUILDERS)


def union_of_parts(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """The watertight boolean union of convex parts (manifold3d engine)."""
    mesh = parts[0].copy() if len(parts) == 1 else trimesh.boolean.union(parts, engine="manifold")
    if not mesh.is_watertight or not mesh.volume > 0:
        raise MeshError("union of the convex parts is not a watertight solid")
    return mesh


def get_object(name: str) -> GraspObject:
    """A built-in object by name; built once per process and cached (do not modify it).

    Raises:
        UnknownNameError: ``name`` is not one of :func:`object_names`.
    """
    if not isinstance(name, str) or name not in _BUILDERS:
        raise UnknownNameError("object", str(name), _BUILDERS)
    return _build(name)


@functools.lru_cache(maxsize=None)
def _build(name: str) -> GraspObject:
    builder, mass = _BUILDERS[name]
    parts = builder()
    return GraspObject(name=name, mass=mass, mesh=union_of_parts(parts), parts=tuple(parts))

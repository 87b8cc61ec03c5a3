"""Prototype shapes of the object classes of the reach phase (reach paper §2.1).

Classes: ``PYRD`` (square pyramid), ``LSHP`` (L-shaped prism), ``HNDL`` (handle: a
torus segment, bare or on a mug-like body, or a jug-sized round body with an arc
handle), ``CYL`` (cylinder, and sometimes a ball), ``BOX`` (cuboid, sometimes with a
carton's gable top). Every
mesh stands on the table plane z = 0 with z up; sizes in m, drawn at random from ranges
typical of graspable objects (5–25 cm). The catalog objects of
:mod:`drake_grasp.objects` map onto these classes through :data:`OBJECT_CLASSES`.
"""

from __future__ import annotations

import numpy as np
import trimesh

from drake_grasp.errors import UnknownNameError

CLASSES = ("PYRD", "LSHP", "HNDL", "CYL", "BOX")

#: Catalog object → class. Bottles, soda bottle and sprayer are round bodies (CYL), the
#: carton is a cuboid (BOX), the jug is grasped by its handle (HNDL). The sphere has no
#: class of its own; it maps to CYL, the round class it is grasped like (a wrap).
OBJECT_CLASSES = {
    "bottle1": "CYL",
    "bottle2": "CYL",
    "rivella": "CYL",
    "spray": "CYL",
    "cylinder": "CYL",
    "sphere": "CYL",
    "milk": "BOX",
    "box": "BOX",
    "jug": "HNDL",
}


def _pyramid(rng: np.random.Generator) -> trimesh.Trimesh:
    half = rng.uniform(0.03, 0.09)
    height = half * rng.uniform(1.0, 2.2)
    v = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0], [0, 0, height]])
    f = np.array([[0, 2, 1], [0, 3, 2], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    return trimesh.Trimesh(v, f, process=True)


def _l_shape(rng: np.random.Generator) -> trimesh.Trimesh:
    # An L in the x-z plane, extruded along y: a long foot and an upright leg.
    length = rng.uniform(0.08, 0.2)
    height = length * rng.uniform(0.6, 1.2)
    t = length * rng.uniform(0.2, 0.35)
    depth = length * rng.uniform(0.25, 0.6)
    foot = trimesh.creation.box((length, depth, t))
    foot.apply_translation((length / 2, 0, t / 2))
    leg = trimesh.creation.box((t, depth, height))
    leg.apply_translation((t / 2, 0, height / 2))
    mesh = trimesh.boolean.union([foot, leg], engine="manifold")
    mesh.apply_translation((-length / 2, 0, 0))
    return mesh


def _torus_segment(major: float, minor: float, sweep: float, n_u: int = 32, n_v: int = 12) -> trimesh.Trimesh:
    """A torus segment in the x-z plane spanning ``sweep`` rad, symmetric about +x, capped."""
    u = np.linspace(-sweep / 2, sweep / 2, n_u)
    v = np.linspace(0, 2 * np.pi, n_v, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    rho = major + minor * np.cos(vv)
    pts = np.stack([rho * np.cos(uu), minor * np.sin(vv), rho * np.sin(uu)], axis=-1).reshape(-1, 3)
    faces = []
    for i in range(n_u - 1):
        for j in range(n_v):
            a, b = i * n_v + j, i * n_v + (j + 1) % n_v
            c, d = a + n_v, b + n_v
            faces += [[a, c, b], [b, c, d]]
    ends = []
    for i, sign in ((0, -1), (n_u - 1, 1)):
        centre = len(pts) + len(ends)
        ends.append([major * np.cos(u[i]), 0.0, major * np.sin(u[i])])
        for j in range(n_v):
            a, b = i * n_v + j, i * n_v + (j + 1) % n_v
            faces.append([centre, b, a] if sign < 0 else [centre, a, b])
    return trimesh.Trimesh(np.vstack([pts, ends]), np.array(faces), process=True)


def _jug_like(rng: np.random.Generator) -> trimesh.Trimesh:
    """A big round body with a real handle on its side, in the proportions of the catalog
    jug (body radius R, height 3-5 R; handle arc out to ~1.9 R, half the body high)."""
    from drake_grasp.objects import shapes

    r = rng.uniform(0.035, 0.06)
    h = r * rng.uniform(3.0, 5.0)
    shoulder = rng.uniform(0.7, 0.85)
    body = shapes.revolved(
        [(0.0, 0.9 * r), (0.03 * h, r), (shoulder * h, r), (h, rng.uniform(0.55, 0.75) * r)], segments=32
    )
    handle = shapes.arc_handle(
        center_xz=(rng.uniform(0.5, 0.7) * r, rng.uniform(0.45, 0.6) * h),
        semi_axes_xz=(rng.uniform(1.1, 1.4) * r, rng.uniform(0.22, 0.32) * h),
        angles=(-np.pi / 2 - 0.3, np.pi / 2 + 0.3),
        width=rng.uniform(0.35, 0.5) * r,
        thickness=rng.uniform(0.3, 0.4) * r,
        n_segments=10,
        section_sides=8,
    )
    return trimesh.boolean.union(body + handle, engine="manifold")


def _handle(rng: np.random.Generator) -> trimesh.Trimesh:
    if rng.uniform() < 0.5:
        return _jug_like(rng)
    major = rng.uniform(0.03, 0.06)
    minor = major * rng.uniform(0.15, 0.3)
    handle = _torus_segment(major, minor, rng.uniform(np.radians(200), np.radians(260)))
    if rng.uniform() < 0.5:
        # A bare handle standing on its ends.
        handle.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, (0, 1, 0)))
    else:
        # A handle on a small mug-like body, as on a jug or a mug.
        r = rng.uniform(0.6, 1.0) * major
        body = trimesh.creation.cylinder(radius=r, height=2.2 * major, sections=32)
        handle.apply_translation((r + 0.3 * major, 0, 0))
        handle = trimesh.util.concatenate([body, handle])
    handle.apply_translation((0, 0, -handle.bounds[0, 2]))
    return handle


def _cylinder(rng: np.random.Generator) -> trimesh.Trimesh:
    if rng.uniform() < 0.3:
        # Round bodies grasped with a wrap, a ball included (the catalog sphere maps here).
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=rng.uniform(0.025, 0.06))
        mesh.apply_translation((0, 0, -mesh.bounds[0, 2]))
        return mesh
    r = rng.uniform(0.02, 0.05)
    mesh = trimesh.creation.cylinder(radius=r, height=r * rng.uniform(2.0, 6.0), sections=48)
    mesh.apply_translation((0, 0, -mesh.bounds[0, 2]))
    return mesh


def _box(rng: np.random.Generator) -> trimesh.Trimesh:
    base = rng.uniform(0.04, 0.1)
    size = (base, base * rng.uniform(0.5, 1.0), base * rng.uniform(0.6, 3.5))
    mesh = trimesh.creation.box(size)
    mesh.apply_translation((0, 0, size[2] / 2))
    if rng.uniform() < 0.3:
        # A gable top, as on a milk carton.
        from drake_grasp.objects import shapes

        a, b, top = size[0] / 2, size[1] / 2, size[2]
        roof = shapes.prism_xz([(-a, top), (a, top), (0.0, top + rng.uniform(0.2, 0.5) * a)], -b, b)
        mesh = trimesh.boolean.union([mesh, roof], engine="manifold")
    return mesh


_BUILDERS = {"PYRD": _pyramid, "LSHP": _l_shape, "HNDL": _handle, "CYL": _cylinder, "BOX": _box}


def prototype_mesh(cls: str, rng: np.random.Generator) -> trimesh.Trimesh:
    """A random-size prototype mesh (m) of class ``cls``, standing on z = 0.

    Raises:
        UnknownNameError: ``cls`` is not one of :data:`CLASSES`.
    """
    if cls not in _BUILDERS:
        raise UnknownNameError("class", cls, CLASSES)
    return _BUILDERS[cls](rng)


def catalog_mesh(name: str) -> tuple[trimesh.Trimesh, str]:
    """The mesh of catalog object ``name`` and its class (imports the catalog lazily)."""
    if name not in OBJECT_CLASSES:
        raise UnknownNameError("object", name, OBJECT_CLASSES)
    from drake_grasp.objects import get_object

    return get_object(name).mesh, OBJECT_CLASSES[name]

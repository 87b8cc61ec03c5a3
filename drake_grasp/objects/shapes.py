"""Convex primitive builders for the built-in objects.

Every function returns convex ``trimesh.Trimesh`` solids (or a list of them) in metres.
A built-in object is a list of such parts; its planner surface is their boolean union
(see :mod:`drake_grasp.objects.catalog`), and the parts themselves are its collision
geometry, so the two agree by construction.

Convexity is guaranteed by building every part as the convex hull of its vertices.
Non-convex features (a bottle's waist, a jug's handle) come from several convex parts
whose shared faces are identical polygons, so the union has no slivers.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh

from drake_grasp.errors import InvalidInputError

DEFAULT_SEGMENTS = 48
"""Polygon sides used for circular sections; the chord error is r(1 - cos(pi/48)) ~ 0.2 % of r."""


def _hull(points: np.ndarray) -> trimesh.Trimesh:
    points = np.asarray(points, dtype=float)
    if not np.all(np.isfinite(points)):
        raise InvalidInputError("convex part has non-finite vertices")
    hull = trimesh.convex.convex_hull(points)
    if not hull.is_watertight or hull.volume <= 0.0:
        raise InvalidInputError("convex part is degenerate (zero volume)")
    return hull


def _ring(z: float, radius: float, segments: int) -> np.ndarray:
    if radius == 0.0:
        return np.array([[0.0, 0.0, z]])
    angles = 2.0 * np.pi * np.arange(segments) / segments
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.full(segments, z)])


def frustum(
    z0: float, z1: float, r0: float, r1: float, *, segments: int = DEFAULT_SEGMENTS
) -> trimesh.Trimesh:
    """A circular frustum about the z axis between heights ``z0 < z1`` (m).

    Args:
        z0, z1: bottom and top heights (m), ``z1 > z0``.
        r0, r1: bottom and top radii (m), ``>= 0`` and not both zero.
        segments: polygon sides of each ring.
    """
    if not (np.isfinite([z0, z1, r0, r1]).all() and z1 > z0 and r0 >= 0 and r1 >= 0 and r0 + r1 > 0):
        raise InvalidInputError(
            f"frustum needs z1 > z0 and radii >= 0 (not both 0); got z=({z0}, {z1}), r=({r0}, {r1})"
        )
    if segments < 3:
        raise InvalidInputError(f"frustum needs segments >= 3; got {segments}")
    return _hull(np.vstack([_ring(z0, r0, segments), _ring(z1, r1, segments)]))


def cylinder(z0: float, z1: float, radius: float, *, segments: int = DEFAULT_SEGMENTS) -> trimesh.Trimesh:
    """A circular cylinder about the z axis between heights ``z0 < z1`` (m)."""
    return frustum(z0, z1, radius, radius, segments=segments)


def revolved(
    profile: Sequence[tuple[float, float]], *, segments: int = DEFAULT_SEGMENTS
) -> list[trimesh.Trimesh]:
    """A solid of revolution about z as stacked frusta, one per profile step.

    Args:
        profile: ``(z, r)`` points (m) with non-decreasing ``z``. A repeated ``z`` is a step
            in radius (a flat annulus, e.g. a bottle's neck ring); it adds no part.
        segments: polygon sides of each ring; neighbouring frusta share identical rings.

    Returns:
        The frusta, bottom to top. Each is convex; their union is the revolved solid of the
        piecewise-linear profile, concave waists included.
    """
    pts = np.asarray(profile, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise InvalidInputError(f"profile must be a list of at least two (z, r) pairs; got shape {pts.shape}")
    if np.any(np.diff(pts[:, 0]) < 0):
        raise InvalidInputError("profile heights z must be non-decreasing")
    parts = []
    for (za, ra), (zb, rb) in zip(pts[:-1], pts[1:]):
        if zb > za:
            parts.append(frustum(za, zb, ra, rb, segments=segments))
    if not parts:
        raise InvalidInputError("profile has zero height")
    return parts


def box(size: Sequence[float], center: Sequence[float] = (0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """An axis-aligned box of edge lengths ``size`` (m) centred at ``center`` (m)."""
    size_arr = np.asarray(size, dtype=float)
    if size_arr.shape != (3,) or not np.all(size_arr > 0):
        raise InvalidInputError(f"box size must be three positive lengths; got {size}")
    mesh = trimesh.creation.box(extents=size_arr)
    mesh.apply_translation(np.asarray(center, dtype=float))
    return mesh


def prism_xz(polygon_xz: Sequence[tuple[float, float]], y0: float, y1: float) -> trimesh.Trimesh:
    """A convex polygon in the xz plane extruded along y from ``y0`` to ``y1`` (m).

    Used for a carton's gable roof and a sprayer's head and trigger. The polygon's convex
    hull is taken, so a non-convex outline is silently convexified.
    """
    poly = np.asarray(polygon_xz, dtype=float)
    if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3 or not y1 > y0:
        raise InvalidInputError("prism needs >= 3 (x, z) points and y1 > y0")
    near = np.column_stack([poly[:, 0], np.full(len(poly), y0), poly[:, 1]])
    far = np.column_stack([poly[:, 0], np.full(len(poly), y1), poly[:, 1]])
    return _hull(np.vstack([near, far]))


def arc_handle(
    center_xz: tuple[float, float],
    semi_axes_xz: tuple[float, float],
    angles: tuple[float, float],
    *,
    width: float,
    thickness: float,
    n_segments: int = 14,
    section_sides: int = 12,
    overlap: float = 0.25,
) -> list[trimesh.Trimesh]:
    """A handle: a tube along an elliptical arc in the xz plane, as a chain of convex segments.

    The centre line is ``(cx + ax cos t, cz + az sin t)`` for ``t`` in ``angles`` (rad).
    The cross-section is an ellipse of ``width`` (along y) by ``thickness`` (in the arc's
    plane, across the centre line), perpendicular to the centre line's tangent. Segment i
    is the convex hull of the sections at parameters ``t_i - e`` and ``t_{i+1} + e`` with
    ``e = overlap * (t_{i+1} - t_i)``: neighbours overlap in volume rather than touch at a
    shared section. (Touching at a tilted section is unsafe: after rounding the two
    sections are not exactly coplanar, and manifold3d then returns two solids with an
    internal double wall instead of one.)

    Args:
        center_xz: arc centre (m).
        semi_axes_xz: ellipse semi-axes along x and z (m).
        angles: start and end parameter (rad); the ends should lie inside the body the
            handle is attached to.
        width, thickness: full cross-section sizes (m).
        n_segments: number of convex segments.
        section_sides: polygon sides of each cross-section.
        overlap: parameter overlap of neighbouring segments, as a fraction of one segment.
    """
    if not (width > 0 and thickness > 0 and n_segments >= 1 and section_sides >= 3 and 0 < overlap < 0.5):
        raise InvalidInputError(
            "arc handle needs width, thickness > 0, n_segments >= 1, section_sides >= 3, 0 < overlap < 0.5"
        )
    cx, cz = center_xz
    ax, az = semi_axes_xz
    phi = 2.0 * np.pi * np.arange(section_sides) / section_sides
    ring_y = np.outer(0.5 * width * np.cos(phi), [0.0, 1.0, 0.0])

    def section(t: float) -> np.ndarray:
        centre = np.array([cx + ax * np.cos(t), 0.0, cz + az * np.sin(t)])
        tangent = np.array([-ax * np.sin(t), 0.0, az * np.cos(t)])
        across = np.cross(tangent / np.linalg.norm(tangent), [0.0, 1.0, 0.0])
        return centre + ring_y + np.outer(0.5 * thickness * np.sin(phi), across)

    nodes = np.linspace(angles[0], angles[1], n_segments + 1)
    e = overlap * (nodes[1] - nodes[0])
    segments = []
    for i, (ta, tb) in enumerate(zip(nodes[:-1], nodes[1:])):
        start = ta if i == 0 else ta - e  # the chain's ends stay where asked
        stop = tb if i == n_segments - 1 else tb + e
        segments.append(_hull(np.vstack([section(start), section(stop)])))
    return segments


def scaled(parts: Sequence[trimesh.Trimesh], factors: Sequence[float]) -> list[trimesh.Trimesh]:
    """Copies of ``parts`` scaled about the origin by ``factors`` (x, y, z); convexity is kept."""
    matrix = np.diag([*np.asarray(factors, dtype=float), 1.0])
    out = []
    for part in parts:
        copy = part.copy()
        copy.apply_transform(matrix)
        out.append(copy)
    return out

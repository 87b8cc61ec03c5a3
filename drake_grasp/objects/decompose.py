"""Convex decomposition of user meshes, and how well convex parts match a surface.

The collision geometry of a :class:`~drake_grasp.objects.GraspObject` is a list of convex
parts (Drake collides convex shapes robustly); the planner works on ``obj.mesh``. Two
numbers say how far apart they are:

* :func:`collision_surface_error` — distance from points of the planner surface to the
  nearest part surface (max and RMS). For the built-in objects, whose surface is the
  boolean union of the parts, this is zero up to round-off.
* :func:`collision_protrusion` — how far part surfaces stick out of the planner surface
  (only an approximate decomposition of a user mesh can do that).

For user meshes, :func:`convex_decomposition` uses CoACD (Wei et al., SIGGRAPH 2022, the
``coacd`` package) when it is installed, and otherwise a simple greedy plane bisection.
CoACD runs in a child process that is stopped after :data:`DECOMPOSITION_TIME_LIMIT`, with a
progress line on stderr while it runs.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import trimesh

from drake_grasp.errors import InvalidInputError, MeshError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from drake_grasp.objects.mesh_object import GraspObject

CONVEX_VOLUME_TOLERANCE = 1e-3
"""A mesh whose volume is within 0.1 % of its convex hull's is treated as convex (one part)."""

MAX_COLLISION_ERROR = 2e-3
"""Target bound (m) on the collision-geometry error of every object."""

DECOMPOSITION_TIME_LIMIT = 60.0
"""Wall time (s) CoACD may take on one mesh, all its attempts together. Measured: ~0.5 s
for an L-shaped union of two boxes, a few seconds for scans of household objects; a
self-intersecting mesh can run for more than 500 s, and is refused (MeshError) instead."""

_ON_PLANE = 1e-6  # m; within this of a face plane (and inside the others) counts as on the surface


class CollisionError(NamedTuple):
    """Distances (m) from planner-surface samples to the nearest collision-part surface."""

    max: float
    rms: float


def _distance_to_parts(points: np.ndarray, parts: Sequence[trimesh.Trimesh]) -> np.ndarray:
    """Distance from each point to the nearest surface among convex ``parts``.

    For a point inside a convex part the distance to its surface is exactly
    ``min_f (d_f - n_f . p)`` over face planes; outside, ``max_f (n_f . p - d_f)`` is a lower
    bound. Exact closest-point queries (``trimesh.proximity``) are made only where that
    lower bound could beat the best distance found so far.
    """
    n = len(points)
    best = np.full(n, np.inf)
    lower = []
    for part in parts:
        normals = part.face_normals
        offsets = np.einsum("ij,ij->i", normals, part.triangles[:, 0, :])
        smax = (points @ normals.T - offsets).max(axis=1)
        exact = smax <= _ON_PLANE
        best[exact] = np.minimum(best[exact], np.abs(smax[exact]))
        lower.append(smax)
    for part, smax in zip(parts, lower):
        need = (smax > _ON_PLANE) & (smax < best)
        if np.any(need):
            _, dist, _ = trimesh.proximity.closest_point(part, points[need])
            best[need] = np.minimum(best[need], dist)
    return best


def surface_error(
    mesh: trimesh.Trimesh, parts: Sequence[trimesh.Trimesh], *, n: int = 20000, seed: int = 0
) -> CollisionError:
    """:func:`collision_surface_error` for a bare mesh and part list."""
    if n < 1:
        raise InvalidInputError(f"n must be a positive number of samples; got {n}")
    points, _ = trimesh.sample.sample_surface(mesh, int(n), seed=seed)
    dist = _distance_to_parts(np.asarray(points), parts)
    return CollisionError(max=float(dist.max()), rms=float(np.sqrt(np.mean(dist**2))))


def collision_surface_error(obj: GraspObject, n: int = 20000, seed: int = 0) -> CollisionError:
    """Max and RMS distance (m) from ``obj.mesh`` surface samples to the nearest part surface.

    Args:
        obj: the object; its ``parts`` must be convex.
        n: number of area-uniform samples of ``obj.mesh``.
        seed: sampling seed (same seed, same numbers).

    Returns:
        ``CollisionError(max, rms)`` in metres; unpacks as ``(max, rms)``.
    """
    return surface_error(obj.mesh, obj.parts, n=n, seed=seed)


def protrusion(
    mesh: trimesh.Trimesh, parts: Sequence[trimesh.Trimesh], *, n: int = 5000, seed: int = 0
) -> float:
    """Largest distance (m) by which a part surface sticks out of ``mesh`` (0 if none).

    Computed on the solid (union of parts) minus (mesh), formed with manifold3d: every
    point of it is outside ``mesh``, so no inside/outside ray test (which trimesh gets
    wrong now and then for points on a surface) is needed. Its vertices and ``n`` surface
    samples are measured against ``mesh``.
    """
    union = parts[0] if len(parts) == 1 else trimesh.boolean.union(list(parts), engine="manifold")
    excess = trimesh.boolean.difference([union, mesh], engine="manifold")
    if len(excess.faces) == 0 or excess.area <= 0.0:
        return 0.0
    samples, _ = trimesh.sample.sample_surface(excess, int(n), seed=seed)
    points = np.vstack([excess.vertices, samples])
    _, dist, _ = trimesh.proximity.closest_point(mesh, points)
    return float(dist.max())


def inside_convex_parts(
    parts: Sequence[trimesh.Trimesh], points: np.ndarray, *, margin: float = 0.0
) -> np.ndarray:
    """Whether each point (m) lies inside at least one convex part (deeper than ``margin``).

    Exact plane tests, so unlike ``trimesh.Trimesh.contains`` (ray casting) it never
    misjudges a point near an edge. For a built-in object the parts' union is the solid
    of ``obj.mesh``, so this is its inside test.
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    inside = np.zeros(len(points), dtype=bool)
    for part in parts:
        normals = part.face_normals
        offsets = np.einsum("ij,ij->i", normals, part.triangles[:, 0, :])
        inside |= (points @ normals.T - offsets).max(axis=1) < -margin
    return inside


def collision_protrusion(obj: GraspObject, n: int = 5000, seed: int = 0) -> float:
    """Largest distance (m) by which ``obj.parts`` stick out of ``obj.mesh``.

    Zero up to round-off for the built-in objects (each part is inside the union); for an
    approximate decomposition of a user mesh it is the error in the other direction from
    :func:`collision_surface_error`.
    """
    return protrusion(obj.mesh, obj.parts, n=n, seed=seed)


def is_convex_solid(mesh: trimesh.Trimesh) -> bool:
    """Whether ``mesh`` is convex to within :data:`CONVEX_VOLUME_TOLERANCE` of its hull volume."""
    return bool(mesh.volume >= (1.0 - CONVEX_VOLUME_TOLERANCE) * mesh.convex_hull.volume)


class DecompositionTimeout(MeshError):
    """CoACD did not finish within its time limit (the mesh is refused)."""


def coacd_parts(
    mesh: trimesh.Trimesh, threshold: float, seed: int, *, time_limit: float = DECOMPOSITION_TIME_LIMIT,
    desc: str = "convex decomposition",
) -> list[trimesh.Trimesh]:
    """CoACD's convex parts of ``mesh`` (m), computed in a child process (``coacd_worker.py``).

    Shows the elapsed time on stderr (tqdm) while it runs; the child is killed when
    ``time_limit`` (s) passes, on Ctrl-C, or on any error here.

    Raises:
        DecompositionTimeout: no result within ``time_limit``.
        MeshError: the child failed (its last stderr line is in the message).
    """
    from tqdm import tqdm

    with tempfile.TemporaryDirectory(prefix="drake_grasp_coacd_") as tmp:
        src, dst, log = Path(tmp) / "in.npz", Path(tmp) / "out.npz", Path(tmp) / "stderr.txt"
        np.savez(src, vertices=np.asarray(mesh.vertices, float), faces=np.asarray(mesh.faces, np.int64),
                 threshold=threshold, seed=seed)
        worker = Path(__file__).with_name("coacd_worker.py")
        with open(log, "wb") as err:
            child = subprocess.Popen([sys.executable, str(worker), str(src), str(dst)],
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err)
        start = time.monotonic()
        bar = tqdm(desc=desc, total=round(time_limit), unit="s", file=sys.stderr, leave=False,
                   bar_format="{desc}: {n:.0f} s (limit {total} s)")
        try:
            while True:
                try:
                    code = child.wait(timeout=0.5)
                    break
                except subprocess.TimeoutExpired:
                    bar.update(min(time.monotonic() - start, time_limit) - bar.n)
                if time.monotonic() - start > time_limit:
                    raise DecompositionTimeout(
                        f"convex decomposition (CoACD) did not finish within {time_limit:g} s; the mesh is "
                        "probably self-intersecting (e.g. overlapping closed parts): export it as one solid "
                        "(a boolean union) and try again"
                    )
        finally:
            bar.close()
            if child.poll() is None:
                child.kill()
                child.wait()
        if code != 0 or not dst.is_file():
            lines = log.read_text(errors="replace").strip().splitlines() or ["no message"]
            raise MeshError(f"convex decomposition (CoACD) failed (exit code {code}): {lines[-1]}")
        with np.load(dst) as f:
            return [trimesh.convex.convex_hull(f[k]) for k in sorted(f.files)]


def _to_manifold(mesh: trimesh.Trimesh):
    import manifold3d

    return manifold3d.Manifold(
        manifold3d.Mesh(
            vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
            tri_verts=np.asarray(mesh.faces, dtype=np.uint32),
        )
    )


def _from_manifold(solid) -> trimesh.Trimesh:
    out = solid.to_mesh()
    return trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts))


def bisection_parts(
    mesh: trimesh.Trimesh, *, max_depth: int = 6, candidates_per_axis: int = 15
) -> list[trimesh.Trimesh]:
    """Greedy convex decomposition by axis-aligned plane cuts (the fallback without CoACD).

    A piece whose volume is within :data:`CONVEX_VOLUME_TOLERANCE` of its hull is kept as
    its hull; otherwise it is cut by the axis-aligned plane, among planes through vertex
    coordinate quantiles (which include the concave corners of CAD-like meshes), that
    leaves the least hull volume in excess of the pieces. Cuts use manifold3d.
    """
    pieces = [(_to_manifold(mesh), 0)]
    parts: list[trimesh.Trimesh] = []
    while pieces:
        solid, depth = pieces.pop()
        tm = _from_manifold(solid)
        if len(tm.faces) == 0 or tm.volume <= 0:
            continue
        hull = tm.convex_hull
        if depth >= max_depth or tm.volume >= (1.0 - CONVEX_VOLUME_TOLERANCE) * hull.volume:
            parts.append(hull)
            continue
        best = None
        lo, hi = tm.bounds
        for axis in range(3):
            levels = np.linspace(0, 1, candidates_per_axis + 2)[1:-1]
            coords = np.unique(np.quantile(tm.vertices[:, axis], levels))
            span = hi[axis] - lo[axis]
            for c in coords:
                if not (lo[axis] + 1e-3 * span < c < hi[axis] - 1e-3 * span):
                    continue
                normal = np.zeros(3)
                normal[axis] = 1.0
                upper, lower = solid.split_by_plane(normal.tolist(), float(c))
                halves = [_from_manifold(h) for h in (upper, lower)]
                if any(len(h.faces) == 0 for h in halves):
                    continue
                excess = sum(h.convex_hull.volume - h.volume for h in halves)
                if best is None or excess < best[0]:
                    best = (excess, upper, lower)
        if best is None:
            parts.append(hull)
            continue
        pieces.extend([(best[1], depth + 1), (best[2], depth + 1)])
    return parts


def convex_decomposition(
    mesh: trimesh.Trimesh, *, max_error: float = MAX_COLLISION_ERROR, seed: int = 0,
    time_limit: float = DECOMPOSITION_TIME_LIMIT, name: str = "mesh",
) -> list[trimesh.Trimesh]:
    """Convex collision parts for a watertight mesh (m).

    One part (the hull) if the mesh is convex to within 0.1 % of volume. Otherwise CoACD
    (:func:`coacd_parts`) with a concavity threshold of ``max_error`` relative to the mesh's
    size (clipped to [0.01, 0.05]), tightened once if the measured error (surface error or
    protrusion, whichever is larger) exceeds ``max_error`` and time is left; without
    ``coacd``, :func:`bisection_parts`. A warning reports a result that still misses
    ``max_error``.

    Raises:
        DecompositionTimeout: CoACD's first attempt took longer than ``time_limit`` (s)
            (a second attempt that runs out of time keeps the first's parts).
    """
    if is_convex_solid(mesh):
        return [mesh.convex_hull]
    try:
        import coacd  # noqa: F401

        have_coacd = True
    except ImportError:
        have_coacd = False
    if have_coacd:
        threshold = float(np.clip(max_error / max(mesh.extents), 0.01, 0.05))
        deadline = time.monotonic() + time_limit
        parts = []
        for attempt in range(2):
            try:
                parts = coacd_parts(mesh, threshold, seed, time_limit=deadline - time.monotonic(),
                                    desc=f"{name}: convex decomposition" + (" (finer)" if attempt else ""))
            except DecompositionTimeout:
                if not parts:
                    raise
                break
            error = max(surface_error(mesh, parts, n=5000, seed=seed).max, protrusion(mesh, parts, seed=seed))
            if error <= max_error or deadline - time.monotonic() < 1.0:
                break
            threshold *= 0.5
        if error <= max_error:
            return parts
    else:
        parts = bisection_parts(mesh)
        error = max(surface_error(mesh, parts, n=5000, seed=seed).max, protrusion(mesh, parts, seed=seed))
    if not parts:
        raise MeshError("convex decomposition produced no parts")
    if error > max_error:
        warnings.warn(
            f"convex decomposition has {len(parts)} parts and a collision error of {error * 1e3:.1f} mm "
            f"(> {max_error * 1e3:.1f} mm); grasps near concave features may collide inexactly",
            stacklevel=2,
        )
    return parts

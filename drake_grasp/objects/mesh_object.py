"""The object to be grasped: a watertight surface, its convex collision parts, its mass.

Frame: origin at the centre of the object's bottom face (so it stands on a table at
z = 0), z up. Units: m, kg.

Mass properties are those of a *uniform-density solid* filling ``mesh``. The real
objects (bottles, cartons) are hollow shells whose mass sits in the walls, so their true
inertia is larger (a thin cylindrical shell has about twice the transverse inertia per kg
of a solid one); we accept that because the solid is what a filled container becomes and
because the grasp phases need only a plausible, positive-definite inertia. Objects that
matter quantitatively can be given another mass with :meth:`GraspObject.with_mass`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from pathlib import Path

import numpy as np
import trimesh

from drake_grasp.errors import InvalidInputError, MeshError
from drake_grasp.objects.decompose import DECOMPOSITION_TIME_LIMIT, convex_decomposition

MESH_SUFFIXES = (".obj", ".ply", ".stl")
MIN_EXTENT = 0.005
"""Smallest accepted largest extent of a user mesh (m): below this it is not graspable."""
MAX_EXTENT = 1.0
"""Largest accepted largest extent of a user mesh (m): above this the Allegro hand cannot span it."""
MIN_VOLUME = 1e-9
"""Volumes below 1 mm^3 count as zero (m^3)."""
MAX_CAPPED_FRACTION = 0.3
"""Largest share of the surface that capping holes may add: above it the mesh is an open
surface (a sheet, a bowl of a scan), not a solid with holes, and it is refused."""


def _check_mass(mass: object) -> float:
    try:
        value = float(mass)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidInputError(f"mass must be a positive finite number in kg; got {mass!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise InvalidInputError(f"mass must be a positive finite number in kg; got {mass!r}")
    return value


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class GraspObject:
    """A graspable object.

    Attributes:
        name: identifier (the catalog name or the file stem).
        mass: total mass (kg).
        mesh: watertight planner surface in the object frame. Shared by every caller of
            the cached :func:`~drake_grasp.objects.get_object`: copy before modifying.
        parts: convex collision parts, same frame; their union is the solid of ``mesh``
            (exactly for the built-ins, approximately for a decomposed user mesh).
        volume: volume of ``mesh`` (m^3).
        extents: axis-aligned bounding-box size (m), shape (3,).
        com: centre of mass of the uniform-density solid (m), shape (3,).
        inertia: rotational inertia about ``com``, object-frame axes (kg m^2), (3, 3).
    """

    name: str
    mass: float
    mesh: trimesh.Trimesh
    parts: tuple[trimesh.Trimesh, ...]
    volume: float = dataclasses.field(init=False)
    extents: np.ndarray = dataclasses.field(init=False, repr=False)
    com: np.ndarray = dataclasses.field(init=False, repr=False)
    inertia: np.ndarray = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidInputError(f"object name must be a non-empty string; got {self.name!r}")
        object.__setattr__(self, "mass", _check_mass(self.mass))
        if not isinstance(self.mesh, trimesh.Trimesh) or not self.mesh.is_watertight:
            raise MeshError(f"object {self.name!r}: mesh must be a watertight trimesh.Trimesh")
        parts = tuple(self.parts)
        if not parts or not all(isinstance(p, trimesh.Trimesh) for p in parts):
            raise MeshError(f"object {self.name!r}: needs at least one convex collision part")
        object.__setattr__(self, "parts", parts)
        volume = float(self.mesh.volume)
        if not volume > MIN_VOLUME:
            raise MeshError(f"object {self.name!r}: mesh volume {volume:.3g} m^3 is not positive")
        props = self.mesh.mass_properties  # unit density
        object.__setattr__(self, "volume", volume)
        object.__setattr__(self, "extents", _readonly(self.mesh.extents))
        object.__setattr__(self, "com", _readonly(props.center_mass))
        inertia = np.asarray(props.inertia) * (self.mass / float(props.mass))
        object.__setattr__(self, "inertia", _readonly(0.5 * (inertia + inertia.T)))

    def with_mass(self, mass: float) -> GraspObject:
        """A copy with another mass (kg); inertia scales in proportion, geometry is shared."""
        return GraspObject(name=self.name, mass=mass, mesh=self.mesh, parts=self.parts)

    def sample_surface(
        self, n: int, seed: int | np.random.Generator = 0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Area-uniform surface samples of ``mesh``.

        Args:
            n: number of points (> 0).
            seed: an int or a ``numpy.random.Generator``; the same int gives the same points.

        Returns:
            ``(points, normals)``, each (n, 3): positions (m) and outward unit normals.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InvalidInputError(f"n must be a positive integer number of samples; got {n!r}")
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        points, faces = trimesh.sample.sample_surface(self.mesh, int(n), seed=rng)
        return np.asarray(points, dtype=float), np.array(self.mesh.face_normals[faces], dtype=float)

    def write_assets(self, folder: str | Path) -> dict[str, object]:
        """Write OBJ files for Drake/Meshcat (Meshcat draws OBJ, not STL).

        Files: ``{name}_visual.obj`` (the union mesh) and ``{name}_part{i:02d}.obj`` (one per
        convex part), in metres, object frame. Existing files are overwritten.

        Returns:
            ``{"visual": str, "parts": list[str]}`` of absolute paths.
        """
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        visual = folder / f"{self.name}_visual.obj"
        _write_obj(self.mesh, visual)
        part_paths = []
        for i, part in enumerate(self.parts):
            path = folder / f"{self.name}_part{i:02d}.obj"
            _write_obj(part, path)
            part_paths.append(str(path.resolve()))
        return {"visual": str(visual.resolve()), "parts": part_paths}

    def summary(self) -> dict[str, object]:
        """Plain-Python facts for logs and reports (SI units)."""
        return {
            "name": self.name,
            "mass_kg": self.mass,
            "volume_m3": self.volume,
            "size_m": [float(x) for x in self.extents],
            "num_parts": len(self.parts),
            "watertight": bool(self.mesh.is_watertight),
        }


def _write_obj(mesh: trimesh.Trimesh, path: Path) -> None:
    text = trimesh.exchange.obj.export_obj(
        mesh, include_normals=False, include_color=False, include_texture=False, header=None
    )
    path.write_text(text)


def _suggested_scale(extent: float) -> float:
    """A power of ten bringing ``extent`` near 0.1 m (e.g. 0.001 for a file in millimetres)."""
    return float(10.0 ** round(math.log10(0.1 / extent)))


def _read(path: Path) -> trimesh.Trimesh:
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(f"{path}: unsupported mesh format {path.suffix!r}; valid: {', '.join(MESH_SUFFIXES)}")
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file")
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for a corrupt file
        raise MeshError(
            f"{path}: cannot read mesh; not a valid {path.suffix.lower()} file ({type(exc).__name__}: {exc})"
        ) from exc
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0 or len(loaded.vertices) == 0:
        raise MeshError(f"{path}: file holds no triangles (empty or unreadable mesh)")
    return loaded


def _boundary_loops(mesh: trimesh.Trimesh) -> list[list[int]] | None:
    """The mesh's holes as closed loops of vertex indices, each in the direction of the faces
    beside it; None if the boundary is not a set of simple loops (a non-manifold boundary)."""
    edges = mesh.edges[trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)]
    following: dict[int, int] = {}
    for a, b in edges:
        if int(a) in following:
            return None
        following[int(a)] = int(b)
    loops = []
    while following:
        start, loop = next(iter(following)), []
        v = start
        while True:
            loop.append(v)
            v = following.pop(v, None)
            if v is None:
                return None
            if v == start:
                break
        loops.append(loop)
    return loops


def _cap_holes(mesh: trimesh.Trimesh, where: str) -> trimesh.Trimesh:
    """Closes each hole with a fan of triangles around its centroid (a scan's missing bottom,
    a patch the scanner did not see), with a warning saying how much surface was added.

    Raises:
        MeshError: the boundary is not a set of simple loops, the capped mesh is still not
            watertight, or the caps would add more than :data:`MAX_CAPPED_FRACTION` of the
            surface (an open surface, not a solid with holes).
    """
    loops = _boundary_loops(mesh)
    n_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
    if not loops:
        raise MeshError(
            f"{where}: mesh is not watertight after repair ({n_edges} boundary edges remain, not in simple "
            "loops); close the holes in a mesh editor"
        )
    vertices, faces = [np.asarray(mesh.vertices)], [np.asarray(mesh.faces)]
    n = len(mesh.vertices)
    for loop in loops:
        centre = np.asarray(mesh.vertices)[loop].mean(axis=0)
        ring = np.asarray(loop)
        # the faces beside the hole run a -> b along it, so a cap face runs b -> a
        faces.append(np.column_stack([np.roll(ring, -1), ring, np.full(len(ring), n)]))
        vertices.append(centre[None, :])
        n += 1
    capped = trimesh.Trimesh(np.vstack(vertices), np.vstack(faces), process=False)
    added = capped.area - mesh.area
    share = added / capped.area
    if not capped.is_watertight or share > MAX_CAPPED_FRACTION:
        why = (f"the caps would be {100 * share:.0f} % of the surface (an open surface, not a solid)"
               if capped.is_watertight else "capping them does not close the surface")
        raise MeshError(
            f"{where}: mesh is not watertight ({len(loops)} holes, {n_edges} boundary edges) and {why}; "
            "close the holes in a mesh editor"
        )
    warnings.warn(
        f"{where}: capped {len(loops)} holes ({n_edges} boundary edges) with flat fans, adding "
        f"{1e4 * added:.1f} cm^2 ({100 * share:.1f} % of the surface); check the shape if the holes were large",
        stacklevel=4,
    )
    return capped


def _merge_bodies(mesh: trimesh.Trimesh, where: str) -> trimesh.Trimesh:
    """One solid from a mesh of several closed bodies: their boolean union (manifold3d).

    Overlapping closed parts (two boxes concatenated into one file) count their shared
    volume twice and stall the convex decomposition; their union is the solid they mean.
    """
    bodies = mesh.split(only_watertight=False)
    if len(bodies) < 2 or not all(b.is_watertight for b in bodies):
        return mesh
    for b in bodies:
        trimesh.repair.fix_inversion(b)
    union = trimesh.boolean.union(list(bodies), engine="manifold")
    total = sum(float(b.volume) for b in bodies)
    if not union.is_watertight or union.volume > total * (1 - 1e-6):
        return mesh  # disjoint bodies (or a union that failed): keep them as they are
    warnings.warn(
        f"{where}: {len(bodies)} closed parts overlap ({1e6 * (total - union.volume):.1f} ml shared); "
        "using their union",
        stacklevel=4,
    )
    return union


def _repair(mesh: trimesh.Trimesh, where: str) -> trimesh.Trimesh:
    mesh = mesh.copy()
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise MeshError(f"{where}: every triangle is degenerate (zero area)")
    trimesh.repair.fix_winding(mesh)
    if not mesh.is_watertight:
        trimesh.repair.fill_holes(mesh)
        trimesh.repair.fix_winding(mesh)
    if not mesh.is_watertight:
        mesh = _cap_holes(mesh, where)
        trimesh.repair.fix_winding(mesh)
    mesh = _merge_bodies(mesh, where)
    trimesh.repair.fix_inversion(mesh)
    trimesh.repair.fix_normals(mesh)
    if not mesh.volume > MIN_VOLUME:
        raise MeshError(
            f"{where}: mesh encloses no volume ({mesh.volume:.3g} m^3 after repair); "
            "a grasp object must be a closed solid"
        )
    return mesh


def load_mesh_object(
    path: str | Path, mass: float, *, name: str | None = None, scale: float = 1.0,
    time_limit: float = DECOMPOSITION_TIME_LIMIT,
) -> GraspObject:
    """Load a user mesh (.obj, .stl, .ply) as a :class:`GraspObject`.

    The mesh is scaled by ``scale`` (file units to m), repaired and validated, and
    re-centred so that the origin is at (volume centroid x, centroid y, lowest z). Repair:
    merged vertices, duplicate and degenerate faces removed, winding and normals fixed,
    small holes filled; larger holes (a scan's missing bottom) capped with flat fans, and
    closed parts that overlap replaced by their union, each with a warning. Its collision
    parts are its convex hull if it is convex to 0.1 % of volume, else an approximate convex
    decomposition (:func:`~drake_grasp.objects.decompose.convex_decomposition`, at most
    ``time_limit`` s). The geometry of a file is computed once per process (cached on its
    path, modification time, size, ``scale`` and ``time_limit``).

    Args:
        path: mesh file.
        mass: total mass (kg), positive and finite.
        name: object name; default the file stem.
        scale: factor from file units to metres (0.001 for a file in mm).
        time_limit: wall time (s) the convex decomposition may take.

    Raises:
        MeshError: unreadable, empty, non-finite, not watertight after repair, zero volume,
            a largest extent outside [5 mm, 1 m], or a decomposition that does not finish
            within ``time_limit``.
        InvalidInputError: bad ``mass`` or ``scale``.
    """
    mass = _check_mass(mass)
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise InvalidInputError(f"scale must be a positive finite number; got {scale!r}") from None
    if not math.isfinite(scale) or scale <= 0.0:
        raise InvalidInputError(f"scale must be a positive finite number; got {scale!r}")
    path = Path(path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise MeshError(f"{path}: unsupported mesh format {path.suffix!r}; valid: {', '.join(MESH_SUFFIXES)}")
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file")
    stat = path.stat()
    mesh, parts = _geometry(str(path), str(path.resolve()), stat.st_mtime_ns, stat.st_size, scale, float(time_limit))
    return GraspObject(name=name if name is not None else path.stem, mass=mass, mesh=mesh, parts=parts)


@functools.lru_cache(maxsize=8)
def _geometry(where: str, _resolved: str, _mtime_ns: int, _size: int, scale: float, time_limit: float):
    """The repaired, re-centred planner mesh and its convex parts (the cache key names the file's
    version; ``where`` is the path as the user gave it, for messages)."""
    mesh = _read(Path(where))
    vertices = np.asarray(mesh.vertices, dtype=float)
    if not np.all(np.isfinite(vertices)):
        raise MeshError(f"{where}: mesh has NaN or infinite vertex coordinates")
    mesh.apply_scale(scale)
    extent = float(np.max(mesh.extents))
    if not MIN_EXTENT <= extent <= MAX_EXTENT:
        hint = _suggested_scale(extent / scale)
        raise MeshError(
            f"{where}: largest extent {extent:.3g} m (after scale={scale:g}) is outside the valid range "
            f"[{MIN_EXTENT:g}, {MAX_EXTENT:g}] m; wrong units? try scale={hint:g} "
            f"(--scale {hint:g}, or object.scale in a scenario file)"
        )
    mesh = _repair(mesh, where)
    centroid = mesh.center_mass
    mesh.apply_translation([-centroid[0], -centroid[1], -mesh.bounds[0, 2]])
    parts = tuple(convex_decomposition(mesh, time_limit=time_limit, name=Path(where).name))
    return mesh, parts

"""Fingertip space: surface points that are flat enough for a fingertip (HFTS Eqs. 1–2).

The object surface is a point cloud P sampled uniformly by area from a ``trimesh.Trimesh``
(object frame, m), each point carrying the outward normal of the face it lies on.

* **Curvature** (HFTS Eq. 1, K(N^r(p))): within the fingertip radius r the unit normals
  of the neighbours spread out; for a surface with principal curvatures k1, k2 the
  area-weighted mean normal of a disc of radius r has length 1 - (k1² + k2²) r² / 8
  (small angles), so

      K(p) = (2 / r) · sqrt(1 - |mean of the neighbours' normals|)        (1/m)

  is the RMS principal curvature: 1/R on a sphere of radius R, 1/(√2 R) on a cylinder,
  0 on a plane, and large next to an edge, where the neighbourhood spans two faces.
  Neighbours whose normal points more than 120° away (the far side of a thin wall) are
  not counted: they are a different surface, not curvature.
* **Fingertip units** (Eq. 1): the points with K <= κ. Default κ = 40 1/m: a sphere
  of radius >= 25 mm or a cylinder of radius >= 18 mm is flat enough; box edges are
  not, for a few mm either side. The paper calls κ "empirically determined"; this is
  our choice for a 12 mm fingertip.
* **Penalty** (Eq. 2): w_i = 1 / (1 + exp(-γ |φ_i - c(φ_i)|)), with c(φ_i) the nearest
  rejected point, so w_i runs from 0.5 beside a rejected region to 1 far from it (1 when
  nothing is rejected). Despite the paper's word it is a weight: Eq. 16 multiplies the
  grasp objective by it, so units deep inside flat regions are preferred. Default
  γ = 100 1/m (w = 0.77 one fingertip radius from an edge, 0.92 at two).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from drake_grasp.errors import InvalidInputError, MeshError
from drake_grasp.models.allegro import TIP_RADIUS

__all__ = [
    "FingertipSpace",
    "fingertip_space",
    "logistic_penalty",
    "sample_surface",
    "surface_curvature",
]

_OPPOSITE_COS = -0.5  # neighbours facing more than 120° away are another surface


@dataclasses.dataclass(frozen=True)
class FingertipSpace:
    """Fingertip units of one object and the point cloud they were taken from.

    Attributes:
        points: fingertip unit positions (n_f, 3), m, object frame.
        normals: their outward unit normals (n_f, 3).
        curvature: their curvature estimate K (n_f,), 1/m.
        penalty: their Eq. 2 weight w in [0.5, 1] (n_f,).
        cloud_points: the whole sampled cloud P (n_p, 3), m.
        cloud_normals: its outward unit normals (n_p, 3).
        cloud_curvature: K for every cloud point (n_p,), 1/m.
        accepted: which cloud points are units (n_p,) bool; ``points = cloud_points[accepted]``.
        radius: fingertip radius r (m); kappa: threshold κ (1/m); gamma: γ (1/m).
    """

    points: np.ndarray
    normals: np.ndarray
    curvature: np.ndarray
    penalty: np.ndarray
    cloud_points: np.ndarray
    cloud_normals: np.ndarray
    cloud_curvature: np.ndarray
    accepted: np.ndarray
    radius: float
    kappa: float
    gamma: float

    @property
    def num_units(self) -> int:
        return len(self.points)


def _check_mesh(mesh) -> trimesh.Trimesh:
    if not isinstance(mesh, trimesh.Trimesh):
        raise MeshError(f"mesh must be a trimesh.Trimesh; got {type(mesh).__name__}")
    if len(mesh.faces) == 0 or not np.all(np.isfinite(mesh.vertices)):
        raise MeshError("mesh is empty or has non-finite vertices; need a triangulated surface")
    if not mesh.area > 1e-12:
        raise MeshError(f"mesh surface area {mesh.area:.3g} m^2 is not positive")
    return mesh


def _rng(seed) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def sample_surface(mesh: trimesh.Trimesh, num_samples: int, seed=0) -> tuple[np.ndarray, np.ndarray]:
    """Points uniform by area on the mesh surface with their faces' outward normals.

    Args:
        mesh: the object surface (object frame, m).
        num_samples: number of points (>= 1).
        seed: an int seed or a ``numpy.random.Generator``; same seed, same points.

    Returns:
        points (num_samples, 3) in m and unit normals (num_samples, 3).
    """
    mesh = _check_mesh(mesh)
    if int(num_samples) != num_samples or num_samples < 1:
        raise InvalidInputError(f"num_samples must be an integer >= 1; got {num_samples}")
    rng = _rng(seed)
    areas = np.asarray(mesh.area_faces, dtype=float)
    cdf = np.cumsum(areas)
    faces = np.minimum(np.searchsorted(cdf, rng.random(int(num_samples)) * cdf[-1], side="right"),
                       len(areas) - 1)
    uv = rng.random((int(num_samples), 2))
    flip = uv.sum(axis=1) > 1.0
    uv[flip] = 1.0 - uv[flip]
    tri = mesh.triangles[faces]
    points = tri[:, 0] + uv[:, :1] * (tri[:, 1] - tri[:, 0]) + uv[:, 1:] * (tri[:, 2] - tri[:, 0])
    return points, np.asarray(mesh.face_normals[faces], dtype=float)


def surface_curvature(points: np.ndarray, normals: np.ndarray, radius: float) -> np.ndarray:
    """K(N^r(p)) for every point (1/m): the spread of unit normals within ``radius`` (HFTS Eq. 1).

    Args:
        points: (n, 3) surface points, m.
        normals: (n, 3) outward unit normals.
        radius: neighbourhood radius r, m (> 0).
    """
    points = np.asarray(points, dtype=float)
    normals = np.asarray(normals, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or normals.shape != points.shape:
        raise InvalidInputError(f"points and normals must both be (n, 3); got {points.shape}, {normals.shape}")
    if not (np.all(np.isfinite(points)) and np.all(np.isfinite(normals))):
        raise InvalidInputError("points and normals must be finite")
    if not (np.isfinite(radius) and radius > 0):
        raise InvalidInputError(f"radius must be > 0 (m); got {radius}")
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    same_side = np.einsum("ij,ij->i", normals[i], normals[j]) > _OPPOSITE_COS
    i, j = i[same_side], j[same_side]
    total = normals.copy()  # every point is its own neighbour
    np.add.at(total, i, normals[j])
    np.add.at(total, j, normals[i])
    count = 1.0 + np.bincount(i, minlength=len(points)) + np.bincount(j, minlength=len(points))
    mean_length = np.linalg.norm(total, axis=1) / count
    return 2.0 / radius * np.sqrt(np.clip(1.0 - mean_length, 0.0, None))


def logistic_penalty(distance: np.ndarray, gamma: float) -> np.ndarray:
    """HFTS Eq. 2: w = 1 / (1 + exp(-γ d)), d (m) the distance to the nearest rejected point."""
    return 1.0 / (1.0 + np.exp(-gamma * np.asarray(distance, dtype=float)))


def fingertip_space(
    mesh: trimesh.Trimesh,
    *,
    num_samples: int = 3000,
    radius: float = TIP_RADIUS,
    kappa: float = 40.0,
    gamma: float = 100.0,
    seed=0,
) -> FingertipSpace:
    """Sample the surface and keep the fingertip units with their penalties (HFTS Eqs. 1–2).

    Args:
        mesh: object surface, object frame (m); e.g. ``get_object(name).mesh``.
        num_samples: size of the point cloud P.
        radius: fingertip radius r (m) of the curvature neighbourhood (default the Allegro's; the
            paper's SynTouch sensor: 14 mm).
        kappa: curvature threshold κ (1/m); points with K <= κ are units.
        gamma: elasticity γ (1/m) of the logistic penalty.
        seed: int or ``numpy.random.Generator`` for the surface sampling.

    Raises:
        MeshError: the mesh is not a non-empty surface.
        InvalidInputError: a parameter is out of range.
    """
    for name, value, low in (("kappa", kappa, 0.0), ("gamma", gamma, 0.0)):
        if not (np.isfinite(value) and value > low):
            raise InvalidInputError(f"{name} must be finite and > 0 (1/m); got {value}")
    cloud_p, cloud_n = sample_surface(mesh, num_samples, seed)
    curvature = surface_curvature(cloud_p, cloud_n, radius)
    accepted = curvature <= kappa
    rejected = cloud_p[~accepted]
    if len(rejected):
        distance, _ = cKDTree(rejected).query(cloud_p[accepted])
    else:
        distance = np.full(int(accepted.sum()), np.inf)
    return FingertipSpace(
        points=cloud_p[accepted],
        normals=cloud_n[accepted],
        curvature=curvature[accepted],
        penalty=logistic_penalty(distance, gamma),
        cloud_points=cloud_p,
        cloud_normals=cloud_n,
        cloud_curvature=curvature,
        accepted=accepted,
        radius=float(radius),
        kappa=float(kappa),
        gamma=float(gamma),
    )

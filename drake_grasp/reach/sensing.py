"""Simulated partial views of an object and the shape features the classifier uses.

:func:`observe` stands in for a hand-mounted depth camera: it samples the mesh surface,
keeps the points the camera can see (back-face culling plus hidden-point removal,
Katz et al. 2007, which also removes self-occluded points on non-convex shapes), then
degrades the view with distance ``d`` (m) to the camera: Gaussian noise
``sigma = sigma_per_m * d``, random dropout ``min(max_dropout, dropout_per_m * d)``, and an
occluder that hides the fraction ``min(max_occlusion, occlusion_per_m * d)`` of the view on
one side. Closer views are therefore cleaner, as in the reach phase where the hand
approaches the object.

:func:`shape_features` maps a point cloud to a rotation-invariant, scale-free vector.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError, cKDTree

from drake_grasp.errors import InvalidInputError

#: Bin edges of the normal-pair cosine histogram.
_COS_BINS = np.array([-1.0, -0.8, -0.3, 0.3, 0.8, 0.95, 1.0])
FEATURE_NAMES = (
    "extent_ratio_21",
    "extent_ratio_31",
    "variation_mean",
    "planar_fraction",
    "variation_p75",
    *(f"normal_cos_bin{i}" for i in range(len(_COS_BINS) - 1)),
    "normal_axis1_mean",
    "normal_axis3_mean",
    "hollow_centre",
    "hull_fill",
)


@dataclass(frozen=True)
class SensorModel:
    """Noise and occlusion of the simulated camera as functions of distance (m)."""

    n_samples: int = 3000
    sigma_per_m: float = 0.003
    dropout_per_m: float = 0.25
    max_dropout: float = 0.7
    occlusion_per_m: float = 0.15
    max_occlusion: float = 0.4
    hpr_exponent: float = 2.5

    def sigma(self, distance: float) -> float:
        return self.sigma_per_m * distance

    def dropout(self, distance: float) -> float:
        return min(self.max_dropout, self.dropout_per_m * distance)

    def occlusion(self, distance: float) -> float:
        return min(self.max_occlusion, self.occlusion_per_m * distance)


@dataclass(frozen=True)
class Observation:
    """A partial point cloud (m, object frame) and the camera position it was seen from."""

    points: np.ndarray
    camera: np.ndarray


def _sample_surface(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator):
    area = mesh.area_faces
    face = rng.choice(len(area), size=n, p=area / area.sum())
    tri = mesh.triangles[face]
    r1, r2 = rng.uniform(size=(2, n))
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    pts = tri[:, 0] + r1[:, None] * (tri[:, 1] - tri[:, 0]) + r2[:, None] * (tri[:, 2] - tri[:, 0])
    return pts, mesh.face_normals[face]


def _hidden_point_removal(points: np.ndarray, camera: np.ndarray, exponent: float) -> np.ndarray:
    p = points - camera
    norm = np.linalg.norm(p, axis=1, keepdims=True)
    radius = norm.max() * 10.0**exponent
    flipped = p + 2.0 * (radius - norm) * p / norm
    hull = ConvexHull(np.vstack([flipped, np.zeros(3)]))
    visible = np.zeros(len(points), dtype=bool)
    idx = hull.vertices[hull.vertices < len(points)]
    visible[idx] = True
    return visible


def observe(
    mesh: trimesh.Trimesh,
    viewpoint,
    distance: float,
    rng: np.random.Generator,
    sensor: SensorModel = SensorModel(),
) -> Observation:
    """A noisy partial view of ``mesh`` from ``distance`` (m) along ``viewpoint``.

    Args:
        mesh: the object surface (m).
        viewpoint: direction from the mesh's centre to the camera (normalised here).
        distance: camera distance from the mesh's centre (m, > 0).
        rng: the only source of randomness.

    Raises:
        InvalidInputError: bad viewpoint or distance, or a view with fewer than 20 points.
    """
    v = np.asarray(viewpoint, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-12:
        raise InvalidInputError(f"viewpoint must be a finite non-zero 3-vector, got {viewpoint!r}")
    if not (np.isfinite(distance) and distance > 0):
        raise InvalidInputError(f"distance must be > 0 m, got {distance}")
    v = v / np.linalg.norm(v)
    centre = mesh.bounds.mean(axis=0)
    camera = centre + distance * v
    pts, normals = _sample_surface(mesh, sensor.n_samples, rng)
    facing = np.einsum("nd,nd->n", normals, camera - pts) > 0
    pts = pts[facing]
    pts = pts[_hidden_point_removal(pts, camera, sensor.hpr_exponent)]
    keep = rng.uniform(size=len(pts)) >= sensor.dropout(distance)
    pts = pts[keep]
    occ = sensor.occlusion(distance)
    if occ > 0 and len(pts):
        side = np.cross(v, rng.normal(size=3))
        side /= np.linalg.norm(side)
        s = pts @ side
        pts = pts[s <= np.quantile(s, 1.0 - occ)]
    pts = pts + rng.normal(scale=sensor.sigma(distance), size=pts.shape)
    if len(pts) < 20:
        raise InvalidInputError(f"only {len(pts)} points visible; move the camera or lower the noise")
    return Observation(points=pts, camera=camera)


def random_viewpoint(rng: np.random.Generator, min_elevation: float = 0.15, max_elevation: float = 1.2) -> np.ndarray:
    """A unit direction above the table: random azimuth, elevation in the given range (rad)."""
    az = rng.uniform(0, 2 * np.pi)
    el = rng.uniform(min_elevation, max_elevation)
    return np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


def shape_features(obs: Observation, k: int = 16) -> np.ndarray:
    """Rotation-invariant, scale-free shape features of a partial view (see FEATURE_NAMES).

    Extent ratios from PCA; local surface variation ``λ_min / Σλ`` of k-neighbourhoods
    (0 on planes, larger on curved or noisy patches); a histogram of cosines between the
    (camera-oriented) normals of random point pairs (boxes: 0 and 1; pyramids: slanted
    faces; cylinders: spread); mean |normal · principal axis|; a hole hint (distance from
    the centroid to the nearest point over the RMS radius: large for handles, rings);
    how much of the convex hull's projected area the view fills.
    """
    p = np.asarray(obs.points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < k + 1 or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"need a finite (n >= {k + 1}, 3) point cloud, got shape {p.shape}")
    c = p.mean(axis=0)
    q = p - c
    evals, evecs = np.linalg.eigh(q.T @ q / len(q))
    evals = np.maximum(evals[::-1], 1e-18)
    evecs = evecs[:, ::-1]
    ext = np.sqrt(evals)
    scale = np.sqrt(evals.sum())

    _, nbr = cKDTree(p).query(p, k=k)
    local = p[nbr] - p[nbr].mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", local, local) / k
    lev, lvec = np.linalg.eigh(cov)
    variation = lev[:, 0] / np.maximum(lev.sum(axis=1), 1e-18)
    normals = lvec[:, :, 0]
    flip = np.einsum("nd,nd->n", normals, obs.camera - p) < 0
    normals[flip] *= -1

    # A fixed generator: the features of a cloud must not depend on the caller's stream.
    pair_rng = np.random.default_rng(0)
    i, j = pair_rng.integers(0, len(p), size=(2, 3000))
    cosines = np.einsum("nd,nd->n", normals[i], normals[j])
    hist, _ = np.histogram(np.clip(cosines, -1, 1), bins=_COS_BINS)
    hist = hist / hist.sum()

    axis1 = np.abs(normals @ evecs[:, 0]).mean()
    axis3 = np.abs(normals @ evecs[:, 2]).mean()
    hollow = np.min(np.linalg.norm(q, axis=1)) / scale
    flat = q @ evecs[:, :2]
    try:
        hull_area = ConvexHull(flat).volume
        cells = np.unique(np.floor(flat / (0.08 * scale)), axis=0)
        fill = min(1.0, len(cells) * (0.08 * scale) ** 2 / hull_area)
    except QhullError:  # degenerate (collinear) view
        fill = 1.0
    return np.array(
        [
            ext[1] / ext[0],
            ext[2] / ext[0],
            variation.mean(),
            np.mean(variation < 0.01),
            np.quantile(variation, 0.75),
            *hist,
            axis1,
            axis3,
            hollow,
            fill,
        ]
    )

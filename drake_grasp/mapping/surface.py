"""An object's surface as dense samples with normals, for hand–object distances.

The paper represents the object by surface points sampled at about 1.5 mm with their normals
(§IV.E); so does this module (area-uniform samples, default spacing about 2 mm), with a KD-tree
in the object frame O. The signed distance of a point is its distance to the nearest sample,
negative when it lies behind the outward normals of most of its seven nearest samples; a capsule's is the smallest over
points along its axis, minus its radius.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["ObjectSurface"]

AXIS_SAMPLES = 7  # points along a capsule axis
SIGN_NEIGHBOURS = 7


class ObjectSurface:
    """Surface samples of a :class:`~drake_grasp.objects.GraspObject` (object frame O, m)."""

    def __init__(self, obj, *, spacing: float = 0.002, seed: int = 0, max_points: int = 40000):
        area = float(obj.mesh.area)
        n = int(np.clip(area / spacing**2, 500, max_points))
        self.name = obj.name
        self.points, self.normals = obj.sample_surface(n, seed)
        self.tree = cKDTree(self.points)

    def signed_distance(self, p_O: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(…,) signed distances (m) of points p_O (…, 3) and the indices of their nearest samples."""
        p = np.asarray(p_O, float).reshape(-1, 3)
        d, i = self.tree.query(p, k=SIGN_NEIGHBOURS)
        # the side by a vote of the nearest samples: one sample's normal is unreliable at edges
        side = np.einsum("ikj,ikj->ik", p[:, None, :] - self.points[i], self.normals[i])
        sd = np.where(np.sum(side < 0, axis=1) * 2 > SIGN_NEIGHBOURS, -d[:, 0], d[:, 0])
        return sd.reshape(p_O.shape[:-1]), i[:, 0].reshape(p_O.shape[:-1])

    def capsule_distance(self, a_O: np.ndarray, b_O: np.ndarray, radii: np.ndarray):
        """Signed capsule–surface distances (…, C) m and the nearest sample index (…, C) for
        capsule ends a_O, b_O (…, C, 3) in O and radii (C,)."""
        s = np.linspace(0.0, 1.0, AXIS_SAMPLES)[:, None]
        pts = a_O[..., None, :] + s * (b_O - a_O)[..., None, :]  # (…, C, S, 3)
        sd, idx = self.signed_distance(pts)
        k = np.argmin(sd, axis=-1)
        best = np.take_along_axis(sd, k[..., None], -1)[..., 0]
        return best - radii, np.take_along_axis(idx, k[..., None], -1)[..., 0]

    def distance_to_point(self, p_O: np.ndarray) -> np.ndarray:
        """Unsigned distances (…,) m of points to the surface samples."""
        return self.tree.query(np.asarray(p_O, float))[0]

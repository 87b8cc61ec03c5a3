"""A penetration-depth grid of an object's convex parts: the cheap collision screen of Alg. 1.

The exact hand-versus-object check (:mod:`drake_grasp.synthesis.hand_collision`) costs a
few milliseconds per hand pose, too much to run on every proposal of the hill climbing.
This grid answers "how deep is this point inside the object?" by one array index, so a
batch of hand poses (each a few dozen probe points on the palm and the finger links)
is screened in microseconds. Built once per object (part of the planner's offline
setup, like the fingertip space and the hierarchy).

Signed depth at a point x: the largest over convex parts of min over the part's faces
of (d_f − n_f · x). Inside a part it is the distance to the part's nearest face (> 0);
outside all parts it is minus a lower bound of the distance to the object (the largest
face-plane distance of the nearest part), so ``depth(x) <= −c`` is a conservative test
that x keeps at least about c of clearance. Cells are ``resolution`` (m) apart over the
object's bounding box grown by ``margin``; a query takes the nearest cell, so the answer
is within about ``resolution · √3 / 2`` of the grid value. Points outside the grid get
−``margin``.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["DepthGrid"]


class DepthGrid:
    """Signed penetration depth (m) into the union of convex parts, on a regular grid.

    Args:
        parts: convex ``trimesh.Trimesh`` parts in the object frame (m).
        resolution: cell size (m).
        margin: how far (m) the grid reaches beyond the parts' bounding box.
    """

    def __init__(self, parts, *, resolution: float = 0.0025, margin: float = 0.015):
        if not (np.isfinite(resolution) and resolution > 0):
            raise InvalidInputError(f"resolution must be finite and > 0 (m); got {resolution}")
        parts = list(parts)
        self.resolution = float(resolution)
        self.margin = float(margin)
        if not parts:
            self.origin = np.zeros(3)
            self.depth = np.full((1, 1, 1), -self.margin, np.float32)
            return
        lo = np.min([p.bounds[0] for p in parts], axis=0) - self.margin
        hi = np.max([p.bounds[1] for p in parts], axis=0) + self.margin
        self.origin = lo
        shape = np.ceil((hi - lo) / self.resolution).astype(int) + 1
        depth = np.full(tuple(shape), -self.margin, np.float32)
        for part in parts:
            normals = np.asarray(part.face_normals, float)
            offsets = np.einsum("ij,ij->i", normals, np.asarray(part.triangles_center, float))
            a = np.maximum(np.floor((part.bounds[0] - self.margin - lo) / self.resolution).astype(int), 0)
            b = np.ceil((part.bounds[1] + self.margin - lo) / self.resolution).astype(int) + 1
            axes = [lo[k] + self.resolution * np.arange(a[k], min(b[k], shape[k])) for k in range(3)]
            cells = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
            d = np.full(len(cells), np.inf)
            for start in range(0, len(normals), 256):  # faces in blocks: bounded memory
                n, o = normals[start:start + 256], offsets[start:start + 256]
                d = np.minimum(d, (o[None] - cells @ n.T).min(axis=1))
            block = depth[a[0]:a[0] + len(axes[0]), a[1]:a[1] + len(axes[1]), a[2]:a[2] + len(axes[2])]
            np.maximum(block, d.reshape(block.shape).astype(np.float32), out=block)
        self.depth = depth

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Signed depth (m) of points (…, 3) in the object frame (> 0 inside)."""
        p = np.asarray(points, float)
        idx = np.rint((p - self.origin) / self.resolution).astype(np.int64)
        shape = np.array(self.depth.shape)
        inside = np.all((idx >= 0) & (idx < shape), axis=-1)
        idx = np.where(inside[..., None], idx, 0)
        return np.where(inside, self.depth[idx[..., 0], idx[..., 1], idx[..., 2]], -self.margin)

"""Sampled fingertip-centre workspaces of thumb, index and middle (hand frame H), the
reachability residual R of the finger-gaiting search (:mod:`~drake_grasp.adaptation.gaiting`):
forward kinematics over a joint grid, voxelised at 4 mm, with a Euclidean distance transform."""

from __future__ import annotations

import functools

import numpy as np

from drake_grasp.models.allegro import GRASP_JOINT_SLICES

__all__ = ["FingertipWorkspace", "fingertip_workspace"]


class FingertipWorkspace:
    """Sampled fingertip-centre workspaces (hand frame H) and their distance fields.

    Args:
        points: per fingertip (thumb, index, middle) the sampled tip centres (n, 3), m.
        voxel: grid spacing (m).
    """

    def __init__(self, points: dict[int, np.ndarray], voxel: float = 0.004):
        from scipy.ndimage import binary_dilation, distance_transform_edt

        self.voxel = float(voxel)
        self._fields = {}
        for f, pts in points.items():
            lo = pts.min(axis=0) - 0.03
            shape = np.ceil((pts.max(axis=0) + 0.03 - lo) / voxel).astype(int) + 1
            occ = np.zeros(shape, bool)
            idx = np.floor((pts - lo) / voxel).astype(int)
            occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
            occ = binary_dilation(occ, iterations=1)  # close the gaps between grid samples
            self._fields[f] = (lo, distance_transform_edt(~occ) * voxel)

    def residual(self, finger: int, p: np.ndarray) -> np.ndarray:
        """R (n,), m: distance from tip centres p (n, 3) in H to ``finger``'s workspace."""
        lo, field = self._fields[finger]
        p = np.atleast_2d(p)
        idx = np.floor((p - lo) / self.voxel).astype(int)
        inside = np.all((idx >= 0) & (idx < np.array(field.shape)), axis=1)
        out = np.empty(len(p))
        c = np.clip(idx, 0, np.array(field.shape) - 1)
        out[:] = field[c[:, 0], c[:, 1], c[:, 2]]
        # Outside the grid: distance to the grid box plus the field at its edge.
        out[~inside] += np.linalg.norm(p[~inside] - (lo + c[~inside] * self.voxel), axis=1)
        return out


@functools.lru_cache(maxsize=2)
def fingertip_workspace(model_set: str = "local", samples_per_joint: int = 7) -> FingertipWorkspace:
    """The workspace of thumb, index and middle from a joint grid (cached per process)."""
    import itertools

    from drake_grasp.station.kinematics import RobotKinematics

    kin = RobotKinematics(model_set)
    lo, hi = kin.hand_limits()
    points = {f: [] for f in range(len(GRASP_JOINT_SLICES))}
    grids = {f: [np.linspace(lo[j], hi[j], samples_per_joint) for j in range(s.start, s.stop)]
             for f, s in enumerate(GRASP_JOINT_SLICES)}
    combos = {f: list(itertools.product(*g)) for f, g in grids.items()}
    q = np.zeros(16)
    for k in range(len(combos[1])):
        for f, s in enumerate(GRASP_JOINT_SLICES):
            q[s] = combos[f][k]
        tips = kin.fingertips_in_hand(q)  # index, middle, ring, thumb
        points[0].append(tips[3])
        points[1].append(tips[0])
        points[2].append(tips[1])
    return FingertipWorkspace({f: np.array(v) for f, v in points.items()})

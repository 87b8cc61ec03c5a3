"""The virtual frame of a three-fingertip grasp (HFTS Eq. 17) and its rest lengths.

Fingertip arrays throughout :mod:`drake_grasp.adaptation` are (3, 3) in the order
``thumb, index, middle`` (:data:`drake_grasp.synthesis.hfts_graph.FINGERS`), one row
per fingertip sphere centre, all in one frame (the hand frame H in the controller).
The paper numbers the fingertips F1 = index, F2 = middle, F3 = thumb, so Eq. 17 reads

    v_x = (p3 - p1) / |p3 - p1|                       (index → thumb)
    v_z = ((p2 - p1) × v_x) / |(p2 - p1) × v_x|
    v_y = v_z × v_x,        R_o = [v_x, v_y, v_z].

The paper does not define the frame's centre; ours is the fingertips' centroid o, and
the rest length L_i = |p_i - o| (m) is each fingertip's distance from it (HFTS §IV).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["DegenerateFrameError", "VirtualFrame", "rest_lengths", "virtual_frame"]

THUMB, INDEX, MIDDLE = 0, 1, 2
MIN_SPREAD = 1e-4  # m; fingertips closer than this to a line give no frame


class DegenerateFrameError(InvalidInputError):
    """The three fingertips are (nearly) collinear or coincident: Eq. 17 has no frame."""


@dataclasses.dataclass(frozen=True)
class VirtualFrame:
    """R_o (3, 3, columns v_x, v_y, v_z) and centre o (3,) in the fingertips' frame."""

    R: np.ndarray
    origin: np.ndarray

    def to_frame(self, v: np.ndarray) -> np.ndarray:
        """Vectors (..., 3) expressed in the virtual frame."""
        return np.asarray(v) @ self.R


def virtual_frame(p: np.ndarray) -> VirtualFrame:
    """The virtual frame of fingertips ``p`` (3, 3; thumb, index, middle; m). HFTS Eq. 17.

    Raises:
        InvalidInputError: p is not a finite (3, 3) array.
        DegenerateFrameError: the fingertips are collinear (the cross product vanishes).
    """
    p = np.asarray(p, dtype=float)
    if p.shape != (3, 3) or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"fingertip positions must be a finite (3, 3) array (m); got shape {p.shape}")
    p1, p2, p3 = p[INDEX], p[MIDDLE], p[THUMB]
    d13 = p3 - p1
    n13 = np.linalg.norm(d13)
    if n13 < MIN_SPREAD:
        raise DegenerateFrameError(f"index and thumb tips coincide (|p3 - p1| = {n13:.2e} m)")
    vx = d13 / n13
    cz = np.cross(p2 - p1, vx)
    ncz = np.linalg.norm(cz)
    if ncz < MIN_SPREAD:
        raise DegenerateFrameError(f"the fingertips are collinear (|(p2 - p1) × v_x| = {ncz:.2e} m)")
    vz = cz / ncz
    vy = np.cross(vz, vx)
    return VirtualFrame(R=np.column_stack([vx, vy, vz]), origin=p.mean(axis=0))


def rest_lengths(p: np.ndarray) -> np.ndarray:
    """L (3,): distances (m) of the fingertips (thumb, index, middle) from their centroid."""
    p = np.asarray(p, dtype=float)
    return np.linalg.norm(p - p.mean(axis=0), axis=1)

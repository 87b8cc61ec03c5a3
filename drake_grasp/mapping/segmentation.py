"""Task segmentation from the hand's motion profiles (Kang & Ikeuchi §VI.B) and the grasped
object (§VI.C).

Profiles per frame: the fingertip polygon area A (the polygon with the five fingertips as
vertices), the hand speed v (of the centroid of the wrist and the four finger MCPs) and the
volume sweep rate A·v. The hand moves in bell-shaped speed profiles — reach, carry,
retreat — separated by still intervals in which the fingers close and open. Breakpoints:

* b1 (pre-grasp → grasp): the start of the first still interval between two hand motions in
  which the fingers move (their tips' mean displacement in the hand frame exceeds
  ``SHAPE_FRACTION`` of the largest such displacement),
* b2 (grasp → manipulation): the end of that interval,
* b3 (manipulation → release): the start of the next such interval.

The finger motion, not the sign of the change of A, marks the grasp: A falls when the fingers
close around an object but rises when they curl into a hook (docs/mapping.md). "Still" is v
below ``STILL_FRACTION`` of the speed's 95th percentile (flickers shorter than ``GAP_S`` closed);
the interval ends are then moved to where v crosses half that level (or 1.5 times the interval's
median speed, the noise floor, if higher). Positions are smoothed by a
Savitzky–Golay filter (window ``SMOOTH_S``) before differentiation: tracked keypoints are noisy.
The grasped object is the candidate whose surface is nearest the fingertip polygon's centroid
at the end of the grasp phase (§VI.C).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.signal import savgol_filter

from drake_grasp.errors import TaskFailedError
from drake_grasp.mapping.hand_model import TIP_KEYPOINTS, hand_frame

__all__ = ["Profiles", "Segments", "identify_grasped_object", "motion_profiles", "segment_task"]

STILL_FRACTION = 0.08
SHAPE_FRACTION = 0.3
GAP_S = 0.3  # s: shorter flickers above the still threshold are closed
SMOOTH_S = 0.55  # s, Savitzky–Golay window
HAND_POINTS = (0, 5, 9, 13, 17)


@dataclasses.dataclass
class Profiles:
    """Per-frame motion profiles (SI units)."""

    t: np.ndarray
    area: np.ndarray  # m², fingertip polygon
    speed: np.ndarray  # m/s, hand centroid
    sweep: np.ndarray  # m³/s, area × speed
    centroid: np.ndarray  # (T, 3) m, fingertip polygon centroid
    tips_H: np.ndarray  # (T, 5, 3) m, smoothed fingertips in the hand frame


@dataclasses.dataclass
class Segments:
    """Breakpoint frames and times of pre-grasp | grasp | manipulation | release."""

    frames: tuple[int, int, int]
    times: tuple[float, float, float]

    def phase_of(self, frame: int) -> str:
        b1, b2, b3 = self.frames
        return "pre-grasp" if frame < b1 else "grasp" if frame < b2 else "manipulation" if frame < b3 else "release"


def polygon_area(points: np.ndarray) -> np.ndarray:
    """Area (…,) of the closed 3D polygon with vertices points (…, N, 3), by its vector area."""
    c = points.mean(axis=-2, keepdims=True)
    p, q = points - c, np.roll(points, -1, axis=-2) - c
    return 0.5 * np.linalg.norm(np.cross(p, q).sum(axis=-2), axis=-1)


def smoothing_window(t: np.ndarray) -> int:
    """The Savitzky–Golay window (odd frame count) of ``SMOOTH_S`` at the frame rate of t."""
    dt = float(np.median(np.diff(t)))
    w = max(5, int(round(SMOOTH_S / dt)) | 1)
    return min(w, (len(t) - 1) | 1 if len(t) % 2 == 0 else len(t))


def motion_profiles(t, keypoints, *, hand: str = "right") -> Profiles:
    """The §VI.B profiles of keypoints (T, 21, 3) m at times t (T,) s (finite, uniform or not)."""
    w = smoothing_window(t)
    kp = savgol_filter(keypoints, w, 2, axis=0)
    tips = kp[:, TIP_KEYPOINTS]
    centre = np.asarray(keypoints)[:, HAND_POINTS].mean(axis=1)
    dt = float(np.median(np.diff(t)))  # the filter's derivative assumes uniform frames
    speed = np.linalg.norm(savgol_filter(centre, w, 2, deriv=1, delta=dt, axis=0), axis=1)
    area = polygon_area(tips)
    X = hand_frame(kp, hand=hand)
    tips_H = np.einsum("tji,tkj->tki", X[:, :3, :3], tips - X[:, None, :3, 3])
    return Profiles(t, area, speed, area * speed, tips.mean(axis=1), tips_H)


def _still_intervals(still: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) frame pairs (end exclusive) of the runs of True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def _close_gaps(still: np.ndarray, slow: np.ndarray, max_gap: int) -> np.ndarray:
    """``still`` with runs of moving frames up to ``max_gap`` long filled when they are all ``slow``
    (tracking noise flickers across the still threshold)."""
    out = still.copy()
    for a, b in _still_intervals(~still):
        if a > 0 and b < len(still) and b - a <= max_gap and slow[a:b].all():
            out[a:b] = True
    return out


def _refine(v: np.ndarray, a: int, b: int, low: float) -> tuple[int, int]:
    """A still run [a, b) moved to where the speed crosses ``low``: the threshold crossing lags the
    end of a bell-shaped motion and leads the start of the next."""
    while a + 1 < b and v[a] > low:
        a += 1
    while b - 1 > a and v[b - 1] > low:
        b -= 1
    return a, b


def segment_task(profiles: Profiles) -> Segments:
    """The three breakpoints (module docstring).

    Raises:
        TaskFailedError: no closing or no opening of the hand between hand motions.
    """
    t, v = profiles.t, profiles.speed
    level = STILL_FRACTION * np.percentile(v, 95)
    still = _close_gaps(v < level, v < 3 * level, int(round(GAP_S / np.median(np.diff(t)))))
    runs = [_refine(v, a, b, max(0.5 * level, 1.5 * np.median(v[a:b])))
            for a, b in _still_intervals(still) if a > 0 and b < len(t)]
    if len(runs) < 2:
        raise TaskFailedError(f"segmentation: found {len(runs)} still interval(s) between hand motions; "
                              "a grasp and a release need two")

    def moved(run):
        a, b = run
        return float(np.linalg.norm(profiles.tips_H[b - 1] - profiles.tips_H[a], axis=-1).mean())

    shape = np.array([moved(r) for r in runs])
    active = [r for r, m in zip(runs, shape) if m > SHAPE_FRACTION * shape.max()]
    if len(active) < 2:
        raise TaskFailedError(f"segmentation: the fingers move in {len(active)} still interval(s); "
                              "a grasp and a release need two")
    grasp, release = active[0], active[1]
    frames = (int(grasp[0]), int(grasp[1]), int(release[0]))
    return Segments(frames, tuple(float(t[f]) for f in frames))


def identify_grasped_object(centroid: np.ndarray, candidates) -> tuple[int, list[float]]:
    """§VI.C: the index of the candidate nearest the fingertip-polygon centroid, and every distance.

    Args:
        centroid: (3,) m, world frame, at the end of the grasp phase.
        candidates: ``[(ObjectSurface, X_WO (4, 4))]``.
    """
    distances = []
    for surface, X_WO in candidates:
        p_O = X_WO[:3, :3].T @ (np.asarray(centroid) - X_WO[:3, 3])
        distances.append(float(surface.distance_to_point(p_O)))
    return int(np.argmin(distances)), distances

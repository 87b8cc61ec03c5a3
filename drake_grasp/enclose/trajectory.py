"""Time parametrisation of the knot path, and the baselines of the same duration.

:func:`min_momentum_trajectory` times the knots of :func:`~.knots.plan_knots` so that the
remaining fingertip path fraction follows ``(1 - t/T)^p``: the fingertip speed decreases
monotonically to zero at contact. :func:`linear_joint_trajectory` (constant joint
velocity) and :func:`minimum_jerk_trajectory` (rest to rest) go from the same start to
the same end in the same duration.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from drake_grasp.enclose.knots import KnotResult
from drake_grasp.errors import InvalidInputError


@dataclass(frozen=True)
class JointTrajectory:
    """Joint positions at increasing times, linearly interpolated between them.

    ``times`` (K,) in s starting at 0; ``positions`` (K x n) in rad. The lead wraps these
    in a Drake ``PiecewisePolynomial`` (``FirstOrderHold`` reproduces :meth:`value`).
    """

    times: np.ndarray
    positions: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def value(self, t) -> np.ndarray:
        t = np.clip(np.asarray(t, dtype=float), self.times[0], self.times[-1])
        return np.stack([np.interp(t, self.times, self.positions[:, j])
                         for j in range(self.positions.shape[1])], axis=-1)

    def fingertip_speeds(self, finger, samples: int = 400) -> tuple[np.ndarray, np.ndarray]:
        """Mid-sample times and fingertip speeds (m/s) along the interpolated path."""
        t = np.linspace(self.times[0], self.times[-1], samples + 1)
        p = np.array([finger.point(q) for q in self.value(t)])
        return 0.5 * (t[1:] + t[:-1]), np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)

    def arrival_speed(self, finger, window: float = 0.05) -> float:
        """Mean fingertip speed over the last ``window`` fraction of the duration (m/s)."""
        t0 = self.duration * (1 - window)
        p0, p1 = finger.point(self.value(t0)), finger.point(self.positions[-1])
        return float(np.linalg.norm(p1 - p0) / (self.duration - t0))


def _check_duration(duration):
    if not (np.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be a positive time (s), got {duration!r}")


def min_momentum_trajectory(result: KnotResult, duration: float, *, finger=None, arrival_order: float = 3.0,
                            samples: int = 200) -> JointTrajectory:
    """Time the knot path so the fingertip decelerates to rest at the contact.

    The remaining fraction ``rho`` of the fingertip path length follows
    ``rho(t) = (1 - t/T)^p`` (``p = arrival_order``), so the fingertip speed
    ``p L (1 - t/T)^(p-1) / T`` decreases monotonically to zero at ``T``.

    Without ``finger`` each knot is timed by this law (``t_k = T (1 - rho_k^(1/p))``),
    which suits the planar iteration's many geometrically shrinking knots. With
    ``finger`` the path (joint-linear between knots, resampled by fingertip length) is
    sampled at ``samples + 1`` equally spaced times, so the law also holds inside long
    knot intervals (the spatial momentum converges in a few). Points closer in time
    than ``1e-9 T`` are merged so the breaks stay strictly increasing.
    """
    _check_duration(duration)
    if not arrival_order >= 1:
        raise InvalidInputError(f"arrival_order must be >= 1, got {arrival_order!r}")
    knots, tips = result.knots, result.tips
    seg = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    if len(seg) == 0 or seg.sum() <= 0:
        return JointTrajectory(np.array([0.0, duration]), np.array([knots[0], knots[-1]]))
    if finger is None:
        s = np.concatenate([[0.0], np.cumsum(seg)])
        t = duration * (1 - np.clip(1 - s / s[-1], 0.0, 1.0) ** (1.0 / arrival_order))
        keep = [0]
        for k in range(1, len(t)):
            if t[k] - t[keep[-1]] > 1e-9 * duration:
                keep.append(k)
        keep[-1] = len(t) - 1
        t = t[keep]
        t[-1] = duration
        return JointTrajectory(t, knots[keep])
    per = np.maximum(1, np.ceil(samples * seg / seg.sum()).astype(int))
    # m points per knot interval, (1 - w) q_k + w q_{k+1} for w = 1/m .. 1, all at once
    seg_of = np.repeat(np.arange(len(per)), per)
    w = ((np.arange(1, len(seg_of) + 1) - (np.cumsum(per) - per)[seg_of]) / per[seg_of])[:, None]
    qs = np.concatenate([knots[:1], (1 - w) * knots[seg_of] + w * knots[seg_of + 1]])
    batch = getattr(finger, "points", None)  # all resampled points at once, if the finger can
    tips = batch(qs) if batch is not None else np.array([finger.point(q) for q in qs])
    diff = tips[1:] - tips[:-1]
    d = np.sqrt((diff * diff).sum(axis=1))  # = np.linalg.norm(diff, axis=1)
    if not (d > 0).all():
        keep = np.concatenate([[True], d > 0])
        qs, d = qs[keep], d[d > 0]
    s = np.concatenate([[0.0], np.cumsum(d)])
    t, law = _sample_law(float(duration), int(samples), float(arrival_order))
    target = s[-1] * law
    # np.interp of every joint column at once (s increases strictly, 0 <= target <= s[-1])
    i = np.minimum(np.searchsorted(s, target, side="right") - 1, len(s) - 2)
    frac = ((target - s[i]) / (s[i + 1] - s[i]))[:, None]
    q = qs[i] + frac * (qs[i + 1] - qs[i])
    q[-1] = knots[-1]
    return JointTrajectory(t.copy(), q)


@functools.lru_cache(maxsize=32)
def _sample_law(duration: float, samples: int, arrival_order: float):
    """Sample times ``t`` and the path fraction ``1 - (1 - t/T)^p`` covered at them (read-only)."""
    t = np.linspace(0.0, duration, samples + 1)
    law = 1 - (1 - t / duration) ** arrival_order
    t.flags.writeable = law.flags.writeable = False
    return t, law


def linear_joint_trajectory(q0, q1, duration: float, samples: int = 201) -> JointTrajectory:
    """Baseline: constant joint velocity from ``q0`` to ``q1`` (arrives at full speed)."""
    _check_duration(duration)
    tau = np.linspace(0.0, 1.0, samples)
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    return JointTrajectory(duration * tau, q0 + np.outer(tau, q1 - q0))


def minimum_jerk_trajectory(q0, q1, duration: float, samples: int = 201) -> JointTrajectory:
    """Baseline: ``q0 + (q1 - q0)(10 tau^3 - 15 tau^4 + 6 tau^5)`` (rest to rest)."""
    _check_duration(duration)
    tau = np.linspace(0.0, 1.0, samples)
    h = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
    return JointTrajectory(duration * tau, q0 + np.outer(h, q1 - q0))

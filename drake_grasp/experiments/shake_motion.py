"""The arm motion of the shaking experiment (HFTS §VI-B.2, Fig. 19): the shaking
pose, the stroke profile and the arm trajectory with inverse-dynamics feedforward.
The experiment itself (runs, failure rule, statistics) is :mod:`~drake_grasp.experiments.shake`.

**Shaking pose.** The paper turns the arm to a fixed shaking configuration (Fig. 19). After
our lift the palm normal points radially away from the arm's base, and a radial 10 cm
stroke is mostly elbow: at 8 m/s² (0.63 m/s peak palm speed) joint 4 would need 2.2 rad/s,
1.7 times the iiwa 14's limit (1.31 rad/s), already too fast from 3 m/s². So for the
horizontal test the palm first turns by ``turn`` = 90° about the vertical through its
origin (min-jerk, 2 s; the object swings round with it), which makes the palm normal
tangential: the stroke is then mostly joint 1 and the fastest joint stays below 0.6 of
its limit at 8 m/s². The vertical test shakes at the lift pose (below 0.86 of the
limits at 8 m/s²; from the turned pose the wrist runs into its joint limit).

**Profile.** At level k the palm moves s(t) = A (1 − cos ω_k t) along the axis for
``cycles`` full periods, A = 5 cm: a 10 cm stroke, accelerating over the first 5 cm and
decelerating over the second, as in the paper, with peak acceleration a_k = A ω_k², so
ω_k = sqrt(a_k / A). a_k runs from 2 to 8 m/s² in steps of 1 m/s². Each period ends at
rest at the hold pose, so levels join continuously in position and velocity (the
acceleration steps from a_k to a_{k+1} there). Two cycles per level give the paper's
"14 shakes".

**Arm trajectory.** The palm path is the same segment at every level, so the arm's joint
path q(s) is computed once: IK at 21 knots 5 mm apart along it (each seeded with the last,
position tolerance 10 µm, orientation 1e-4 rad), interpolated by a cubic spline in s; then
q(t) = q(s(t)), q̇ = q' ṡ, q̈ = q'' ṡ² + q' s̈. The station's arm is a joint PD with
gravity compensation only, which lags a 2 Hz stroke; so (``feedforward``) the commanded
state carries the inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ (the robot-only plant, hand
held rigid; the object's 30–160 g is left out) as an offset δ with kp δ + kd δ̇ = τ —
the in-plant PD then applies τ when the arm is on the path. The palm's *achieved* peak
acceleration per level is measured (the amplitude of the fitted cos/sin at ω_k of the
recorded palm position times ω_k², and the largest sampled palm acceleration along the
axis) and reported next to the commanded one.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.errors import InvalidInputError, UnknownNameError

__all__ = ["ACCELERATIONS", "AMPLITUDE", "AXES", "PalmPath", "ShakeProfile", "TURN", "shake_arm_trajectory",
           "shake_direction", "shake_path", "turn_path"]

AXES = ("horizontal", "vertical")
AMPLITUDE = 0.05  # m: half the paper's 10 cm stroke
ACCELERATIONS = tuple(float(a) for a in range(2, 9))  # m/s², HFTS Fig. 19
TURN = np.pi / 2  # rad: palm yaw from the grasp pose to the shaking pose


@dataclasses.dataclass(frozen=True)
class ShakeProfile:
    """The palm's displacement s(t) ≥ 0 (m) along the shaking axis (module docstring).

    Args:
        accelerations: peak accelerations a_k of the levels, m/s² (> 0).
        cycles: full periods per level (≥ 1).
        amplitude: A, m (half the stroke).
    """

    accelerations: tuple = ACCELERATIONS
    cycles: int = 2
    amplitude: float = AMPLITUDE

    def __post_init__(self):
        a = np.asarray(self.accelerations, float)
        if a.ndim != 1 or not len(a) or not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise InvalidInputError(f"shake accelerations must be finite numbers > 0 (m/s²), got {self.accelerations}")
        if np.any(a > 50):
            raise InvalidInputError(f"shake accelerations must be at most 50 m/s², got {self.accelerations}")
        if int(self.cycles) != self.cycles or self.cycles < 1:
            raise InvalidInputError(f"shake cycles must be an integer >= 1, got {self.cycles}")
        if not (np.isfinite(self.amplitude) and 0 < self.amplitude <= 0.2):
            raise InvalidInputError(f"shake amplitude must be in (0, 0.2] m, got {self.amplitude}")
        object.__setattr__(self, "accelerations", tuple(float(x) for x in a))
        object.__setattr__(self, "cycles", int(self.cycles))

    @property
    def omegas(self) -> np.ndarray:
        """ω_k = sqrt(a_k / A), rad/s."""
        return np.sqrt(np.asarray(self.accelerations) / self.amplitude)

    @property
    def level_starts(self) -> np.ndarray:
        """Start of each level and the end of the last (len + 1), s since the shake began."""
        return np.r_[0.0, np.cumsum(self.cycles * 2 * np.pi / self.omegas)]

    @property
    def duration(self) -> float:
        return float(self.level_starts[-1])

    @property
    def stroke(self) -> float:
        return 2 * self.amplitude

    def level(self, t) -> np.ndarray:
        """Level index running at t (s since the shake began); -1 before, len(levels) after."""
        t = np.asarray(t, float)
        k = np.searchsorted(self.level_starts, t, side="right") - 1
        return np.where(t < 0, -1, np.minimum(k, len(self.accelerations)))

    def displacement(self, t):
        """(s, ṡ, s̈) at times t (s since the shake began): m, m/s, m/s²; 0 outside the shake."""
        t = np.atleast_1d(np.asarray(t, float))
        k = self.level(t)
        inside = (k >= 0) & (k < len(self.accelerations))
        kk = np.clip(k, 0, len(self.accelerations) - 1)
        w = self.omegas[kk]
        tau = t - self.level_starts[kk]
        A = self.amplitude
        s = np.where(inside, A * (1 - np.cos(w * tau)), 0.0)
        sd = np.where(inside, A * w * np.sin(w * tau), 0.0)
        sdd = np.where(inside, A * w**2 * np.cos(w * tau), 0.0)
        return s, sd, sdd


def shake_direction(axis: str, X_WH) -> np.ndarray:
    """The unit shaking direction in W: the palm normal made horizontal, or up."""
    if axis not in AXES:
        raise UnknownNameError("shake axis", axis, AXES)
    if axis == "vertical":
        return np.array([0.0, 0.0, 1.0])
    n = np.asarray(X_WH.rotation().col(0), float).copy()  # hand x: out of the palm
    n[2] = 0.0
    if np.linalg.norm(n) < 0.5:
        raise InvalidInputError("the palm faces up or down: no horizontal direction perpendicular to it")
    return n / np.linalg.norm(n)


class PalmPath:
    """An arm joint path q(u) (7, rad) through palm poses X_WH(u), u in [0, length]: IK at
    ``knots`` evenly spaced u (each seeded with the last; 10 µm, 1e-4 rad) and a cubic
    spline in u. ``path_error`` is the largest palm position error (m) of the spline
    between knots.

    Raises:
        UnreachableTargetError: a knot has no IK solution.
        PlanningError: the spline leaves the poses by more than 0.5 mm or 0.01 rad.
    """

    def __init__(self, kin, q_start, hand_q, pose_at, length: float, *, knots: int = 21):
        from scipy.interpolate import CubicSpline

        from drake_grasp.errors import PlanningError

        self.kin, self.hand_q, self.pose_at = kin, np.asarray(hand_q, float), pose_at
        u = np.linspace(0.0, length, knots)
        q = [np.asarray(q_start, float)]
        for ui in u[1:]:
            q.append(kin.palm_ik(pose_at(ui), q[-1], self.hand_q, position_tol=1e-5, angle_tol=1e-4))
        self.s_knots, self.q_knots = u, np.array(q)
        self._spline = CubicSpline(u, self.q_knots, axis=0)
        position, angle = 0.0, 0.0
        for m in 0.5 * (u[1:] + u[:-1]):
            X, X_goal = kin.palm_pose(self(m), self.hand_q), pose_at(m)
            position = max(position, float(np.linalg.norm(X.translation() - X_goal.translation())))
            angle = max(angle, float((X.rotation().inverse() @ X_goal.rotation()).ToAngleAxis().angle()))
        self.path_error, self.angle_error = position, angle
        if position > 5e-4 or angle > 0.01:
            raise PlanningError(f"the arm's joint path leaves the palm path by {1000 * position:.2f} mm, "
                                f"{angle:.3f} rad")

    def __call__(self, s, derivative: int = 0) -> np.ndarray:
        return self._spline(np.asarray(s, float), derivative)


def shake_path(kin, q_start, hand_q, direction, length: float) -> PalmPath:
    """The palm moves ``length`` m along ``direction`` (W) from its pose at ``q_start``,
    its orientation fixed (21 knots: 5 mm apart for the 10 cm stroke)."""
    from pydrake.math import RigidTransform

    X0 = kin.palm_pose(q_start, hand_q)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    return PalmPath(kin, q_start, hand_q, lambda s: RigidTransform(X0.rotation(), X0.translation() + s * d), length)


def turn_path(kin, q_start, hand_q, angle: float) -> PalmPath:
    """The palm turns by ``angle`` (rad) about the vertical through its origin (13 knots)."""
    from pydrake.math import RigidTransform, RotationMatrix

    X0 = kin.palm_pose(q_start, hand_q)
    return PalmPath(kin, q_start, hand_q, lambda u: RigidTransform(
        RotationMatrix.MakeZRotation(u) @ X0.rotation(), X0.translation()), angle, knots=13)


def _feedforward_offset(kin, q, qd, qdd, hand_q, times, kp, kd):
    """δ (n, 7) and δ̇ with kp δ + kd δ̇ = τ, τ = M q̈ + C q̇ (robot-only plant)."""
    plant, ctx = kin.plant, kin.context
    tau = np.empty_like(q)
    for i in range(len(q)):
        kin.set(q[i], hand_q)
        plant.SetVelocities(ctx, np.r_[qd[i], np.zeros(16)])
        M = plant.CalcMassMatrix(ctx)[:7, :7]
        tau[i] = M @ qdd[i] + plant.CalcBiasTerm(ctx)[:7]
    plant.SetVelocities(ctx, np.zeros(plant.num_velocities()))
    kp, kd = np.asarray(kp, float), np.asarray(kd, float)
    delta = np.zeros_like(q)
    c = kd / kp
    # δ̇ = (τ − kp δ) / kd with τ linear between samples: the exact first-order-hold step.
    for i in range(1, len(q)):
        h = times[i] - times[i - 1]
        e = np.exp(-h / c)
        slope = (tau[i] - tau[i - 1]) / h
        delta[i] = delta[i - 1] * e + (tau[i] - slope * c) / kp - (tau[i - 1] - slope * c) / kp * e
    delta_dot = (tau - kp * delta) / kd
    return delta, delta_dot, tau


def _min_jerk(x):
    x = np.clip(x, 0.0, 1.0)
    return 10 * x**3 - 15 * x**4 + 6 * x**5, (30 * x**2 - 60 * x**3 + 30 * x**4)


def shake_arm_trajectory(arm, t_hold: float, profile: ShakeProfile, path: PalmPath, *, kp, kd,
                         turn: PalmPath | None = None, turn_time: float = 2.0, settle: float = 1.0,
                         feedforward: bool = True, dt: float = 0.004, t_end: float | None = None):
    """The grasp's arm trajectory up to ``t_hold`` (s); then the ``turn`` (min-jerk over
    ``turn_time`` s), if any; ``settle`` s still; the shake along ``path``; a hold.

    Returns (PiecewisePolynomial of the commanded arm positions (rad), the shake's start
    time (s), an info dict: the shake's peak joint speeds (rad/s), per level the largest
    joint speed as a fraction of the iiwa's limit (> 1: the real arm could not do it; the
    simulated plant does not limit speeds), the peak feedforward torques (N·m), the path
    errors (m)).
    """
    from pydrake.trajectories import PiecewisePolynomial

    if not (np.isfinite(settle) and settle > 0):
        raise InvalidInputError(f"settle must be > 0 s, got {settle}")
    times = [t for t in arm.get_segment_times() if t < t_hold - 1e-6] + [t_hold]
    values = [arm.value(b).ravel() for b in times]
    rates = [arm.EvalDerivative(b, 1).ravel() for b in times[:-1]] + [np.zeros(7)]
    t_shake = t_hold + settle
    if turn is not None:
        tt = np.linspace(0.0, turn_time, int(np.ceil(turn_time / 0.02)) + 1)[1:]
        x, xd = _min_jerk(tt / turn_time)
        u = x * turn.s_knots[-1]
        times += list(t_hold + tt)
        values += list(turn(u))
        rates += list(turn(u, 1) * (xd * turn.s_knots[-1] / turn_time)[:, None])
        t_shake += turn_time
    times.append(t_shake - 1e-3)  # rest at the shaking pose until the shake begins
    values.append(path(0.0))
    rates.append(np.zeros(7))
    t = t_shake + np.linspace(0.0, profile.duration, int(np.ceil(profile.duration / dt)) + 1)
    s, sd, sdd = profile.displacement(t - t_shake)
    s = np.clip(s, 0.0, path.s_knots[-1])
    q, qs, qss = path(s), path(s, 1), path(s, 2)
    qd = qs * sd[:, None]
    qdd = qss * (sd**2)[:, None] + qs * sdd[:, None]
    limits = path.kin.plant.GetVelocityUpperLimits()[:7]
    level = profile.level(t - t_shake)
    fraction = [float(np.max(np.abs(qd[level == k]) / limits)) for k in range(len(profile.accelerations))]
    speeds = np.abs(qd).max(axis=0)
    tau = np.zeros_like(q)
    if feedforward:
        delta, delta_dot, tau = _feedforward_offset(path.kin, q, qd, qdd, path.hand_q, t, kp, kd)
        q, qd = q + delta, qd + delta_dot
    times += list(t)
    values += list(q)
    rates += list(qd)
    end = max(t_end if t_end is not None else 0.0, t[-1] + 0.1)
    times += [t[-1] + 0.05, end + 1.0]
    values += [path(0.0), path(0.0)]
    rates += [np.zeros(7), np.zeros(7)]
    traj = PiecewisePolynomial.CubicHermite(np.array(times), np.array(values).T, np.array(rates).T)
    info = {"max_joint_speed_rad_s": speeds.round(3).tolist(),
            "joint_speed_limit_fraction": [round(f, 3) for f in fraction],
            "max_feedforward_Nm": np.abs(tau).max(axis=0).round(2).tolist(),
            "path_error_m": path.path_error,
            "turn_path_error_m": turn.path_error if turn is not None else 0.0}
    return traj, t_shake, info

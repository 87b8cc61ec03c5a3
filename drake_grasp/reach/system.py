"""The reach field as a Drake system: desired palm pose from the Newton field, on line.

:class:`ReachFieldController` is thin: each tick it hands the current palm point to
:meth:`~drake_grasp.reach.field.ReachField.step` (the pure core) and turns the result into
a desired palm pose and velocity. What it is told to reach and avoid arrives on an
abstract port as a :class:`ReachTargets`; a new value (e.g. after a re-classification)
rebuilds the field on the next tick.

Frames: W world (arm base), H the hand frame ``hand_root`` (x out of the palm, z along
the fingers), C the *palm point*, a point fixed in H in front of the palm between the
fingers (``p_HC``) that the field steers; the field's attractor and repellers are
positions of C.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach.field import ReachField
from drake_grasp.reach.targets import ReachTargets

#: The palm point C in H (m): 3 cm in front of the palm, 10 cm up the fingers.
P_HC_DEFAULT = (0.03, 0.0, 0.10)


@dc.dataclass(frozen=True)
class _ControllerState:
    """Abstract state of the controller (replaced, never mutated)."""

    p_WC: np.ndarray  # current desired palm point (m)
    R_WH: RotationMatrix  # current desired hand orientation
    V_WH: np.ndarray  # desired spatial velocity of H: [w (rad/s), v (m/s)] in W
    R_start: RotationMatrix  # orientation the slerp starts from
    d_start: float  # distance to the attractor when the slerp started (m)
    progress: float  # slerp parameter in [0, 1], non-decreasing
    targets: ReachTargets | None = None
    field: ReachField | None = None
    rebuilds: int = 0  # how many times the field was (re)built
    speed: float = 0.0  # speed of the desired palm point over the last step (m/s)


class ReachFieldController(LeafSystem):
    """Desired palm pose and velocity from the attractor/repeller Newton field.

    Every ``period`` seconds (discrete, unrestricted update): if ``reach_targets`` holds a
    new field, rebuild the :class:`~drake_grasp.reach.field.ReachField` (step limit
    ``max_palm_speed * period``); if the measured palm point has fallen more than
    ``resync_distance`` behind the desired one, restart from the measured point; then take
    one Newton step, shortened so that the palm point speeds up by at most
    ``a = max_palm_acceleration`` (m/s^2) and brakes to rest at the attractor (speed at
    most ``sqrt(2 a d)``, ``d`` the distance left). The orientation is the slerp from the
    measured start orientation to the pre-grasp orientation, parameterised by the
    fraction of the distance to the attractor already covered (non-decreasing, at most
    ``max_angular_speed``).

    Why the field steps from the desired, not the measured, palm point: a step from the
    measured point puts the command one step ahead of a lagging palm, so the PD's lag
    would slow the reach, and near the attractor Newton's full step would act as a
    feedback gain of 1/period on the position error. The measured point starts the field
    and takes over whenever tracking is lost (also when the diff IK's collision dampers
    push the palm off the field's path).

    Why the braking: Newton's step stays at the speed limit until the last step, which
    lands on the attractor, so the commanded palm speed fell from ``max_palm_speed`` to 0
    in one period. That deceleration (25 m/s^2) is far beyond the arm's joint
    acceleration limits, and was the one tick with no diff IK solution of the reach.

    Ports (in declaration order):
        input ``palm_pose_measured`` (abstract RigidTransform): X_WH, the measured pose of
            ``hand_root`` in the world (m).
        input ``reach_targets`` (abstract :class:`ReachTargets`).
        output ``palm_pose_desired`` (abstract RigidTransform): X_WH desired.
        output ``palm_velocity_desired`` (6): V_WH desired, [angular (rad/s), linear
            (m/s) of H's origin], in W.
        output ``distance_to_pregrasp`` (1, m): |p_WC desired - attractor|.

    Raises (during a simulation step):
        InvalidInputError: NaN or inf on an input, or targets the field rejects (e.g.
            an attractor inside an obstacle).
    """

    def __init__(
        self,
        *,
        period: float = 0.01,
        max_palm_speed: float = 0.25,
        max_angular_speed: float = 1.0,
        max_palm_acceleration: float = 2.0,
        p_HC=P_HC_DEFAULT,
        influence_radius: float = 0.15,
        obstacle_radius: float = 0.05,
        resync_distance: float = 0.03,
        tol: float = 1e-4,
    ):
        super().__init__()
        for name, value in (
            ("period", period),
            ("max_palm_speed", max_palm_speed),
            ("max_angular_speed", max_angular_speed),
            ("max_palm_acceleration", max_palm_acceleration),
            ("resync_distance", resync_distance),
        ):
            if not (np.isfinite(value) and value > 0):
                raise InvalidInputError(f"{name} must be finite and > 0, got {value}")
        self._period = float(period)
        self._max_step = float(max_palm_speed) * self._period
        self._max_turn = float(max_angular_speed) * self._period
        self._max_accel = float(max_palm_acceleration)
        self._p_HC = np.asarray(p_HC, float)
        if self._p_HC.shape != (3,) or not np.all(np.isfinite(self._p_HC)):
            raise InvalidInputError(f"p_HC must be 3 finite numbers (m), got {p_HC!r}")
        self._field_kwargs = dict(
            influence_radius=influence_radius, obstacle_radius=obstacle_radius, max_step=self._max_step, tol=tol
        )
        self._resync = float(resync_distance)

        self._pose_in = self.DeclareAbstractInputPort("palm_pose_measured", AbstractValue.Make(RigidTransform()))
        self._targets_in = self.DeclareAbstractInputPort(
            "reach_targets", AbstractValue.Make(ReachTargets(np.zeros(3), np.eye(3)))
        )
        initial = _ControllerState(np.zeros(3), RotationMatrix(), np.zeros(6), RotationMatrix(), 0.0, 0.0)
        self._state = self.DeclareAbstractState(AbstractValue.Make(initial))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._update)
        only_state = {self.abstract_state_ticket(self._state)}
        self.DeclareAbstractOutputPort(
            "palm_pose_desired", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose, only_state
        )
        self.DeclareVectorOutputPort("palm_velocity_desired", 6, self._calc_velocity, only_state)
        self.DeclareVectorOutputPort("distance_to_pregrasp", 1, self._calc_distance, only_state)

    # -- helpers ------------------------------------------------------------------
    @property
    def p_HC(self) -> np.ndarray:
        return self._p_HC.copy()

    def state(self, context) -> _ControllerState:
        """The controller's state in its own ``context`` (for logs and tests)."""
        return context.get_abstract_state(self._state).get_value()

    def _read_inputs(self, context) -> tuple[np.ndarray, RotationMatrix, ReachTargets]:
        X = self._pose_in.Eval(context)
        p, R = X.translation(), X.rotation().matrix()
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(R))):
            raise InvalidInputError(
                f"ReachFieldController input 'palm_pose_measured' holds NaN or inf "
                f"(t = {context.get_time():.3f} s): p_WH = {p.tolist()}"
            )
        targets = self._targets_in.Eval(context)
        if not isinstance(targets, ReachTargets):
            raise InvalidInputError(f"input 'reach_targets' must hold a ReachTargets, got {type(targets).__name__}")
        return X.multiply(self._p_HC), X.rotation(), targets

    def _field_for(self, targets: ReachTargets) -> ReachField:
        return ReachField(
            targets.pregrasp_position[None, :],
            targets.obstacle_sets,
            (targets.target_entropy, targets.obstacle_entropies),
            **self._field_kwargs,
        )

    # -- events -------------------------------------------------------------------
    def _initialize(self, context, state) -> None:
        p_WC, R_WH, targets = self._read_inputs(context)
        d = float(np.linalg.norm(p_WC - targets.pregrasp_position))
        new = _ControllerState(p_WC, R_WH, np.zeros(6), R_WH, d, 0.0, targets, self._field_for(targets), 1)
        state.get_mutable_abstract_state(self._state).set_value(new)

    def _update(self, context, state) -> None:
        s: _ControllerState = context.get_abstract_state(self._state).get_value()
        p_meas, _, targets = self._read_inputs(context)
        field, rebuilds = s.field, s.rebuilds
        R_start, d_start, progress = s.R_start, s.d_start, s.progress
        p = s.p_WC
        if field is None or not targets.same_field(s.targets):
            field, rebuilds = self._field_for(targets), rebuilds + 1
            if s.targets is None or not np.array_equal(targets.pregrasp_position, s.targets.pregrasp_position):
                R_start, progress = s.R_WH, 0.0
                d_start = float(np.linalg.norm(p - targets.pregrasp_position))
        if np.linalg.norm(p - p_meas) > self._resync:
            p = p_meas
        p_next = field.step(p)
        # Speed ramp and braking (see the class docstring); the step keeps its direction.
        step = p_next - p
        length = float(np.linalg.norm(step))
        d_left = float(np.linalg.norm(p - targets.pregrasp_position))
        a, dt = self._max_accel, self._period
        allowed = min(s.speed + a * dt, math.sqrt(2.0 * a * d_left)) * dt
        if length > allowed:
            p_next = p + step * (allowed / length)
            length = allowed
        # Orientation: slerp by the fraction of the distance covered, never backwards.
        d = float(np.linalg.norm(p_next - targets.pregrasp_position))
        goal = 1.0 - d / d_start if d_start > field.tol else 1.0
        R_goal = RotationMatrix(targets.pregrasp_rotation)
        angle = R_start.InvertAndCompose(R_goal).ToAngleAxis().angle()
        max_ds = self._max_turn / angle if angle > 1e-9 else 1.0
        progress = float(np.clip(goal, progress, progress + max_ds))
        progress = min(progress, 1.0)
        R_next = _slerp(R_start, R_goal, progress)
        # Velocity of H's origin and H's angular velocity over this step.
        p_H0 = p - s.R_WH.multiply(self._p_HC)
        p_H1 = p_next - R_next.multiply(self._p_HC)
        w = s.R_WH.InvertAndCompose(R_next).ToAngleAxis()
        omega = s.R_WH.multiply(w.axis() * w.angle()) / self._period
        V = np.r_[omega, (p_H1 - p_H0) / self._period]
        new = _ControllerState(p_next, R_next, V, R_start, d_start, progress, targets, field, rebuilds, length / dt)
        state.get_mutable_abstract_state(self._state).set_value(new)

    # -- outputs ------------------------------------------------------------------
    def _calc_pose(self, context, output) -> None:
        s = self.state(context)
        output.set_value(RigidTransform(s.R_WH, s.p_WC - s.R_WH.multiply(self._p_HC)))

    def _calc_velocity(self, context, output: BasicVector) -> None:
        output.SetFromVector(self.state(context).V_WH)

    def _calc_distance(self, context, output: BasicVector) -> None:
        s = self.state(context)
        d = np.linalg.norm(s.p_WC - s.targets.pregrasp_position) if s.targets is not None else np.inf
        output.SetFromVector([d])


def _slerp(R0: RotationMatrix, R1: RotationMatrix, s: float) -> RotationMatrix:
    from pydrake.common.eigen_geometry import Quaternion

    q0, q1 = R0.ToQuaternion(), R1.ToQuaternion()
    return RotationMatrix(Quaternion(q0.slerp(s, q1).wxyz()))

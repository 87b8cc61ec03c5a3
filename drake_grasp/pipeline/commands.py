"""Phase-dependent commands: the palm pose the diff IK tracks, and the hand's joint targets.

The systems read the sequencer's ``phase`` port (index, phase start (s), lift start,
hold start) and switch between their inputs; neither holds state.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.pipeline.sequencer import APPROACH, ENCLOSE, GRIP, LIFT, REACH, TURN


def min_jerk(u: float) -> tuple[float, float]:
    """(s, ds/du) of the minimum-jerk profile 10u³ − 15u⁴ + 6u⁵, u clipped to [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5, 30 * u**2 - 60 * u**3 + 30 * u**4


def palm_command(phase: int, t: float, phase_start: float, *, p_pre, p_grasp, p_lift, approach: float,
                 lift: float) -> tuple[np.ndarray, np.ndarray]:
    """(p_WH desired (3, m), v_WH (3, m/s)) for the phases after the reach (pure).

    Approach: minimum jerk from ``p_pre`` to ``p_grasp`` over ``approach`` s; enclose and
    grip: at ``p_grasp``; lift: minimum jerk to ``p_lift`` over ``lift`` s; then at ``p_lift``.
    """
    p_pre, p_grasp, p_lift = (np.asarray(p, float) for p in (p_pre, p_grasp, p_lift))
    if phase == APPROACH:
        s, ds = min_jerk((t - phase_start) / approach)
        return p_pre + s * (p_grasp - p_pre), ds / approach * (p_grasp - p_pre)
    if phase in (ENCLOSE, GRIP):
        return p_grasp, np.zeros(3)
    if phase == LIFT:
        s, ds = min_jerk((t - phase_start) / lift)
        return p_grasp + s * (p_lift - p_grasp), ds / lift * (p_lift - p_grasp)
    return p_lift, np.zeros(3)


class PalmCommand(LeafSystem):
    """The diff IK's palm target: the reach field's during the reach, then the approach,
    the grasp pose, the lift and the held pose of :func:`palm_command`, all with the
    pre-grasp orientation.

    With ``hold_orientation`` (after a joint-space ``turn``, which leaves the palm in the
    pre-grasp orientation) the reach takes only the field's palm point ``p_HC`` and its
    velocity, with the pre-grasp orientation: the field's own orientation is a slerp from
    the start orientation by the distance covered, which would turn the palm back. During
    the ``turn`` the field's command is passed through (the diff IK plays the joint move).

    Ports (in declaration order):
        input ``phase`` (4): the sequencer's.
        input ``reach_pose_desired`` (abstract RigidTransform), ``reach_velocity_desired``
            (6): the reach field controller's X_WH and V_WH (rad/s, m/s; W).
        output ``palm_pose_desired`` (abstract RigidTransform): X_WH (m).
        output ``palm_velocity_desired`` (6): V_WH feedforward [angular, linear].
        output ``clearance_active`` (n): 1 per diff-IK clearance obstacle, except the
            target (index ``target_index``) after the reach: the hand must touch it then.
    """

    def __init__(self, X_pre, X_grasp, X_lift, *, approach: float, lift: float, n_clearance: int = 0,
                 target_index: int | None = None, hold_orientation: bool = False, p_HC=(0.0, 0.0, 0.0)):
        super().__init__()
        self._R = X_pre.rotation()
        self._hold, self._p_HC = bool(hold_orientation), np.asarray(p_HC, float)
        self._p = dict(p_pre=X_pre.translation(), p_grasp=X_grasp.translation(), p_lift=X_lift.translation())
        self._approach, self._lift = float(approach), float(lift)
        self._phase = self.DeclareVectorInputPort("phase", 4)
        self._pose = self.DeclareAbstractInputPort("reach_pose_desired", AbstractValue.Make(RigidTransform()))
        self._vel = self.DeclareVectorInputPort("reach_velocity_desired", 6)
        self.DeclareAbstractOutputPort("palm_pose_desired", lambda: AbstractValue.Make(RigidTransform()),
                                       self._calc_pose)
        self.DeclareVectorOutputPort("palm_velocity_desired", BasicVector(6), self._calc_velocity)
        self._n, self._target = int(n_clearance), target_index
        self.DeclareVectorOutputPort("clearance_active", BasicVector(self._n), self._calc_active,
                                     {self._phase.ticket()})

    def _command(self, context):
        phase, start = self._phase.Eval(context)[:2]
        return palm_command(int(phase), context.get_time(), float(start), approach=self._approach, lift=self._lift,
                            **self._p)

    def _reach_held(self, context):
        """The field's palm point and its velocity, with the pre-grasp orientation: (X_WH, V_WH)."""
        X, V = self._pose.Eval(context), np.asarray(self._vel.Eval(context), float)
        r = X.rotation().multiply(self._p_HC)
        p_C, v_C = X.translation() + r, V[3:] + np.cross(V[:3], r)
        return RigidTransform(self._R, p_C - self._R.multiply(self._p_HC)), np.r_[np.zeros(3), v_C]

    def _calc_pose(self, context, output) -> None:
        phase = int(self._phase.Eval(context)[0])
        if phase in (TURN, REACH):
            output.set_value(self._reach_held(context)[0] if self._hold and phase == REACH else self._pose.Eval(context))
            return
        output.set_value(RigidTransform(self._R, self._command(context)[0]))

    def _calc_velocity(self, context, output) -> None:
        phase = int(self._phase.Eval(context)[0])
        if phase in (TURN, REACH):
            output.SetFromVector(self._reach_held(context)[1] if self._hold and phase == REACH else self._vel.Eval(context))
            return
        output.SetFromVector(np.r_[np.zeros(3), self._command(context)[1]])

    def _calc_active(self, context, output) -> None:
        active = np.ones(self._n)
        if self._target is not None and int(self._phase.Eval(context)[0]) not in (TURN, REACH):
            active[self._target] = 0.0
        output.SetFromVector(active)


class HandCommandSelector(LeafSystem):
    """The hand's joint targets by phase: the preshape during reach and approach, the
    enclose planner's trajectory during the enclose, the supervisor's from the grip on.

    The supervisor starts one control tick after the sequencer enters ``grip`` (both update
    at the same instant and the supervisor reads the phase from before the update); until it
    has left its own ``approach`` (its ``phase`` index 0) its command is still its initial
    state's, an open hand, so the enclose planner's command is kept until then (when the
    optional ``supervisor_phase`` input is connected). Without it the fingers were
    commanded open for one tick at the hand-off and sprang ~2 cm off the object.

    Ports (in declaration order):
        input ``phase`` (4): the sequencer's.
        input ``enclose_state_desired`` (32), ``supervisor_state_desired`` (32): Allegro
            joint targets (rad) and velocities (rad/s).
        output ``hand_state_desired`` (32).
        input ``supervisor_phase`` (3, optional): the supervisor's ``phase`` output.
    """

    def __init__(self, preshape):
        super().__init__()
        self._preshape = np.r_[np.asarray(preshape, float), np.zeros(16)]
        self._phase = self.DeclareVectorInputPort("phase", 4)
        self._enclose = self.DeclareVectorInputPort("enclose_state_desired", 32)
        self._supervisor = self.DeclareVectorInputPort("supervisor_state_desired", 32)
        self.DeclareVectorOutputPort("hand_state_desired", BasicVector(32), self._calc)
        self._supervisor_phase = self.DeclareVectorInputPort("supervisor_phase", 3)

    def _supervisor_started(self, context) -> bool:
        if not self._supervisor_phase.HasValue(context):
            return True
        return int(self._supervisor_phase.Eval(context)[0]) > 0  # past the supervisor's "approach"

    def _calc(self, context, output) -> None:
        phase = int(self._phase.Eval(context)[0])
        if phase < ENCLOSE:
            output.SetFromVector(self._preshape)
        elif phase == ENCLOSE or not self._supervisor_started(context):
            output.SetFromVector(self._enclose.Eval(context))
        else:
            output.SetFromVector(self._supervisor.Eval(context))


class PhaseAtLeast(LeafSystem):
    """1 once the sequencer's phase index is at least ``phase``, else 0.

    Ports: input ``phase`` (4), output ``active`` (1).
    """

    def __init__(self, phase: int):
        super().__init__()
        self._at = int(phase)
        self._phase = self.DeclareVectorInputPort("phase", 4)
        self.DeclareVectorOutputPort("active", BasicVector(1), lambda c, o: o.SetFromVector(
            [1.0 if int(self._phase.Eval(c)[0]) >= self._at else 0.0]), {self._phase.ticket()})


class PhaseWindow(LeafSystem):
    """[1 while the sequencer's phase index is ``phase`` else 0, the phase's start time (s)]:
    e.g. the diff IK's ``joint_move`` input during the ``turn``.

    Ports: input ``phase`` (4), output ``window`` (2).
    """

    def __init__(self, phase: int):
        super().__init__()
        self._at = int(phase)
        self._phase = self.DeclareVectorInputPort("phase", 4)
        self.DeclareVectorOutputPort("window", BasicVector(2), self._calc, {self._phase.ticket()})

    def _calc(self, context, output) -> None:
        phase, start = self._phase.Eval(context)[:2]
        output.SetFromVector([1.0 if int(phase) == self._at else 0.0, start])

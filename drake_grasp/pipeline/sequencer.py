"""The phase sequencer: which phase of the grasp the pipeline is in, and why it switched.

Phases (:data:`PHASES`) and their switches (:func:`sequencer_step`, pure):

* ``turn`` (only when the config has a ``turn_duration``: a joint-space move planned
  before the simulation, :mod:`drake_grasp.pipeline.turn`): the run starts here, logged as a
  switch ``reach → turn`` at t = 0 with the planner's reason; after ``turn_duration`` +
  ``turn_settle`` → ``reach`` (the field does the rest).
* ``reach``: the reach field and diff IK drive the palm to the pre-grasp stand-off. When
  the measured palm point has been within ``position_tol`` and ``angle_tol`` of the
  pre-grasp pose for ``arrive_dwell`` s → ``approach``; ``reach_timeout`` after the
  reach began → ``failed`` (unreachable).
* ``approach``: the palm moves along its normal to the grasp pose (``timing.approach``),
  then stays still ``approach_settle`` s; once the measured palm point is within
  ``position_tol`` of the grasp pose → ``enclose`` (not within 1 s more → ``failed``: the
  arm's limits or collision dampers hold it back).
* ``enclose``: the minimum-momentum enclose plan brings the fingertips to the object
  (``timing.enclose`` + ``enclose_settle``) → ``grip``.
* ``grip``: the adaptation supervisor closes any finger still short of contact and
  switches to impedance control; ``grip_settle`` s after the supervisor reports ``hold``
  → ``lift`` (after ``close + 1`` s without it → ``failed``).
* ``lift``: the palm rises by the lift height (``timing.lift``) → ``hold``.
* ``hold``: the grasp is held, monitored and adapted by the supervisor; after
  ``timing.hold`` → ``done``; if the object has sunk below ``drop_height`` of the lift →
  ``failed`` (dropped).
* ``done``, ``failed``: terminal.

Every switch is appended to the log as ``(t, from, to, reason)``.
"""

from __future__ import annotations

import copy
import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.errors import InvalidInputError
from drake_grasp.pipeline.scenario import PipelineTiming

PHASES = ("turn", "reach", "approach", "enclose", "grip", "lift", "hold", "done", "failed")
TURN, REACH, APPROACH, ENCLOSE, GRIP, LIFT, HOLD, DONE, FAILED = range(len(PHASES))
SUPERVISOR_HOLD = 2  # Supervisor phase index of "hold" (and above: adapt, gait, safe_hold)


@dc.dataclass(frozen=True)
class SequencerConfig:
    """Constants of :func:`sequencer_step` (s, m, rad).

    ``turn_duration`` (s) is the planned joint-space move's (None: no ``turn`` phase) and
    ``turn_reason`` why it was chosen (logged).
    """

    timing: PipelineTiming = dc.field(default_factory=PipelineTiming)
    position_tol: float = 0.01
    angle_tol: float = 0.05
    lift_height: float = 0.10
    drop_height: float = 0.5
    turn_duration: float | None = None
    turn_reason: str = ""
    turn_settle: float = 0.1


@dc.dataclass
class SequencerState:
    phase: int = REACH
    phase_start: float = 0.0
    inside_since: float = np.inf  # reach: within the arrival tolerances since
    hold_since: float = np.inf  # grip: the supervisor in hold since
    lift_start: float = np.inf
    hold_start: float = np.inf
    log: list = dc.field(default_factory=list)


def _switch(s: SequencerState, t: float, to: int, reason: str) -> None:
    s.log.append((round(t, 4), PHASES[s.phase], PHASES[to], reason))
    s.phase, s.phase_start = to, t
    if to == LIFT:
        s.lift_start = t
    if to == HOLD:
        s.hold_start = t


def sequencer_step(s: SequencerState, cfg: SequencerConfig, t: float, *, palm_error, supervisor_phase: int,
                   object_rise: float, grasp_error: float = 0.0) -> SequencerState:
    """One sample (pure: returns a new state).

    Args:
        palm_error: (position error (m), angle error (rad)) of the measured palm point
            and hand orientation from the pre-grasp pose.
        supervisor_phase: the adaptation supervisor's phase index.
        grasp_error: distance of the measured palm point from its place at the grasp pose (m).
        object_rise: how far the object's origin is above where it started (m).
    """
    s = copy.deepcopy(s)
    tm, dt = cfg.timing, t - s.phase_start
    if s.phase == TURN:
        if cfg.turn_duration is None or dt >= cfg.turn_duration + cfg.turn_settle - 1e-9:
            dp, da = palm_error
            _switch(s, t, REACH, f"joint-space move done ({1e3 * dp:.0f} mm, {np.degrees(da):.1f} deg from the "
                                 "pre-grasp); the field takes over")
    elif s.phase == REACH:
        dp, da = palm_error
        if dp <= cfg.position_tol and da <= cfg.angle_tol:
            s.inside_since = min(s.inside_since, t)
            if t - s.inside_since >= tm.arrive_dwell - 1e-9:
                _switch(s, t, APPROACH, f"pre-grasp reached ({1e3 * dp:.1f} mm, {np.degrees(da):.1f} deg)")
        else:
            s.inside_since = np.inf
        if s.phase == REACH and dt >= tm.reach_timeout - 1e-9:
            _switch(s, t, FAILED, f"unreachable: pre-grasp not reached in {tm.reach_timeout:g} s "
                                  f"({1e3 * dp:.0f} mm, {np.degrees(da):.1f} deg off)")
    elif s.phase == APPROACH:
        if dt >= tm.approach + tm.approach_settle - 1e-9 and grasp_error <= cfg.position_tol:
            _switch(s, t, ENCLOSE, f"at the grasp pose ({1e3 * grasp_error:.1f} mm)")
        elif dt >= tm.approach + tm.approach_settle + 1.0 - 1e-9:
            _switch(s, t, FAILED, f"unreachable: the palm stopped {1e3 * grasp_error:.0f} mm from the grasp pose")
    elif s.phase == ENCLOSE:
        if dt >= tm.enclose + tm.enclose_settle - 1e-9:
            _switch(s, t, GRIP, "enclose plan played")
    elif s.phase == GRIP:
        if supervisor_phase >= SUPERVISOR_HOLD:
            s.hold_since = min(s.hold_since, t)
            if t - s.hold_since >= tm.grip_settle - 1e-9:
                _switch(s, t, LIFT, "impedance grip settled")
        elif dt >= tm.close + 1.0:
            _switch(s, t, FAILED, "the supervisor never reached its hold")
    elif s.phase == LIFT:
        if dt >= tm.lift - 1e-9:
            _switch(s, t, HOLD, "lifted")
    elif s.phase == HOLD:
        if object_rise < cfg.drop_height * cfg.lift_height:
            _switch(s, t, FAILED, f"dropped: the object is {1e3 * object_rise:.0f} mm above its start")
        elif dt >= tm.hold - 1e-9:
            _switch(s, t, DONE, f"held {tm.hold:g} s")
    return s


class PhaseSequencer(LeafSystem):
    """The phase machine of the module docstring, sampled every ``period`` s.

    Ports (in declaration order):
        input ``palm_pose_measured`` (abstract RigidTransform): X_WH of ``hand_root`` (m).
        input ``supervisor_phase`` (3): the supervisor's ``phase`` output (index first).
        input ``object_state`` (13): the station's (quaternion, position (m), velocities).
        output ``phase`` (4): phase index (:data:`PHASES`), its start time (s), the lift's
            start and the hold's start (s; inf until they happen).
        output ``phase_log`` (abstract list of (t, from, to, reason)).

    Args:
        X_pre: the pre-grasp pose X_WH (RigidTransform).
        p_HC: the palm point in H (m), whose distance to the pre-grasp counts.
        config: :class:`SequencerConfig`.
        X_grasp: the grasp pose X_WH (default: ``X_pre``, i.e. no approach check).
    """

    def __init__(self, X_pre, p_HC, config: SequencerConfig | None = None, *, period: float = 0.01,
                 X_grasp=None):
        super().__init__()
        if not (np.isfinite(period) and period > 0):
            raise InvalidInputError(f"sequencer period must be > 0 s, got {period}")
        self.config = config or SequencerConfig()
        self.config.timing.validate()
        td, ts = self.config.turn_duration, self.config.turn_settle
        if td is not None and not (np.isfinite(td) and td > 0):
            raise InvalidInputError(f"turn_duration must be None (no turn) or a finite time > 0 s, got {td}")
        if not (np.isfinite(ts) and ts >= 0):
            raise InvalidInputError(f"turn_settle must be a finite time >= 0 s, got {ts}")
        self._X_pre, self._p_HC = X_pre, np.asarray(p_HC, float)
        self._p_pre = X_pre.multiply(self._p_HC)
        self._p_grasp = (X_grasp or X_pre).multiply(self._p_HC)
        self._pose = self.DeclareAbstractInputPort("palm_pose_measured", AbstractValue.Make(RigidTransform()))
        self._sup = self.DeclareVectorInputPort("supervisor_phase", 3)
        self._obj = self.DeclareVectorInputPort("object_state", 13)
        self._state = self.DeclareAbstractState(AbstractValue.Make(SequencerState()))
        self._z0 = self.DeclareDiscreteState(1)  # the object's starting height (m)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        ticket = {self.abstract_state_ticket(self._state)}
        self.DeclareVectorOutputPort("phase", BasicVector(4), self._calc_phase, ticket)
        self.DeclareAbstractOutputPort("phase_log", lambda: AbstractValue.Make([]),
                                       lambda c, o: o.set_value(list(self.state(c).log)), ticket)

    def state(self, context) -> SequencerState:
        return context.get_abstract_state(int(self._state)).get_value()

    def palm_error(self, X_WH) -> tuple[float, float]:
        dp = float(np.linalg.norm(X_WH.multiply(self._p_HC) - self._p_pre))
        da = float(X_WH.rotation().InvertAndCompose(self._X_pre.rotation()).ToAngleAxis().angle())
        return dp, da

    def _initialize(self, context, state) -> None:
        z = float(self._obj.Eval(context)[6])
        if not np.isfinite(z):
            raise InvalidInputError("PhaseSequencer input 'object_state' holds NaN")
        state.get_mutable_discrete_state(int(self._z0)).SetFromVector([z])
        s = SequencerState(phase_start=context.get_time())
        if self.config.turn_duration is not None:
            _switch(s, context.get_time(), TURN, self.config.turn_reason or "joint-space move")
        state.get_mutable_abstract_state(int(self._state)).set_value(s)

    def _update(self, context, state) -> None:
        s = self.state(context)
        if s.phase in (DONE, FAILED):
            return
        X = self._pose.Eval(context)
        if not np.all(np.isfinite(X.GetAsMatrix4())):
            raise InvalidInputError(f"PhaseSequencer input 'palm_pose_measured' holds NaN (t = {context.get_time():.3f} s)")
        rise = float(self._obj.Eval(context)[6]) - float(context.get_discrete_state(int(self._z0)).value()[0])
        grasp_error = float(np.linalg.norm(X.multiply(self._p_HC) - self._p_grasp))
        new = sequencer_step(s, self.config, context.get_time(), palm_error=self.palm_error(X),
                             supervisor_phase=int(self._sup.Eval(context)[0]), object_rise=rise,
                             grasp_error=grasp_error)
        state.get_mutable_abstract_state(int(self._state)).set_value(new)

    def _calc_phase(self, context, output) -> None:
        s = self.state(context)
        output.SetFromVector([s.phase, s.phase_start, s.lift_start, s.hold_start])

"""The adaptation supervisor system: position control to contact, then impedance control,
stability monitoring, force adaptation and finger gaiting (HFTS §IV–V).

:class:`Supervisor` only declares ports and state and calls the pure phase machine:
:mod:`~drake_grasp.adaptation.supervisor_config` (the constants),
:mod:`~drake_grasp.adaptation.supervisor_step` (close, hold, adapt, safe hold) and
:mod:`~drake_grasp.adaptation.gait_phase` (gaits). Its names are re-exported here.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_grasp.adaptation.controller_config import ControllerConfig
from drake_grasp.adaptation.gait_phase import gait_goal, grasp_stiffness, lifted_target, two_fingers_hold
from drake_grasp.adaptation.grasp import HAND_CLOSED
from drake_grasp.adaptation.impedance import DEFAULT_STIFFNESS, ImpedanceParams
from drake_grasp.adaptation.supervisor_config import (ADAPTATION_MODES, APPROACH, CLOSE, HOLD, PHASES,
                                                      SupervisorConfig)
from drake_grasp.adaptation.supervisor_state import SupervisorState
from drake_grasp.adaptation.supervisor_step import close_step, close_to_contact, step

__all__ = ["ADAPTATION_MODES", "APPROACH", "CLOSE", "DEFAULT_STIFFNESS", "HOLD", "PHASES", "Supervisor",
           "SupervisorConfig", "SupervisorState", "close_step", "close_to_contact", "gait_goal", "grasp_stiffness",
           "lifted_target", "step", "two_fingers_hold"]

INPUTS = (("hand_state", 32), ("tactile", 57), ("tactile_valid", 3), ("rest_length_measured", 3),
          ("fingertip_positions", 9), ("stability", 4), ("stiffness_adapted", 3), ("rest_length_target", 3),
          ("gait_plan", 8))


class Supervisor(LeafSystem):
    """The phase machine of :mod:`~drake_grasp.adaptation.supervisor_step`, sampled at ``period`` (s).

    Args:
        config: the supervisor's constants (validated here).
        impedance: the impedance controller's constants; the supervisor bounds K by its
            ``max_stiffness`` and estimates the load with its ``centre_stiffness``.
        period: sample period, s.
        start_phase: None: the supervisor runs on the absolute times of ``config``
            (``close_start``, ``monitor_start``) from the preshape. An index: an input
            ``pipeline_phase`` is declared, and the supervisor does nothing until that
            input's phase index reaches ``start_phase``; it then closes from the hand
            configuration measured at that moment (:func:`close_step`) and counts decisions
            from the input's hold start (``monitor_start``).
        q_closed: the close's joint targets with ``start_phase`` (16, rad; default ``HAND_CLOSED``).

    Ports:
        input ``hand_state`` (32): measured Allegro state (rad, rad/s).
        input ``tactile`` (57, N) and ``tactile_valid`` (3).
        input ``rest_length_measured`` (3, m) and ``fingertip_positions`` (9, m, H).
        input ``stability`` (4) and ``stiffness_adapted`` (3, N/m), ``rest_length_target``
            (3, m) from the estimator.
        input ``gait_plan`` (8): request id, fingertip (1 index, 2 middle, -1 none), p̂
            (3, m, H), objective, plan time (ms), nodes explored.
        input ``pipeline_phase`` (4, only with ``start_phase``): phase index, phase start,
            lift start, hold start (s).
        output ``hand_state_desired`` (32): joint targets (rad) and zero velocities.
        output ``stiffness`` (3, N/m): K for the impedance controller.
        output ``grasp_stiffness`` (3, N/m): the grasp's K for the stability estimator and the
            records: ``stiffness``, except during an isotropic gait (``gait_isotropic``), when
            it is the K from before the gait (the isotropic K is a temporary command the
            model never saw in training: fed to the estimator it aborted every gait).
        output ``rest_length`` (3, m): ℓ.
        output ``gait_target`` (4): gaiting fingertip (-1 none) and the spring's anchor (3, m, H).
        output ``gait_goal`` (4): the gaiting fingertip (-1 while none is engaged) and its p̂
            (3, m, H), without the lifted path's moving anchor, for the gaiting statistics.
        output ``impedance_enabled`` (1): 1 from ``hold`` on.
        output ``grasp_centre`` (4): on (0/1), c (3, m, H).
        output ``gait_request`` (4): request id, L* (3, m).
        output ``phase`` (3): phase index (``PHASES``), number of switch-log entries (phase
            switches and the in-phase notes "gait refused", "switch finger"), gaits started.
        output ``switch_log`` (abstract list of (t, from, to, reason)).
    """

    def __init__(self, config: SupervisorConfig | None = None, *, impedance: ImpedanceParams | None = None,
                 period: float = 0.01, start_phase: int | None = None, q_closed=HAND_CLOSED):
        super().__init__()
        self.config = config or SupervisorConfig()
        self.impedance = impedance or ImpedanceParams()
        ControllerConfig(impedance=self.impedance, supervisor=self.config).validate()  # K0 within the bound too
        self._period = float(period)
        self._start_phase = None if start_phase is None else int(start_phase)
        self._q_closed = np.asarray(q_closed, float)
        self._in = {name: self.DeclareVectorInputPort(name, n) for name, n in INPUTS}
        if self._start_phase is not None:
            self._pipeline = self.DeclareVectorInputPort("pipeline_phase", 4)
            self._close_from = self.DeclareDiscreteState(17)  # t0 (s), q_from (16, rad)
        self._state = self.DeclareAbstractState(AbstractValue.Make(SupervisorState()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedUnrestrictedUpdateEvent(self._update)
        ticket = {self.abstract_state_ticket(self._state)}
        self.DeclareVectorOutputPort("hand_state_desired", BasicVector(32), self._desired, ticket)
        outputs = (("stiffness", 3, lambda s: s.stiffness), ("grasp_stiffness", 3, grasp_stiffness),
                   ("rest_length", 3, lambda s: s.rest_length), ("gait_target", 4, lambda s: s.gait),
                   ("gait_goal", 4, gait_goal),
                   ("impedance_enabled", 1, lambda s: [1.0 if s.phase >= HOLD else 0.0]),
                   ("grasp_centre", 4, lambda s: s.centre),
                   ("gait_request", 4, lambda s: np.r_[s.request_id, s.request_target]),
                   ("phase", 3, lambda s: [s.phase, len(s.log), s.gaits]))
        for name, size, value in outputs:
            self.DeclareVectorOutputPort(name, BasicVector(size), self._writer(value), ticket)
        self.DeclareAbstractOutputPort("switch_log", lambda: AbstractValue.Make([]), lambda c, o: o.set_value(
            list(self._s(c).log)), ticket)

    def _writer(self, value):
        def calc(context, output):
            output.SetFromVector(value(self._s(context)))
        return calc

    def _s(self, context) -> SupervisorState:
        return context.get_abstract_state(int(self._state)).get_value()

    def _desired(self, context, output):
        output.SetFromVector(np.r_[self._s(context).q_target, np.zeros(16)])

    def _update(self, context, state):
        cfg = self.config
        if self._start_phase is not None:
            phase, _, _, hold_start = self._pipeline.Eval(context)
            if int(phase) < self._start_phase:
                return
        e = {name: port.Eval(context) for name, port in self._in.items()}
        tip_force = e["tactile"].reshape(3, 19).sum(axis=1)
        s, t = self._s(context), context.get_time()
        if self._start_phase is not None and s.phase in (APPROACH, CLOSE):
            x = context.get_discrete_state(int(self._close_from)).value()
            if s.phase == APPROACH:
                x = np.r_[t, e["hand_state"][:16]]
                state.get_mutable_discrete_state(int(self._close_from)).SetFromVector(x)
            new = close_step(s, cfg, t, t0=float(x[0]), q_from=x[1:], hand_q=e["hand_state"][:16],
                             tip_force=tip_force, rest_length=e["rest_length_measured"],
                             fingertips=e["fingertip_positions"], q_closed=self._q_closed)
        else:
            if self._start_phase is not None:
                cfg = dataclasses.replace(cfg, monitor_start=float(hold_start))
            target = np.r_[e["stiffness_adapted"], e["rest_length_target"]]
            new = step(s, cfg, t, hand_q=e["hand_state"][:16], tip_force=tip_force,
                       tactile_valid=e["tactile_valid"], rest_length=e["rest_length_measured"],
                       stability=e["stability"], estimate=target, plan=e["gait_plan"],
                       fingertips=e["fingertip_positions"], dt=self._period, impedance=self.impedance)
        state.get_mutable_abstract_state(int(self._state)).set_value(new)

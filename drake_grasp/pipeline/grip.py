"""The adaptation supervisor inside the pipeline: it starts when the grip phase does.

:class:`~drake_grasp.adaptation.supervisor.Supervisor` runs on absolute times from its
config (``close_start``, ``monitor_start``) and closes the fingers from the grasp's fixed
preshape. In the pipeline neither is known in advance: the reach takes as long as it
takes, and the enclose has already brought the fingers (most of the way) to the object.
:class:`PipelineSupervisor` therefore

* does nothing until the sequencer's phase reaches ``grip``;
* replaces the supervisor's ``close`` with :func:`close_step`: the same position control
  to contact (each of thumb, index, middle freezes at ``contact_force`` N on its tactile
  array), but from the hand configuration measured when the grip began, not from
  ``HAND_PRESHAPE`` (which would reopen the fingers the enclose closed);
* then hands every sample to the supervisor's own :func:`~drake_grasp.adaptation.supervisor.step`
  with ``monitor_start`` set to the hold's start (the sequencer's, i.e. the end of the lift,
  as in the adaptation episodes).
"""

from __future__ import annotations

import copy
import dataclasses as dc

import numpy as np

from drake_grasp.adaptation.grasp import HAND_CLOSED
from drake_grasp.adaptation.supervisor import (
    APPROACH, CLOSE, Supervisor, SupervisorConfig, SupervisorState, _switch, close_to_contact, step,
)
from drake_grasp.pipeline.sequencer import GRIP


def close_step(s: SupervisorState, cfg: SupervisorConfig, t: float, *, t0: float, q_from, hand_q, tip_force,
               rest_length, fingertips, q_closed=HAND_CLOSED) -> SupervisorState:
    """One sample of position control to contact from ``q_from`` (measured at ``t0``), pure.

    Unfrozen fingers move toward ``q_closed`` (default the scripted grasp's ``HAND_CLOSED``;
    an HFTS grasp's closing targets) along a minimum-jerk profile over
    ``cfg.close_duration``; a finger whose tactile sum exceeds ``cfg.contact_force`` keeps
    its measured joints. With all three touching, or ``close_duration + 0.2`` s after
    ``t0``, the hold begins as in the supervisor (K0, ℓ = L − squeeze depth, the grasp
    centre at the fingertips' centroid).
    """
    s = copy.deepcopy(s)
    if s.phase == APPROACH:
        s.q_target = np.asarray(hand_q, float).copy()
        _switch(s, t, CLOSE, "grip: close to contact from the enclosed hand")
    close_to_contact(s, cfg, t, t0=t0, q_from=q_from, q_closed=q_closed, hand_q=hand_q, tip_force=tip_force,
                     rest_length=rest_length, fingertips=fingertips)
    return s


class PipelineSupervisor(Supervisor):
    """The supervisor, started by the pipeline's sequencer (module docstring).

    Ports: those of :class:`~drake_grasp.adaptation.supervisor.Supervisor`, then input
    ``pipeline_phase`` (4): the sequencer's ``phase`` (index, phase start, lift start,
    hold start; s).

    Args:
        q_closed: the close's joint targets (16, rad; default ``HAND_CLOSED``).
    """

    def __init__(self, config: SupervisorConfig | None = None, *, period: float = 0.01, q_closed=HAND_CLOSED):
        super().__init__(config, period=period)
        self._q_closed = np.asarray(q_closed, float)
        self._pipeline = self.DeclareVectorInputPort("pipeline_phase", 4)
        self._close_from = self.DeclareDiscreteState(17)  # t0 (s), q_from (16, rad)

    def _update(self, context, state):
        phase, phase_start, _, hold_start = self._pipeline.Eval(context)
        if int(phase) < GRIP:
            return
        e = {name: port.Eval(context) for name, port in self._in.items()}
        tactile = e["tactile"].reshape(3, 19)
        s = self._s(context)
        t = context.get_time()
        if s.phase in (APPROACH, CLOSE):
            x = context.get_discrete_state(int(self._close_from)).value()
            if s.phase == APPROACH:
                x = np.r_[t, e["hand_state"][:16]]
                state.get_mutable_discrete_state(int(self._close_from)).SetFromVector(x)
            new = close_step(s, self.config, t, t0=float(x[0]), q_from=x[1:], hand_q=e["hand_state"][:16],
                             tip_force=tactile.sum(axis=1), rest_length=e["rest_length_measured"],
                             fingertips=e["fingertip_positions"], q_closed=self._q_closed)
        else:
            cfg = dc.replace(self.config, monitor_start=float(hold_start))
            target = np.r_[e["stiffness_adapted"], e["rest_length_target"]]
            new = step(s, cfg, t, hand_q=e["hand_state"][:16], tip_force=tactile.sum(axis=1),
                       tactile_valid=e["tactile_valid"], rest_length=e["rest_length_measured"],
                       stability=e["stability"], estimate=target, plan=e["gait_plan"],
                       fingertips=e["fingertip_positions"], dt=self._period)
        state.get_mutable_abstract_state(int(self._state)).set_value(new)

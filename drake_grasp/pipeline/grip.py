"""The adaptation supervisor inside the pipeline: it starts when the grip phase does.

:class:`~drake_grasp.adaptation.supervisor.Supervisor` runs on absolute times from its
config (``close_start``, ``monitor_start``) and closes the fingers from the grasp's fixed
preshape. In the pipeline neither is known in advance: the reach takes as long as it
takes, and the enclose has already brought the fingers (most of the way) to the object.
:func:`grip_supervisor` therefore builds it with ``start_phase=GRIP``: it does nothing until
the sequencer's phase (its ``pipeline_phase`` input) reaches ``grip``, closes to contact from
the hand configuration measured then (:func:`~drake_grasp.adaptation.supervisor_step.close_step`,
not from ``HAND_PRESHAPE``, which would reopen the fingers the enclose closed), and counts
stability decisions from the sequencer's hold start (the end of the lift).
"""

from __future__ import annotations

from drake_grasp.adaptation.grasp import HAND_CLOSED
from drake_grasp.adaptation.impedance import ImpedanceParams
from drake_grasp.adaptation.supervisor import Supervisor, SupervisorConfig
from drake_grasp.adaptation.supervisor_step import close_step
from drake_grasp.pipeline.sequencer import GRIP

__all__ = ["close_step", "grip_supervisor"]


def grip_supervisor(config: SupervisorConfig | None = None, *, impedance: ImpedanceParams | None = None,
                    period: float = 0.01, q_closed=HAND_CLOSED) -> Supervisor:
    """The supervisor started by the pipeline's sequencer (module docstring).

    Its ports are those of :class:`~drake_grasp.adaptation.supervisor.Supervisor`, with the
    input ``pipeline_phase`` (4): the sequencer's ``phase`` (index, phase start, lift start,
    hold start; s).

    Args:
        config: the supervisor's constants; impedance: the impedance controller's (K's bound).
        period: sample period, s.
        q_closed: the close's joint targets (16, rad; default ``HAND_CLOSED``).
    """
    return Supervisor(config, impedance=impedance, period=period, start_phase=GRIP, q_closed=q_closed)

"""The adaptation supervisor's state (:class:`SupervisorState`) and the small updates every
part of its phase machine shares: a logged phase switch, a plan request, the grasp centre."""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.adaptation.grasp import HAND_PRESHAPE
from drake_grasp.adaptation.impedance import DEFAULT_STIFFNESS
from drake_grasp.adaptation.supervisor_config import APPROACH, PHASES

__all__ = ["SupervisorState", "centre_command", "request_plan", "switch_phase"]


@dataclasses.dataclass
class SupervisorState:
    phase: int = APPROACH
    phase_start: float = 0.0
    q_target: np.ndarray = dataclasses.field(default_factory=lambda: HAND_PRESHAPE.copy())
    frozen: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3, bool))
    stiffness: np.ndarray = dataclasses.field(default_factory=lambda: DEFAULT_STIFFNESS.copy())
    rest_length: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, 0.05))
    gait: np.ndarray = dataclasses.field(default_factory=lambda: np.r_[-1.0, 0.0, 0.0, 0.0])
    centre: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(4))  # on (0/1), c (3, m, H)
    request_id: int = 0
    request_target: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    last_request: float = -np.inf
    valid_since: float = 0.0
    hold_since: float = 0.0
    stable_since: float = np.inf
    gaits: int = 0
    log: list = dataclasses.field(default_factory=list)
    gait_plan: np.ndarray = dataclasses.field(default_factory=lambda: np.r_[-1.0, 0.0, 0.0, 0.0])  # finger, p̂
    gait_tip0: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # its tip when it began
    gait_centre0: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # centre ref then
    gait_origin0: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # the tips' centroid then
    gait_path_from: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))  # the lifted path's start
    gait_path_t0: float = 0.0  # when the lifted path starts (s)
    gait_left: bool = False  # the gaiting tip has let go of the object (its tactile sum < contact_force)
    gait_ll0: float = 0.0  # log-likelihood then
    gait_end: float = -np.inf
    at_goal_since: float = np.inf  # unstable with K at E[K | L, S] since
    fallen_since: float = np.inf  # gaiting with the likelihood fallen since
    refused_id: int = -1  # the request whose plan was refused (load too high)
    stiffness_before_gait: np.ndarray = dataclasses.field(default_factory=lambda: np.full(3, np.nan))  # K to restore
    proactive: int = 0  # the proactive gait: 0 not yet, 1 gaiting, 2 done (or none)
    proactive_request: int = 0  # the request id of the last proactive request


def switch_phase(s: SupervisorState, t: float, to: int, reason: str) -> None:
    """Enters phase ``to`` at ``t`` (s), logging (t, from, to, reason); nothing if already there."""
    if s.phase != to:
        s.log.append((round(t, 4), PHASES[s.phase], PHASES[to], reason))
        s.phase, s.phase_start = to, t


def centre_command(fingertips) -> np.ndarray:
    """The ``grasp_centre`` command holding the fingertips' current centroid (or off)."""
    c = np.asarray(fingertips, float).reshape(3, 3).mean(axis=0)
    return np.r_[1.0, c] if np.all(np.isfinite(c)) and np.any(c != 0) else np.zeros(4)


def request_plan(s: SupervisorState, t: float, estimate) -> int:
    """Asks the planner for a plan toward the estimator's L* (``estimate[3:6]``); returns its id."""
    s.request_id += 1
    s.request_target = np.asarray(estimate[3:6], float)
    s.last_request = t
    return s.request_id

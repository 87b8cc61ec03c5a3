"""The adaptation supervisor's constants (:class:`SupervisorConfig`, SI units) and its phases.

The phase machine that reads them is :mod:`~drake_grasp.adaptation.supervisor_step` and
:mod:`~drake_grasp.adaptation.gait_phase`; the system is
:class:`~drake_grasp.adaptation.supervisor.Supervisor`. The bounds the impedance
controller applies (``max_stiffness``, ``centre_stiffness``) are not here: they are
:class:`~drake_grasp.adaptation.impedance.ImpedanceParams`'s, and the supervisor is given
them (:class:`~drake_grasp.adaptation.controller_config.ControllerConfig` holds both).
"""

# No `from __future__ import annotations`: yaml_load_typed reads the field types.

import dataclasses
import typing

import numpy as np

from drake_grasp.adaptation.impedance import DEFAULT_STIFFNESS
from drake_grasp.errors import InvalidInputError, UnknownNameError

__all__ = ["ADAPTATION_MODES", "PHASES", "SupervisorConfig"]

PHASES = ("approach", "close", "hold", "adapt", "gait", "safe_hold")
APPROACH, CLOSE, HOLD, ADAPTING, GAITING, SAFE_HOLD = range(6)
ADAPTATION_MODES = ("none", "force", "gait")


@dataclasses.dataclass
class SupervisorConfig:
    """Constants (SI). Stiffness in N/m; times in s; forces in N; lengths in m.

    ``adaptation`` is the experiment condition: ``none`` (never leaves ``hold``), ``force``
    (a gaiting decision adapts the force instead), ``gait`` (both). ``gait_proactive``
    (inf: off) and ``gait_lift`` (0: off) select the gaiting rules of
    :mod:`~drake_grasp.adaptation.gait_phase`.
    """

    close_start: float = 1.0
    close_duration: float = 0.8
    contact_force: float = 0.3
    stiffness: typing.List[float] = dataclasses.field(default_factory=lambda: [float(k) for k in DEFAULT_STIFFNESS])
    squeeze_depth: float = 0.01
    adaptation: str = "gait"
    min_stiffness: float = 20.0
    stiffness_rate: float = 600.0  # N/m/s, per component
    gait_tolerance: float = 0.004
    gait_timeout: float = 1.5
    gait_cooldown: float = 0.5
    recover_time: float = 0.2
    reanchor: float = 0.003  # m: re-measure ℓ when L - depth drifts this far from it
    monitor_delay: float = 0.3  # s after entering hold before decisions count
    stable_time: float = 0.2  # s of "stable" before adapt -> hold (no flicker)
    monitor_start: float = 0.0  # s (absolute): decisions before it are ignored
    gait_pregrip: float = 0.2  # s of deeper squeeze on the two other fingertips before a gait moves
    gait_extra_squeeze: float = 0.003  # m, added to their squeeze depth during a gait
    gait_abort_drop: float = 10.0  # fall of the stability score (log p, or the ratio) that aborts a gait...
    gait_abort_time: float = 0.15  # s ...when it lasts this long (one finger unloading dips it briefly)
    gait_refractory: float = 1.0  # s after a gait before another may start
    gait_when_stiffness: float = 0.9  # gait only once max(K) >= this x max_stiffness (force first)
    gait_friction: float = 0.5  # μ assumed for "can the other two fingertips carry the load"
    escalate: bool = True
    escalate_after: float = 0.3  # s unstable at K ≈ E[K | L, S] before K climbs on
    gait_isotropic: bool = True  # while a fingertip gaits, K = max(K) on every axis (restored after the gait)
    gait_proactive: float = float("inf")  # s after monitor_start; finite: one proactive gait
    gait_proactive_window: float = 0.7  # s during which the proactive gait may start
    gait_reactive: bool = True  # False: the estimator's gaiting decisions adapt the force (only the proactive gait)
    gait_lift: float = 0.0  # m; > 0: the gaiting tip follows a lifted path to p̂, 0: straight pull
    gait_transit: float = 0.6  # s the lifted path takes from the old location to p̂

    def validate(self) -> "SupervisorConfig":
        """Raises InvalidInputError (UnknownNameError for ``adaptation``) naming the bad field; returns self."""
        if self.adaptation not in ADAPTATION_MODES:
            raise UnknownNameError("adaptation mode", self.adaptation, ADAPTATION_MODES)
        K = np.asarray(self.stiffness, float)
        if K.shape != (3,) or not np.all(np.isfinite(K)) or np.any(K <= 0):
            raise InvalidInputError(f"stiffness must be 3 finite numbers > 0 (N/m), got {self.stiffness}")
        for name in ("close_duration", "contact_force", "squeeze_depth", "stiffness_rate", "gait_tolerance",
                     "gait_timeout"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise InvalidInputError(f"supervisor {name} must be > 0, got {getattr(self, name)}")
        for name in ("monitor_start", "gait_pregrip", "gait_extra_squeeze", "gait_abort_drop", "gait_abort_time",
                     "gait_refractory", "gait_when_stiffness", "gait_friction", "escalate_after"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise InvalidInputError(f"supervisor {name} must be >= 0, got {getattr(self, name)}")
        if not (self.gait_proactive >= 0) or not (np.isfinite(self.gait_proactive_window)
                                                    and self.gait_proactive_window > 0):
            raise InvalidInputError(f"supervisor gait_proactive must be >= 0 (s; inf: off) and gait_proactive_window "
                                    f"> 0 s, got {self.gait_proactive}, {self.gait_proactive_window}")
        if not isinstance(self.gait_reactive, (bool, np.bool_)):
            raise InvalidInputError(f"supervisor gait_reactive must be True or False, got {self.gait_reactive!r}")
        if not (np.isfinite(self.gait_lift) and self.gait_lift >= 0) or not (
                np.isfinite(self.gait_transit) and self.gait_transit > 0):
            raise InvalidInputError(f"supervisor gait_lift must be >= 0 m (0: off) and gait_transit > 0 s, got "
                                    f"{self.gait_lift}, {self.gait_transit}")
        return self

"""The adaptation controller's one typed configuration: impedance control, supervisor and
gait search (:class:`ControllerConfig`), each gain and bound in exactly one of them.

It is also a YAML schema (``yaml_load_typed``; fields left out keep their defaults), e.g.
the weight experiment's ``drake_grasp/experiments/weight.yaml``::

    impedance: {max_stiffness: 1000.0, gait_gain: 20000.0}
    supervisor: {stiffness_rate: 3000.0}
    gait_search: {objective: capacity, fingers: [2]}

SI units throughout (N/m, N/m², s, m, N).
"""

# No `from __future__ import annotations`: yaml_load_typed reads the field types.

import dataclasses

import numpy as np

from drake_grasp.adaptation.gait_search_config import GaitSearchConfig
from drake_grasp.adaptation.impedance import ImpedanceParams
from drake_grasp.adaptation.supervisor_config import SupervisorConfig
from drake_grasp.errors import InvalidInputError

__all__ = ["ControllerConfig", "load_controller_config"]


@dataclasses.dataclass
class ControllerConfig:
    """The impedance controller's constants (with K's bound ``max_stiffness`` and the centre
    spring ``centre_stiffness``, which the supervisor uses too), the supervisor's, and the
    gait planner's options."""

    impedance: ImpedanceParams = dataclasses.field(default_factory=ImpedanceParams)
    supervisor: SupervisorConfig = dataclasses.field(default_factory=SupervisorConfig)
    gait_search: GaitSearchConfig = dataclasses.field(default_factory=GaitSearchConfig)

    def validate(self) -> "ControllerConfig":
        """Raises InvalidInputError naming the bad field; returns self."""
        self.impedance.validate()
        self.supervisor.validate()
        self.gait_search.validate()
        K = np.asarray(self.supervisor.stiffness, float)
        if self.supervisor.adaptation != "none" and np.max(K) > self.impedance.max_stiffness:
            # without adaptation K is never bounded
            raise InvalidInputError(f"supervisor stiffness {list(self.supervisor.stiffness)} N/m exceeds max_stiffness "
                                    f"{self.impedance.max_stiffness} N/m (force adaptation would soften K while the "
                                    "grasp is unstable)")
        return self


def load_controller_config(path) -> ControllerConfig:
    """A validated :class:`ControllerConfig` from a YAML file.

    Raises:
        InvalidInputError: a missing file, an unknown key or a value of the wrong type (the
            message names the field), or a value out of range.
    """
    from drake_grasp.typed_yaml import load_typed_yaml

    return load_typed_yaml(path, ControllerConfig, kind="controller configuration file", fit_kind="file").validate()

"""Low-level control systems of the station."""

from __future__ import annotations

import numpy as np


def actuation_selector(plant, instance) -> np.ndarray:
    """The (nu_instance x nv) matrix that maps generalized forces to ``instance``'s
    actuation vector (B^T restricted to the instance's actuators, B a selector)."""
    from pydrake.multibody.tree import JointActuatorIndex

    B = plant.MakeActuationMatrix()
    actuators = [plant.get_joint_actuator(JointActuatorIndex(i)) for i in range(plant.num_actuators())]
    columns = [a.input_start() for a in actuators if a.model_instance() == instance]
    return B[:, columns].T

"""Low-level control systems of the station."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


def actuation_selector(plant, instance) -> np.ndarray:
    """The (nu_instance x nv) matrix that maps generalized forces to ``instance``'s
    actuation vector (B^T restricted to the instance's actuators, B a selector)."""
    from pydrake.multibody.tree import JointActuatorIndex

    B = plant.MakeActuationMatrix()
    actuators = [plant.get_joint_actuator(JointActuatorIndex(i)) for i in range(plant.num_actuators())]
    columns = [a.input_start() for a in actuators if a.model_instance() == instance]
    return B[:, columns].T


class InputGuard(LeafSystem):
    """Passes a command vector through, refusing NaN/inf and clamping to joint limits.

    A NaN on a command port would otherwise travel into the plant and surface much
    later as a solver failure; this stops it at the port with the port's name.

    Ports:
        input ``u`` (n), output ``y`` (n): ``y = clip(u, lower, upper)`` on the first
        ``len(lower)`` entries (positions); the rest pass unchanged.
    """

    def __init__(self, name: str, size: int, lower=None, upper=None):
        super().__init__()
        self._name = name
        self._lower = None if lower is None else np.asarray(lower, float)
        self._upper = None if upper is None else np.asarray(upper, float)
        self._u = self.DeclareVectorInputPort("u", size)
        self.DeclareVectorOutputPort("y", size, self._calc)

    def _calc(self, context, output: BasicVector) -> None:
        u = self._u.Eval(context)
        if not math.isfinite(float(u @ u)):  # one reduction; NaN and inf both propagate
            from drake_grasp.errors import InvalidInputError

            bad = np.flatnonzero(~np.isfinite(u)).tolist()
            raise InvalidInputError(
                f"station input {self._name!r} holds NaN or inf at entries {bad} (t = {context.get_time():.3f} s)"
            )
        if self._lower is not None:
            n = len(self._lower)
            u = np.concatenate([np.clip(u[:n], self._lower, self._upper), u[n:]])
        output.SetFromVector(u)

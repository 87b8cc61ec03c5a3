"""Low-level control systems of the station."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class GravityCompensation(LeafSystem):
    """Joint torques that cancel gravity on the robot's own links.

    Computed on the station's plant at the measured configuration, so the held object
    is *not* compensated (its weight is for the grasp to carry).

    Ports (in declaration order):
        input ``plant_state`` (nq + nv): the plant's full state.
        output ``iiwa_gravity`` (7, N·m): actuation for the iiwa joints.
        output ``hand_gravity`` (16, N·m): actuation for the Allegro joints.
    """

    def __init__(self, plant, iiwa, allegro):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        nx = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("plant_state", nx)
        # Map generalized forces to each instance's actuation order (B^T, B a selector).
        B = plant.MakeActuationMatrix()
        self._select = {}
        for name, instance in (("iiwa", iiwa), ("hand", allegro)):
            idx = [int(plant.get_joint_actuator(a).input_start()) for a in plant.GetJointActuatorIndices(instance)]
            self._select[name] = B[:, idx].T
        self._cache_key = None
        self._tau = np.zeros(plant.num_velocities())
        self.DeclareVectorOutputPort("iiwa_gravity", 7, lambda c, o: self._calc(c, o, "iiwa"))
        self.DeclareVectorOutputPort("hand_gravity", 16, lambda c, o: self._calc(c, o, "hand"))

    def _calc(self, context, output: BasicVector, which: str) -> None:
        x = self._state.Eval(context)
        nq = self._plant.num_positions()
        q = x[:nq]
        if not np.all(np.isfinite(q)):
            raise RuntimeError("GravityCompensation: the plant state holds NaN or inf")
        key = q.tobytes()
        if key != self._cache_key:
            self._plant.SetPositions(self._context, q)
            self._tau = -self._plant.CalcGravityGeneralizedForces(self._context)
            self._cache_key = key
        output.SetFromVector(self._select[which] @ self._tau)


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
        if not np.all(np.isfinite(u)):
            from drake_grasp.errors import InvalidInputError

            bad = np.flatnonzero(~np.isfinite(u)).tolist()
            raise InvalidInputError(
                f"station input {self._name!r} holds NaN or inf at entries {bad} (t = {context.get_time():.3f} s)"
            )
        y = np.array(u, copy=True)
        if self._lower is not None:
            n = len(self._lower)
            y[:n] = np.clip(y[:n], self._lower, self._upper)
        output.SetFromVector(y)

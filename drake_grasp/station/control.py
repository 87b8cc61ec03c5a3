"""Low-level control systems of the station."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem


def actuation_selector(plant, instance) -> np.ndarray:
    """The (nu_instance x nv) matrix that maps generalized forces to ``instance``'s
    actuation vector (B^T restricted to the instance's actuators, B a selector)."""
    from pydrake.multibody.tree import JointActuatorIndex

    B = plant.MakeActuationMatrix()
    actuators = [plant.get_joint_actuator(JointActuatorIndex(i)) for i in range(plant.num_actuators())]
    columns = [a.input_start() for a in actuators if a.model_instance() == instance]
    return B[:, columns].T


class GravityCompensation(LeafSystem):
    """Generalized forces that cancel gravity on the robot's own links, sampled.

    Computed on the station's plant at the measured configuration every ``period``
    seconds and held in between (gravity torques change slowly with the arm's
    configuration; a 10 ms hold costs < 1e-4 rad of tracking). The held object is not
    compensated: the free object is not part of the arm's kinematic tree.

    A non-finite plant state raises :class:`~drake_grasp.errors.TaskFailedError` here,
    where Drake's own kinematics would abort the process.

    Ports (in declaration order):
        input ``plant_state`` (nq + nv): the plant's full state.
        output ``generalized_force`` (nv, N·m and N): -tau_g(q), the compensation.
    """

    def __init__(self, plant, period: float = 0.01):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        nx = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("plant_state", nx)
        self._tau = self.DeclareDiscreteState(plant.num_velocities())
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclareStateOutputPort("generalized_force", self._tau)

    def _update(self, context, discrete_state) -> None:
        q = self._state.Eval(context)[: self._plant.num_positions()]
        if not np.all(np.isfinite(q)):
            from drake_grasp.errors import TaskFailedError

            raise TaskFailedError(
                f"the simulation diverged: the plant state holds NaN or inf at t = {context.get_time():.3f} s"
            )
        self._plant.SetPositions(self._context, q)
        discrete_state.set_value(self._tau, -self._plant.CalcGravityGeneralizedForces(self._context))

"""Differential inverse kinematics of the iiwa for a desired palm pose, hand held still.

:class:`PalmDiffIK` solves Drake's ``DoDifferentialInverseKinematics`` QP on the
robot-only plant of :class:`~drake_grasp.station.kinematics.RobotKinematics` with the
Jacobian restricted to the 7 arm joints: the hand joints are not decision variables, so
they stay at the preshape (the station's hand PD holds them there). Joint position
limits (shrunk by ``limit_margin``), velocity limits (``velocity_scale`` times the
model's) and acceleration limits are constraints of the QP.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem

from drake_grasp.errors import InvalidInputError


class PalmDiffIK(LeafSystem):
    """Arm joint command that moves ``hand_root`` along a desired pose and velocity.

    Each ``period`` (discrete update) at the commanded configuration ``q`` (7): the
    desired spatial velocity is ``V = V_ff + (X_des ⊖ X_WH(q)) / time_constant``; the QP
    gives ``v`` (7), and ``q ← q + v period``. ``q`` starts from the measured arm state.

    Ports (in declaration order):
        input ``palm_pose_desired`` (abstract RigidTransform): X_WH desired (m).
        input ``palm_velocity_desired`` (6): V_WH feedforward, [angular (rad/s), linear
            (m/s)] in W.
        input ``iiwa_state_measured`` (14): arm q (rad), v (rad/s); read at initialisation.
        output ``iiwa_state_desired`` (14): commanded q (rad) and v (rad/s), for the
            station's input of the same name.
        output ``status`` (1): the last QP's DifferentialInverseKinematicsStatus as a
            number (0 solution found, 1 no solution, 2 stuck).

    Args:
        kinematics: a RobotKinematics (its plant: arm 7 + hand 16 positions).
        hand_q: the hand configuration held during the motion (16, rad).
        q_nominal: joint-centering target for the null space (7, rad).
    """

    def __init__(
        self,
        kinematics,
        hand_q,
        q_nominal,
        *,
        period: float = 0.01,
        time_constant: float = 0.05,
        velocity_scale: float = 0.5,
        acceleration_limit: float = 10.0,
        centering_gain: float = 0.5,
        limit_margin: float = 0.05,
    ):
        super().__init__()
        if not (np.isfinite(period) and period > 0 and np.isfinite(time_constant) and time_constant >= period):
            raise InvalidInputError(f"need period > 0 and time_constant >= period, got {period}, {time_constant}")
        self._kin = kinematics
        plant = kinematics.plant
        self._plant, self._ctx = plant, plant.CreateDefaultContext()
        self._hand_q = np.asarray(hand_q, float)
        self._frame = kinematics.hand_frame
        self._period, self._tau = float(period), float(time_constant)
        plant.SetPositions(self._ctx, kinematics.robot.allegro, self._hand_q)

        lo, hi = plant.GetPositionLowerLimits()[:7], plant.GetPositionUpperLimits()[:7]
        vmax = velocity_scale * plant.GetVelocityUpperLimits()[:7]
        params = DifferentialInverseKinematicsParameters(7, 7)
        params.set_time_step(self._period)
        self._lo, self._hi = lo + limit_margin, hi - limit_margin
        params.set_joint_velocity_limits((-vmax, vmax))
        params.set_joint_acceleration_limits((-acceleration_limit * np.ones(7), acceleration_limit * np.ones(7)))
        params.set_nominal_joint_position(np.asarray(q_nominal, float))
        params.set_joint_centering_gain(centering_gain * np.eye(7))
        self._params = params

        self._pose_in = self.DeclareAbstractInputPort("palm_pose_desired", AbstractValue.Make(RigidTransform()))
        self._V_in = self.DeclareVectorInputPort("palm_velocity_desired", 6)
        self._x_in = self.DeclareVectorInputPort("iiwa_state_measured", 14)
        self._x = self.DeclareDiscreteState(15)  # q (7), v (7), status (1)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        only_state = {self.discrete_state_ticket(self._x)}
        self.DeclareVectorOutputPort(
            "iiwa_state_desired", 14, lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[:14]), only_state
        )
        self.DeclareVectorOutputPort(
            "status", 1, lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[14:]), only_state
        )

    def _initialize(self, context, discrete_state) -> None:
        x = self._x_in.Eval(context)
        if not np.all(np.isfinite(x)):
            raise InvalidInputError("PalmDiffIK input 'iiwa_state_measured' holds NaN or inf")
        discrete_state.get_mutable_vector(self._x).SetFromVector(np.r_[x[:7], np.zeros(7), 0.0])

    def _update(self, context, discrete_state) -> None:
        X_des = self._pose_in.Eval(context)
        V_ff = self._V_in.Eval(context)
        if not (np.all(np.isfinite(V_ff)) and np.all(np.isfinite(X_des.GetAsMatrix4()))):
            raise InvalidInputError(f"PalmDiffIK: NaN or inf on the desired palm pose/velocity (t = {context.get_time():.3f} s)")
        state = context.get_discrete_state(self._x).value()
        q, v = state[:7], state[7:14]
        plant, ctx = self._plant, self._ctx
        plant.SetPositions(ctx, self._kin.robot.iiwa, q)
        X_WH = self._frame.CalcPoseInWorld(ctx)
        J = plant.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, self._frame, np.zeros(3), plant.world_frame(), plant.world_frame()
        )[:, :7]
        dR = X_WH.rotation().InvertAndCompose(X_des.rotation()).ToAngleAxis()
        error = np.r_[X_WH.rotation().multiply(dR.axis() * dR.angle()), X_des.translation() - X_WH.translation()]
        V = V_ff + error / self._tau
        # A start inside the margin would make the QP infeasible; let it only move outwards.
        self._params.set_joint_position_limits((np.minimum(self._lo, q), np.maximum(self._hi, q)))
        result = DoDifferentialInverseKinematics(q, v, V, J, self._params)
        status = result.status
        if status == DifferentialInverseKinematicsStatus.kNoSolutionFound or result.joint_velocities is None:
            v_next = np.zeros(7)  # no feasible velocity: hold still, report it
        else:  # found, or stuck (a tiny but feasible scaling of V)
            v_next = np.asarray(result.joint_velocities, float).ravel()
        code = {
            DifferentialInverseKinematicsStatus.kSolutionFound: 0.0,
            DifferentialInverseKinematicsStatus.kNoSolutionFound: 1.0,
        }.get(status, 2.0)
        discrete_state.get_mutable_vector(self._x).SetFromVector(np.r_[q + self._period * v_next, v_next, code])

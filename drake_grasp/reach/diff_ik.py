"""Differential inverse kinematics of the iiwa for a desired palm pose, hand held still,
within joint, velocity, acceleration and collision limits.

:func:`solve_arm_velocity` is the core (numpy in, numpy out; the QP is solved with
Drake's MathematicalProgram and Clarabel only when a constraint is active):

    min_v   |W (J v - V)|^2 + lam |v - v_c|^2,      v_c = K_c (q_nominal - q)
    s.t.    max(-v_max, (q_lo - q)/dt, v_prev - a dt) <= v <= min(v_max, (q_hi - q)/dt, v_prev + a dt)
            A v >= b                                 (velocity dampers, :mod:`.clearance`)

``J`` is the spatial Jacobian (6 x 7) of ``hand_root`` w.r.t. the 7 arm joints (the hand
joints are not decision variables, so they stay at the preshape the station's hand PD
holds), ``V`` the desired spatial velocity [angular (rad/s), linear (m/s)] in W, ``W`` a
diagonal weight (angular rows ``angular_weight`` m/rad, linear rows 1), ``lam`` a small
damping that also resolves the redundancy towards ``q_nominal``.

Why not Drake's ``DoDifferentialInverseKinematics``: its QP keeps the palm velocity on
the commanded direction, ``J v = alpha V``, and pydrake 1.51 exposes no way to add
linear constraints to it; with a collision constraint active on a wrist link, ``alpha ->
0`` and the palm stops in front of the obstacle. In the least-squares form above the
palm slides along the constraint instead, and the field controller restarts the field
from the measured palm point (``ReachFieldController``'s resync), so the path bends
around the wrist's obstacle too. This is the formulation of Drake's newer
``DifferentialInverseKinematicsSystem``, written out here because that system needs a
``SceneGraphCollisionChecker`` over a RobotDiagram of its own and outputs velocities
only. The acceleration limit is a hard box, so the QP without dampers is always feasible
(``v = v_prev`` clipped to the position and velocity limits is a solution).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem

from drake_grasp.errors import InvalidInputError

#: Status codes on PalmDiffIK's ``status`` port.
SOLVED, NO_SOLUTION, CONSTRAINED = 0.0, 1.0, 2.0


@dc.dataclass(frozen=True)
class ArmVelocity:
    """Result of :func:`solve_arm_velocity`.

    Attributes:
        v: arm joint velocities (7, rad/s); zeros when no solution was found.
        status: SOLVED, NO_SOLUTION or CONSTRAINED (the limits took more than half of
            the commanded palm velocity away, or the dampers had to be relaxed).
        active_dampers: number of damper rows within 1e-6 of their bound.
        relaxed: the dampers pushing away (``b > 0``) and the acceleration limit had to
            be dropped to find a solution.
    """

    v: np.ndarray
    status: float
    active_dampers: int = 0
    relaxed: bool = False


def _solve_qp(H, g, lo, hi, A, b):
    from pydrake.solvers import ClarabelSolver, MathematicalProgram

    prog = MathematicalProgram()
    v = prog.NewContinuousVariables(len(g), "v")
    prog.AddQuadraticCost(H, g, v, is_convex=True)
    prog.AddBoundingBoxConstraint(lo, hi, v)
    if len(b):
        prog.AddLinearConstraint(A, b, np.full(len(b), np.inf), v)
    result = ClarabelSolver().Solve(prog)
    return result.GetSolution(v) if result.is_success() else None


def solve_arm_velocity(
    J,
    V,
    q,
    v_prev,
    *,
    dt: float,
    q_limits,
    v_max,
    a_max,
    q_nominal,
    centering_gain: float = 0.5,
    damping: float = 1e-4,
    angular_weight: float = 0.3,
    A=None,
    b=None,
) -> ArmVelocity:
    """The arm velocity of the QP in the module docstring.

    Args:
        J: (6, 7) spatial Jacobian [angular; linear] of the palm in W.
        V: (6,) desired spatial velocity of the palm.
        q, v_prev: arm positions (rad) and the previous command (rad/s).
        dt: control period (s).
        q_limits: (lower, upper) positions (rad); widened to include ``q``.
        v_max, a_max: velocity (rad/s) and acceleration (rad/s^2) limits, per joint or scalar.
        A, b: damper rows ``A v >= b`` (m, 7) and (m,), or None.
    """
    q, v_prev = np.asarray(q, float), np.asarray(v_prev, float)
    n = len(q)
    lo_q, hi_q = (np.asarray(x, float) for x in q_limits)
    lo_q, hi_q = np.minimum(lo_q, q), np.maximum(hi_q, q)  # a start past a limit may only move back
    v_max = np.broadcast_to(np.asarray(v_max, float), n)
    a_step = np.broadcast_to(np.asarray(a_max, float), n) * dt
    lo_pv = np.maximum(-v_max, (lo_q - q) / dt)
    hi_pv = np.minimum(v_max, (hi_q - q) / dt)
    lo, hi = np.maximum(lo_pv, v_prev - a_step), np.minimum(hi_pv, v_prev + a_step)
    clash = lo > hi  # braking harder than a_max is the only way to respect a position limit
    lo[clash], hi[clash] = lo_pv[clash], hi_pv[clash]
    w = np.r_[np.full(3, angular_weight), np.ones(3)] ** 2
    H = J.T @ (w[:, None] * J) + damping * np.eye(n)
    g_lin = J.T @ (w * V) + damping * centering_gain * (np.asarray(q_nominal, float) - q)
    A = np.zeros((0, n)) if A is None else np.asarray(A, float)
    b = np.zeros(0) if b is None else np.asarray(b, float)

    v = np.linalg.solve(H, g_lin)
    relaxed = False
    if np.any(v < lo - 1e-12) or np.any(v > hi + 1e-12) or np.any(A @ v < b - 1e-12):
        v = _solve_qp(2 * H, -2 * g_lin, lo, hi, A, b)
        if v is None:  # a damper pushes away harder than the acceleration limit allows
            relaxed = True
            v = _solve_qp(2 * H, -2 * g_lin, lo_pv, hi_pv, A, np.minimum(b, 0.0))
    if v is None or not np.all(np.isfinite(v)):
        return ArmVelocity(np.zeros(n), NO_SOLUTION, 0, relaxed)
    active = int(np.sum(A @ v - b < 1e-6)) if len(b) else 0
    residual = np.sqrt(np.sum(w * (J @ v - V) ** 2))
    cut = residual > 0.5 * np.sqrt(np.sum(w * V**2)) and np.linalg.norm(V[3:]) > 1e-3
    status = CONSTRAINED if (relaxed or cut) else SOLVED
    return ArmVelocity(v, status, active, relaxed)


class PalmDiffIK(LeafSystem):
    """Arm joint command that moves ``hand_root`` along a desired pose and velocity.

    Each ``period`` (discrete update) at the commanded configuration ``q`` (7): the
    desired spatial velocity is ``V = V_ff + (X_des ⊖ X_WH(q)) / time_constant``;
    :func:`solve_arm_velocity` gives ``v`` (7), with the velocity dampers of
    ``clearance`` (an :class:`~drake_grasp.reach.clearance.ArmClearance`, evaluated at
    ``q``) when one is given, and ``q ← q + v period``. ``q`` starts from the measured
    arm state.

    Ports (in declaration order):
        input ``palm_pose_desired`` (abstract RigidTransform): X_WH desired (m).
        input ``palm_velocity_desired`` (6): V_WH feedforward, [angular (rad/s), linear
            (m/s)] in W.
        input ``iiwa_state_measured`` (14): arm q (rad), v (rad/s); read at initialisation.
        output ``iiwa_state_desired`` (14): commanded q (rad) and v (rad/s), for the
            station's input of the same name.
        output ``status`` (1): the last tick's status (0 solved, 1 no solution: the arm
            holds still, 2 constrained: the limits or dampers cut the palm velocity).
        output ``clearance`` (n obstacles, m): per obstacle of ``clearance``, the
            smallest robot distance at the commanded ``q`` (capped at the influence
            distance); empty without ``clearance``.
        input ``clearance_active`` (n obstacles; only with ``clearance_gate``): > 0.5
            keeps an obstacle's dampers, otherwise they are dropped (e.g. the target once
            the hand may touch it). Declared after the ports above.
        input ``joint_move`` (2; only with ``joint_move``): [playing (> 0.5), the move's
            start time (s)]. While playing, the QP is not solved: each tick the state
            (commanded q, v) becomes the move's at the next tick, so when the move ends
            the diff IK continues from its goal, at rest. Declared last.

    Args:
        kinematics: a RobotKinematics (its plant: arm 7 + hand 16 positions).
        hand_q: the hand configuration held during the motion (16, rad).
        q_nominal: joint-centering target for the null space (7, rad).
        clearance: an ArmClearance built with the same ``hand_q`` and ``period``, or None.
        clearance_gate: declare the ``clearance_active`` input (needs ``clearance``).
        joint_move: a joint-space move played on the same command, any object with
            ``sample(t) -> (q (7, rad), v (7, rad/s))`` for ``t`` (s) from its start; None
            (default): no ``joint_move`` input.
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
        clearance=None,
        clearance_gate: bool = False,
        joint_move=None,
    ):
        super().__init__()
        if clearance_gate and clearance is None:
            raise InvalidInputError("clearance_gate needs a clearance")
        if not (np.isfinite(period) and period > 0 and np.isfinite(time_constant) and time_constant >= period):
            raise InvalidInputError(f"need period > 0 and time_constant >= period, got {period}, {time_constant}")
        if clearance is not None and abs(clearance.period - period) > 1e-12:
            raise InvalidInputError(f"clearance period {clearance.period} s differs from the diff IK period {period} s")
        self._kin = kinematics
        plant = kinematics.plant
        self._plant, self._ctx = plant, plant.CreateDefaultContext()
        self._hand_q = np.asarray(hand_q, float)
        self._frame = kinematics.hand_frame
        self._period, self._tau = float(period), float(time_constant)
        plant.SetPositions(self._ctx, kinematics.robot.allegro, self._hand_q)
        lo, hi = plant.GetPositionLowerLimits()[:7], plant.GetPositionUpperLimits()[:7]
        self._limits = (lo + limit_margin, hi - limit_margin)
        self._v_max = velocity_scale * plant.GetVelocityUpperLimits()[:7]
        self._a_max = float(acceleration_limit)
        self._q_nominal = np.asarray(q_nominal, float)
        self._centering = float(centering_gain)
        self._clearance = clearance
        n_obs = len(clearance.names) if clearance is not None else 0

        self._pose_in = self.DeclareAbstractInputPort("palm_pose_desired", AbstractValue.Make(RigidTransform()))
        self._V_in = self.DeclareVectorInputPort("palm_velocity_desired", 6)
        self._x_in = self.DeclareVectorInputPort("iiwa_state_measured", 14)
        self._x = self.DeclareDiscreteState(15 + n_obs)  # q (7), v (7), status (1), clearance (n_obs)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        only_state = {self.discrete_state_ticket(self._x)}
        self.DeclareVectorOutputPort(
            "iiwa_state_desired", 14, lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[:14]), only_state
        )
        self.DeclareVectorOutputPort(
            "status", 1, lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[14:15]), only_state
        )
        self.DeclareVectorOutputPort(
            "clearance", n_obs, lambda c, o: o.SetFromVector(c.get_discrete_state(self._x).value()[15:]), only_state
        )
        self._active_in = self.DeclareVectorInputPort("clearance_active", n_obs) if clearance_gate else None
        self._move = joint_move
        self._move_in = self.DeclareVectorInputPort("joint_move", 2) if joint_move is not None else None

    def _initialize(self, context, discrete_state) -> None:
        x = self._x_in.Eval(context)
        if not np.all(np.isfinite(x)):
            raise InvalidInputError("PalmDiffIK input 'iiwa_state_measured' holds NaN or inf")
        clear = self._clearance.distances(x[:7]) if self._clearance is not None else []
        discrete_state.get_mutable_vector(self._x).SetFromVector(np.r_[x[:7], np.zeros(7), SOLVED, clear])

    def _update(self, context, discrete_state) -> None:
        if self._move_in is not None:
            playing, start = self._move_in.Eval(context)
            if playing > 0.5:
                self._play_move(context, discrete_state, float(start))
                return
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
        A = b = None
        clear = []
        if self._clearance is not None:
            rows = self._clearance.rows(q)
            A, b, clear = rows.A, rows.b, rows.min_distance
            if self._active_in is not None:
                keep = np.asarray(self._active_in.Eval(context), float)[rows.obstacle] > 0.5
                A, b = A[keep], b[keep]
        sol = solve_arm_velocity(
            J, V, q, v, dt=self._period, q_limits=self._limits, v_max=self._v_max, a_max=self._a_max,
            q_nominal=self._q_nominal, centering_gain=self._centering, A=A, b=b,
        )
        discrete_state.get_mutable_vector(self._x).SetFromVector(
            np.r_[q + self._period * sol.v, sol.v, sol.status, clear]
        )

    def _play_move(self, context, discrete_state, start: float) -> None:
        q, v = self._move.sample(context.get_time() + self._period - start)
        clear = self._clearance.distances(q) if self._clearance is not None else []
        discrete_state.get_mutable_vector(self._x).SetFromVector(np.r_[q, v, SOLVED, clear])

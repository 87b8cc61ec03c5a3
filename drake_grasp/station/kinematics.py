"""Robot-only kinematics (no object, no table): forward kinematics and palm-pose IK.

The station's plant has a free object whose six coordinates would be decision
variables of an IK on it; planners use this smaller plant instead.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import InvalidInputError, UnreachableTargetError
from drake_grasp.station.models import TIP_FRAMES, add_robot


class RobotKinematics:
    """The iiwa + Allegro as a standalone plant (same models and mounting as the station).

    Positions are ordered arm (7) then hand (16).
    """

    def __init__(self, model_set: str = "local"):
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        self.plant = MultibodyPlant(0.0)
        self.robot = add_robot(self.plant, Parser(self.plant), model_set)
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.hand_frame = self.plant.GetFrameByName("hand_root", self.robot.allegro)
        self.tip_frames = [self.plant.GetFrameByName(n, self.robot.allegro) for n in TIP_FRAMES]
        self.lower = self.plant.GetPositionLowerLimits()
        self.upper = self.plant.GetPositionUpperLimits()

    def set(self, iiwa_q, hand_q) -> None:
        self.plant.SetPositions(self.context, self.robot.iiwa, np.asarray(iiwa_q, float))
        self.plant.SetPositions(self.context, self.robot.allegro, np.asarray(hand_q, float))

    def palm_pose(self, iiwa_q, hand_q=None):
        """X_WH: the pose of ``hand_root`` in the world (the arm base is the world origin)."""
        self.set(iiwa_q, np.zeros(16) if hand_q is None else hand_q)
        return self.hand_frame.CalcPoseInWorld(self.context)

    def fingertips_in_hand(self, hand_q) -> np.ndarray:
        """Fingertip sphere centres (4 x 3, m) in the hand frame, order index, middle, ring, thumb."""
        self.set(np.zeros(7), hand_q)
        return np.array([f.CalcPose(self.context, self.hand_frame).translation() for f in self.tip_frames])

    def hand_limits(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lower[7:], self.upper[7:]

    def clamp_hand(self, hand_q) -> np.ndarray:
        lo, hi = self.hand_limits()
        return np.clip(np.asarray(hand_q, float), lo, hi)

    def palm_ik(
        self, X_WH, q_seed, hand_q, *, position_tol=1e-3, angle_tol=1e-2, restarts: int = 0, seed: int = 0,
        fixed: dict | None = None,
    ) -> np.ndarray:
        """Arm joint angles (7) that put ``hand_root`` at ``X_WH``, near ``q_seed``.

        With ``restarts`` > 0 the solver also starts from that many random arm
        configurations (drawn from ``seed``) and the solution nearest ``q_seed`` wins;
        use it for the first pose of a path, then seed each next pose with the last.
        ``fixed`` maps arm joint indices (0-6) to values (rad) held there (e.g. a point of
        the iiwa's self-motion).

        Raises:
            InvalidInputError: the pose or seed holds NaN.
            UnreachableTargetError: no solution within the joint limits and tolerances.
        """
        from pydrake.multibody.inverse_kinematics import InverseKinematics
        from pydrake.solvers import Solve

        p = X_WH.translation()
        q_seed = np.asarray(q_seed, float)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(X_WH.rotation().matrix())) and np.all(np.isfinite(q_seed))):
            raise InvalidInputError("palm_ik: the target pose or the seed holds NaN or inf")
        ik = InverseKinematics(self.plant, self.context, with_joint_limits=True)
        q = ik.q()
        hand_q = self.clamp_hand(hand_q)
        ik.prog().AddBoundingBoxConstraint(hand_q, hand_q, q[7:])
        for j, value in (fixed or {}).items():
            ik.prog().AddBoundingBoxConstraint(value, value, q[int(j)])
        ik.AddPositionConstraint(
            self.hand_frame, np.zeros(3), self.plant.world_frame(), p - position_tol, p + position_tol
        )
        ik.AddOrientationConstraint(
            self.hand_frame, _identity(), self.plant.world_frame(), X_WH.rotation(), angle_tol
        )
        ik.prog().AddQuadraticErrorCost(np.eye(7), q_seed, q[:7])
        rng = np.random.default_rng(seed)
        starts = [q_seed] + [rng.uniform(0.9 * self.lower[:7], 0.9 * self.upper[:7]) for _ in range(restarts)]
        best = None
        for start in starts:
            result = Solve(ik.prog(), np.r_[start, hand_q])
            if result.is_success():
                sol = result.GetSolution(q)[:7]
                if best is None or np.linalg.norm(sol - q_seed) < np.linalg.norm(best - q_seed):
                    best = sol
        if best is None:
            raise UnreachableTargetError(
                f"no iiwa configuration puts the palm at {np.round(p, 3).tolist()} (m) with the "
                f"requested orientation within {position_tol} m / {angle_tol} rad "
                f"({len(starts)} solver starts)"
            )
        return best


def _identity():
    from pydrake.math import RotationMatrix

    return RotationMatrix()

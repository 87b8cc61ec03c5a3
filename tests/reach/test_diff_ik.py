"""PalmDiffIK's optional inputs: the ``clearance_active`` gate (a gated-off obstacle adds no
damper, a gated-on one does) and the ``joint_move`` played instead of the QP; without them
the ports are as before."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach.clearance import ArmClearance, ObstacleGeometry
from drake_grasp.reach.diff_ik import PalmDiffIK
from drake_grasp.experiments.station_check import PRESHAPE

Q = np.array([0.579, 1.01, 0.038, -1.945, -0.978, 1.706, -1.714])


@pytest.fixture(scope="module")
def setup(kinematics):
    from pydrake.geometry import Sphere

    kinematics.set(Q, PRESHAPE)
    X_WH = kinematics.hand_frame.CalcPoseInWorld(kinematics.context)
    # a ball 4 cm in front of the palm, where the commanded motion goes
    ball = ObstacleGeometry("ball", ((Sphere(0.02), RigidTransform(X_WH.multiply([0.08, 0.0, 0.05]))),))
    clearance = ArmClearance([ball], PRESHAPE, influence_distance=0.06, safety_distance=0.01, gain=0.1)
    return X_WH, clearance


def _one_tick(kinematics, X_WH, clearance, active):
    from pydrake.systems.analysis import Simulator

    ik = PalmDiffIK(kinematics, PRESHAPE, Q, clearance=clearance, clearance_gate=active is not None)
    ctx = ik.CreateDefaultContext()
    target = RigidTransform(X_WH.rotation(), X_WH.multiply([0.05, 0.0, 0.05]))  # into the ball
    ik.GetInputPort("palm_pose_desired").FixValue(ctx, target)
    ik.GetInputPort("palm_velocity_desired").FixValue(ctx, np.zeros(6))
    ik.GetInputPort("iiwa_state_measured").FixValue(ctx, np.r_[Q, np.zeros(7)])
    if active is not None:
        ik.GetInputPort("clearance_active").FixValue(ctx, [active])
    Simulator(ik, ctx).AdvanceTo(0.105)
    return ik.GetOutputPort("iiwa_state_desired").Eval(ctx)[:7].copy(), ik


def test_gate_off_moves_like_no_clearance_gate_on_like_the_clearance(kinematics, setup):
    X_WH, clearance = setup
    q_free, _ = _one_tick(kinematics, X_WH, None, None)
    q_off, _ = _one_tick(kinematics, X_WH, clearance, 0.0)
    q_on, _ = _one_tick(kinematics, X_WH, clearance, 1.0)
    q_plain, ik = _one_tick(kinematics, X_WH, clearance, None)
    assert np.allclose(q_off, q_free, atol=1e-9)
    assert np.allclose(q_on, q_plain, atol=1e-9)
    assert clearance.distances(q_on)[0] > clearance.distances(q_free)[0] + 1e-3  # the damper held the arm back
    assert ik.num_input_ports() == 3  # no gate, no extra port


def test_gate_needs_a_clearance(kinematics):
    with pytest.raises(InvalidInputError, match="clearance_gate"):
        PalmDiffIK(kinematics, PRESHAPE, Q, clearance_gate=True)


class _RampMove:
    """A joint move at constant velocity from Q (the interface PalmDiffIK plays)."""

    v = np.full(7, 0.1)

    def sample(self, t):
        return Q + t * self.v, self.v.copy()


def test_joint_move_is_played_while_its_input_says_so(kinematics, setup):
    from pydrake.systems.analysis import Simulator

    X_WH, clearance = setup
    ik = PalmDiffIK(kinematics, PRESHAPE, Q, clearance=clearance, clearance_gate=True, joint_move=_RampMove())
    names = [ik.get_input_port(i).get_name() for i in range(ik.num_input_ports())]
    assert names == ["palm_pose_desired", "palm_velocity_desired", "iiwa_state_measured", "clearance_active",
                     "joint_move"]
    ctx = ik.CreateDefaultContext()
    ik.GetInputPort("palm_pose_desired").FixValue(ctx, X_WH)
    ik.GetInputPort("palm_velocity_desired").FixValue(ctx, np.zeros(6))
    ik.GetInputPort("iiwa_state_measured").FixValue(ctx, np.r_[Q, np.zeros(7)])
    ik.GetInputPort("clearance_active").FixValue(ctx, [1.0])
    ik.GetInputPort("joint_move").FixValue(ctx, [1.0, 0.2])  # the move started at 0.2 s
    sim = Simulator(ik, ctx)
    sim.AdvanceTo(0.5)
    x = ik.GetOutputPort("iiwa_state_desired").Eval(ctx)
    np.testing.assert_allclose(x[:7], Q + (0.5 - 0.2) * _RampMove.v, atol=1e-12)  # the move's sample at the tick
    np.testing.assert_array_equal(x[7:], _RampMove.v)
    np.testing.assert_allclose(ik.GetOutputPort("clearance").Eval(ctx), clearance.distances(x[:7]))
    ik.GetInputPort("joint_move").FixValue(ctx, [0.0, 0.2])  # not playing: the QP holds the palm pose
    q_end = x[:7].copy()
    ik.GetInputPort("palm_pose_desired").FixValue(ctx, kinematics.palm_pose(q_end, PRESHAPE))
    sim.AdvanceTo(1.0)
    assert np.linalg.norm(ik.GetOutputPort("iiwa_state_desired").Eval(ctx)[:7] - q_end) < 0.05

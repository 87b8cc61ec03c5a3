"""PalmDiffIK's ``clearance_active`` gate (added for the pipeline): a gated-off obstacle
adds no damper, a gated-on one does, and without the gate the ports are as before."""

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

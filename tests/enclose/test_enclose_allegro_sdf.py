"""The enclose planner's Allegro chains agree with the SDF the station loads."""

from pathlib import Path

import numpy as np
import pytest

from drake_grasp.enclose import FINGER_JOINTS, FINGER_NAMES, allegro_finger, fingertip_jacobian, \
    fingertip_position

SDF = Path(__file__).resolve().parents[2] / "drake_grasp" / "models" / "allegro_right" / "allegro_right.sdf"


@pytest.fixture(scope="module")
def plant():
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(SDF))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("hand_root"))
    plant.Finalize()
    return plant


def test_fingertips_and_jacobians_match_the_sdf(plant):
    from pydrake.multibody.tree import JacobianWrtVariable

    ctx = plant.CreateDefaultContext()
    hand = plant.GetFrameByName("hand_root")
    rng = np.random.default_rng(7)
    for _ in range(5):
        qs = {n: rng.uniform(allegro_finger(n).lower, allegro_finger(n).upper) for n in FINGER_NAMES}
        for n in FINGER_NAMES:
            for j, spec in zip(qs[n], FINGER_JOINTS[n]["joints"]):
                plant.GetJointByName(spec["name"]).set_angle(ctx, j)
        for n in FINGER_NAMES:
            tip = plant.GetFrameByName(f"{n}_tip")
            p = plant.CalcRelativeTransform(ctx, hand, tip).translation()
            np.testing.assert_allclose(p, fingertip_position(n, qs[n]), atol=1e-9)
            Jv = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kQDot, tip, [0, 0, 0], hand, hand)
            cols = [plant.GetJointByName(s["name"]).position_start() for s in FINGER_JOINTS[n]["joints"]]
            np.testing.assert_allclose(Jv[:, cols], fingertip_jacobian(n, qs[n]), atol=1e-9)

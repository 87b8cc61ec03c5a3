"""The numpy Allegro FK agrees with the Drake plant, and its Jacobian with finite differences."""

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.models.allegro import GRASP_FINGERS, JOINT_SLICES
from drake_grasp.models.allegro_fk import finger_fk, finger_jacobian, finger_state, fingers_state, \
    hand_q_from_fingers


def test_fingertips_match_drake(kinematics):
    rng = np.random.default_rng(3)
    lo, hi = kinematics.hand_limits()
    for _ in range(10):
        q = rng.uniform(lo, hi)
        ref = kinematics.fingertips_in_hand(q)  # index, middle, ring, thumb
        for row, name in enumerate(("index", "middle", "ring", "thumb")):
            centre, pad = finger_fk(name, q[JOINT_SLICES[name]])
            np.testing.assert_allclose(centre, ref[row], atol=1e-9)
            assert np.linalg.norm(pad) == pytest.approx(1.0)


@pytest.mark.parametrize("name", ["thumb", "index", "middle"])
def test_jacobian_matches_finite_differences(name):
    q = np.array([0.5, 0.3, 0.4, 0.5])
    _, _, jac = finger_jacobian(name, q)
    h = 1e-6
    num = np.column_stack([(finger_fk(name, q + h * e)[0] - finger_fk(name, q - h * e)[0]) / (2 * h) for e in np.eye(4)])
    np.testing.assert_allclose(jac, num, atol=1e-7)


def test_pad_is_the_distal_flexion_direction():
    q = np.array([0.0, 0.4, 0.4, 0.4])
    _, pad, jac = finger_jacobian("index", q)
    distal = jac[:, 3] / np.linalg.norm(jac[:, 3])
    np.testing.assert_allclose(pad, distal, atol=1e-12)


def test_hand_vector_layout():
    q = hand_q_from_fingers(np.arange(12.0))
    np.testing.assert_array_equal(q[12:16], [0, 1, 2, 3])  # thumb
    np.testing.assert_array_equal(q[0:4], [4, 5, 6, 7])  # index
    np.testing.assert_array_equal(q[8:12], 0)  # ring straight


def test_bad_input_is_rejected():
    with pytest.raises(InvalidInputError, match="shape"):
        finger_fk("index", np.zeros(3))
    with pytest.raises(InvalidInputError, match="finite"):
        finger_fk("index", [0, np.nan, 0, 0])


def test_fingers_state_matches_finger_state():
    q = np.random.default_rng(0).uniform(-0.3, 1.2, (7, 12))
    c, d, jac, axes = fingers_state(q)
    for k, name in enumerate(GRASP_FINGERS):
        c1, d1, j1, a1 = finger_state(name, q[:, 4 * k:4 * k + 4])
        np.testing.assert_allclose(c[:, k], c1, atol=1e-14)
        np.testing.assert_allclose(d[:, k], d1, atol=1e-14)
        np.testing.assert_allclose(jac[:, k], j1, atol=1e-14)
        np.testing.assert_allclose(axes[:, k], a1, atol=1e-14)

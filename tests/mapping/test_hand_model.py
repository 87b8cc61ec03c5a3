"""The human hand model: FK ↔ IK consistency, frames, mirror, capsules."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_grasp.errors import InvalidInputError
from drake_grasp.mapping import (capsule_names, estimate_hand_length, forward_keypoints, glove_from_keypoints,
                                 glove_limits, hand_capsules, hand_frame, keypoints_in_hand)
from drake_grasp.mapping.hand_model import SEGMENT_RATIOS


def _random(n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = glove_limits()
    g = lo + (hi - lo) * rng.random((n, 20))
    X = np.tile(np.eye(4), (n, 1, 1))
    X[:, :3, :3] = Rotation.random(n, random_state=seed).as_matrix()
    X[:, :3, 3] = rng.normal(size=(n, 3))
    return g, X


@pytest.mark.parametrize("hand", ["right", "left"])
def test_ik_inverts_fk(hand):
    g, X = _random(40)
    kp = forward_keypoints(g, X, hand=hand)
    g2, X2, res = glove_from_keypoints(kp, hand=hand)
    assert np.abs(g2 - g).max() < 1e-6
    assert np.abs(X2 - X).max() < 1e-9
    assert res.max() < 1e-8


def test_hand_frame_convention():
    kp = keypoints_in_hand(np.zeros(20))
    assert np.allclose(hand_frame(kp), np.eye(4), atol=1e-12)
    assert kp[4, 1] > 0 and kp[20, 1] < 0  # right hand: thumb at +y, little at -y
    flexed = keypoints_in_hand(np.r_[np.zeros(4), [0, 1.0, 1.0, 0.5] * 4])
    assert np.all(flexed[[8, 12, 16, 20], 0] > 0.03)  # flexion curls toward +x (out of the palm)
    left = keypoints_in_hand(np.zeros(20), hand="left")
    assert np.allclose(left[:, 1], -kp[:, 1])


def test_segment_lengths_follow_buchholz():
    L = 0.2
    kp = keypoints_in_hand(np.zeros(20), length=L)
    bones = np.linalg.norm(np.diff(kp[9:13], axis=0), axis=1)
    assert np.allclose(bones, L * np.array(SEGMENT_RATIOS["middle"]))
    assert estimate_hand_length(kp[None]) == pytest.approx(L)


def test_capsules_follow_keypoints():
    g, X = _random(3)
    kp = forward_keypoints(g, X)
    a, b, r = hand_capsules(kp)
    names = capsule_names()
    assert a.shape == b.shape == (3, len(names), 3) and len(r) == len(names)
    i = names.index("index_0")
    assert np.allclose(a[:, i], kp[:, 5]) and np.allclose(b[:, i], kp[:, 6])
    tip = names.index("index_2")  # the distal capsule ends one radius short of the tip landmark
    assert np.allclose(np.linalg.norm(kp[:, 8] - b[:, tip], axis=1), r[tip])


def test_bad_inputs_raise():
    with pytest.raises(InvalidInputError, match=r"\(\.\.\., 20\)"):
        keypoints_in_hand(np.zeros(19))
    with pytest.raises(InvalidInputError, match="hand must be"):
        keypoints_in_hand(np.zeros(20), hand="both")
    with pytest.raises(InvalidInputError, match="hand length"):
        keypoints_in_hand(np.zeros(20), length=0.5)
    with pytest.raises(InvalidInputError, match="finite"):
        glove_from_keypoints(np.full((2, 21, 3), np.nan))

"""The numpy iiwa chain and the arm reachability map against Drake's own kinematics."""

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis.arm_ik import ArmChain, rotation_error
from drake_grasp.synthesis.arm_reach import NOMINAL_ARM, ArmReach, random_rotations


@pytest.fixture(scope="module")
def chain(kinematics):
    return ArmChain.from_kinematics(kinematics)


def test_fk_matches_drake(chain, kinematics):
    q = np.random.default_rng(0).uniform(chain.lower, chain.upper, (20, 7))
    R, p = chain.fk(q)
    for k in range(len(q)):
        X = kinematics.palm_pose(q[k])
        np.testing.assert_allclose(p[k], X.translation(), atol=1e-12)
        np.testing.assert_allclose(R[k], X.rotation().matrix(), atol=1e-12)


def test_jacobian_matches_finite_differences(chain):
    q = np.random.default_rng(1).uniform(chain.lower, chain.upper, (3, 7))
    R0, p0, J = chain.fk(q, jacobian=True)
    h = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        R1, p1 = chain.fk(q + dq)
        np.testing.assert_allclose(J[:, :3, i], (p1 - p0) / h, atol=1e-5)
        np.testing.assert_allclose(J[:, 3:, i], rotation_error(R1, R0) / h, atol=1e-5)


def test_ik_reaches_poses_of_nearby_configurations(chain, kinematics):
    rng = np.random.default_rng(2)
    q_true = np.clip(NOMINAL_ARM + rng.normal(0, 0.4, (30, 7)), chain.lower, chain.upper)
    R, p = chain.fk(q_true)
    q, ok, pos, ang = chain.ik(R, p, np.tile(NOMINAL_ARM, (30, 1)))
    assert ok.mean() >= 0.9
    assert np.all(q >= chain.lower) and np.all(q <= chain.upper)
    for k in np.flatnonzero(ok):  # Drake's FK agrees with the solution
        X = kinematics.palm_pose(q[k])
        assert np.linalg.norm(X.translation() - p[k]) < 2e-4
        assert np.linalg.norm(rotation_error(R[k], X.rotation().matrix())) < 2e-3


def test_ik_rejects_non_finite_targets(chain):
    with pytest.raises(InvalidInputError, match="finite"):
        chain.ik(np.full((1, 3, 3), np.nan), np.zeros((1, 3)), NOMINAL_ARM[None])


def test_rotation_error_is_the_rotation_vector():
    R = random_rotations(50, np.random.default_rng(3))
    w = np.random.default_rng(4).normal(size=(50, 3))
    w *= (np.linspace(0.01, 3.1, 50) / np.linalg.norm(w, axis=1))[:, None]
    K = np.zeros((50, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    K -= np.swapaxes(K, 1, 2)
    th = np.linalg.norm(w, axis=1)[:, None, None]
    Kn = K / th
    E = np.eye(3) + np.sin(th) * Kn + (1 - np.cos(th)) * Kn @ Kn
    np.testing.assert_allclose(rotation_error(E @ R, R), w, atol=1e-7)


def test_arm_map_screen_agrees_with_its_own_solutions(kinematics):
    reach = ArmReach(ArmChain.from_kinematics(kinematics), np.eye(3), np.array([0.62, 0.0, 0.0]),
                     np.array([0.0, 0.0, 0.1]), np.array([0.07, 0.04, 0.12]), kin=kinematics,
                     num_orientations=2000, seed=0)
    assert 0.2 < reach.reachable_fraction < 1.0  # some palm orientations are out of the arm's reach
    # The map's own orientations pass the screen and are solved at their map pose.
    R = reach.map_rotations[:5]
    p = reach.centre_O - R @ reach.palm_offset_H
    assert np.all(reach.screen(R, p) == 0.0)
    assert all(reach.solve(R[k], p[k]) is not None for k in range(5))
    # Palm facing straight down onto the table from below is not reachable.
    up = np.array([[[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]])  # x_H = +z: approach from below
    assert reach.screen(up, np.array([[0.0, 0.0, -0.1]]))[0] > 0.0


def test_arm_map_rejects_bad_input(chain):
    with pytest.raises(InvalidInputError, match="p_WO"):
        ArmReach(chain, np.eye(3), np.array([np.nan, 0.0, 0.0]), np.zeros(3), np.zeros(3), num_orientations=10)
    with pytest.raises(InvalidInputError, match="num_orientations"):
        ArmReach(chain, np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), num_orientations=0)

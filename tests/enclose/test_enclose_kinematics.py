import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_grasp.enclose import (FINGER_JOINTS, FINGER_NAMES, PlanarFinger, allegro_finger,
                                 fingertip_jacobian, fingertip_position)
from drake_grasp.enclose.preshape import pinv_and_derivatives
from drake_grasp.errors import UnknownNameError



def central_fd(f, q, h=1e-6):
    """Central finite-difference Jacobian of ``f`` at ``q`` (last axis = joint)."""
    q = np.asarray(q, dtype=float)
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(len(q))], axis=-1)

angles = st.floats(-3.0, 3.0, allow_nan=False)


@given(angles, angles)
@settings(max_examples=50, deadline=None)
def test_planar_jacobian_is_the_papers_J_f(t1, t2):
    f = PlanarFinger()
    q = np.array([t1, t2])
    s1, c1, s12, c12 = np.sin(t1), np.cos(t1), np.sin(t1 + t2), np.cos(t1 + t2)
    paper = np.array([[s12 + s1, s12], [-c12 - c1, -c12]])
    np.testing.assert_allclose(f.point_jacobian(q), paper, atol=1e-12)
    np.testing.assert_allclose(central_fd(f.point, q), paper, atol=1e-8)


def test_planar_jacobian_symbolic():
    from pydrake.symbolic import Evaluate, Jacobian, Variable, cos, sin

    t1, t2 = Variable("t1"), Variable("t2")
    p = np.array([-(cos(t1) + cos(t1 + t2)), -(sin(t1) + sin(t1 + t2))])
    J = Jacobian(p, [t1, t2])
    f = PlanarFinger()
    for q in ([0.3, 0.9], [np.pi / 2, 0.0], [2.0, -1.1]):
        env = {t1: q[0], t2: q[1]}
        np.testing.assert_allclose(Evaluate(J, env).astype(float), f.point_jacobian(np.array(q)), atol=1e-12)
    # the straight finger hangs along -y
    np.testing.assert_allclose(f.point(np.array([np.pi / 2, 0.0])), [0.0, -2.0], atol=1e-12)


@pytest.mark.parametrize("mirror", [False, True])
@pytest.mark.parametrize("j", [None, 1])
def test_planar_point_jacobians_and_derivatives_fd(mirror, j):
    f = PlanarFinger((0.3, -0.2), (0.7, 0.5), mirror=mirror)
    q = np.array([1.1, 0.6])
    np.testing.assert_allclose(f.point_jacobian(q, j), central_fd(lambda x: f.point(x, j), q), atol=1e-8)
    D = f.point_jacobian_derivative(q, j)
    fd = central_fd(lambda x: f.point_jacobian(x, j), q)
    np.testing.assert_allclose(np.moveaxis(D, 0, -1), fd, atol=1e-8)


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_allegro_jacobians_fd(name):
    chain = allegro_finger(name)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(chain.lower, chain.upper)
        J = fingertip_jacobian(name, q)
        assert J.shape == (3, 4)
        err = np.abs(J - central_fd(lambda x: fingertip_position(name, x), q)).max()
        assert err < 1e-9
        for j in (None, 2, 3):
            D = chain.point_jacobian_derivative(q, j)
            fd = central_fd(lambda x: chain.point_jacobian(x, j), q)
            assert np.abs(np.moveaxis(D, 0, -1) - fd).max() < 1e-8


def test_allegro_convention_constants():
    assert set(FINGER_JOINTS) == set(FINGER_NAMES)
    # straight finger: tip = base + (0.0164 + 0.054 + 0.0384 + 0.0267) z, rolled about x
    np.testing.assert_allclose(fingertip_position("middle", np.zeros(4)), [0, 0, 0.0957 + 0.1355], atol=1e-12)
    idx = fingertip_position("index", np.zeros(4))
    assert idx[1] > 0.0435 and idx[0] == pytest.approx(0.0)  # roll -5 deg tilts index toward +y
    # flexion moves the fingertip toward +x (the palm side)
    assert fingertip_position("middle", [0, 0.5, 0.5, 0.5])[0] > 0.05
    thumb = allegro_finger("thumb")
    np.testing.assert_allclose(thumb.lower, [0.263, -0.105, -0.189, -0.162])
    np.testing.assert_allclose(thumb.upper, [1.396, 1.163, 1.644, 1.719])
    assert [j["name"] for j in FINGER_JOINTS["ring"]["joints"]] == [f"joint_{k}" for k in range(8, 12)]


def test_unknown_finger_lists_valid_names():
    with pytest.raises(UnknownNameError, match="index, middle, ring, thumb"):
        allegro_finger("pinky")


def test_pinv_derivative_fd():
    chain = allegro_finger("index")
    q = np.array([0.1, 0.4, 0.5, 0.3])
    _, dJp = pinv_and_derivatives(chain.point_jacobian(q), chain.point_jacobian_derivative(q))
    fd = central_fd(lambda x: np.linalg.pinv(chain.point_jacobian(x)), q)
    assert np.abs(np.moveaxis(dJp, 0, -1) - fd).max() < 1e-6


def test_closed_form_small_linear_algebra_matches_numpy():
    from drake_grasp.enclose.small_linalg import inverse_small, solve_small

    rng = np.random.default_rng(0)
    for d in (2, 3):
        for _ in range(50):
            A, b = rng.normal(size=(d, d)), rng.normal(size=d)
            inv, det = inverse_small(A)
            np.testing.assert_allclose(inv, np.linalg.inv(A), rtol=1e-9, atol=1e-9)
            assert det == pytest.approx(np.linalg.det(A), rel=1e-9, abs=1e-12)
            np.testing.assert_allclose(solve_small(A, b), np.linalg.solve(A, b), rtol=1e-9, atol=1e-9)
    with pytest.raises(np.linalg.LinAlgError):
        solve_small(np.zeros((3, 3)), np.ones(3))


def test_scalar_chain_ik_takes_the_same_steps_as_the_numpy_one():
    from drake_grasp.enclose.master_slave import _solve_ik_chain, solve_ik

    class NumpyOnly:  # hides the SerialChain so solve_ik takes its generic numpy path
        def __init__(self, f):
            self.f, self.lower, self.upper = f, f.lower, f.upper

        def point(self, q):
            return self.f.point(q)

        def point_jacobian(self, q):
            return self.f.point_jacobian(q)

    rng = np.random.default_rng(1)
    for name in ("index", "thumb"):
        f = allegro_finger(name)
        for _ in range(30):
            q0, target = rng.uniform(f.lower, f.upper), f.point(rng.uniform(f.lower, f.upper))
            a, ea = _solve_ik_chain(f, q0, target, 1e-9, 30, 1e-6)
            b, eb = solve_ik(NumpyOnly(f), q0, target, tol=1e-9)
            np.testing.assert_allclose(a, b, atol=1e-10)
            assert ea == pytest.approx(eb, abs=1e-12)


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_enclose_chains_agree_with_the_package_fk(name):
    """The enclose chains and :mod:`drake_grasp.models.allegro_fk` read one description."""
    from drake_grasp.models.allegro_fk import allegro_fingers, finger_jacobian

    chain, finger = allegro_finger(name), allegro_fingers()[name]
    np.testing.assert_array_equal(chain.lower, finger.lower)
    np.testing.assert_array_equal(chain.upper, finger.upper)
    rng = np.random.default_rng(11)
    for q in rng.uniform(chain.lower, chain.upper, (5, 4)):
        tip, _, jac = finger_jacobian(name, q)
        np.testing.assert_allclose(fingertip_position(name, q), tip, atol=1e-12)
        np.testing.assert_allclose(fingertip_jacobian(name, q), jac, atol=1e-12)

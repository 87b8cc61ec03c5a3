"""The batched trajectory sampling of plan_enclose (drake_grasp/enclose/batch.py,
docs/enclose.md §3 and §10): batched forward kinematics equals the scalar one, the
closed-form slave samples equal the sample-by-sample Newton reference, and the whole
plan equals its sample-by-sample reference (``batched=False``) to 1e-9 rad."""

import numpy as np
import pytest

from drake_grasp.enclose import allegro_finger, min_momentum_trajectory
from drake_grasp.enclose.allegro_kinematics import FINGER_NAMES
from drake_grasp.enclose.batch import (
    IK_TOL,
    _structure,
    points,
    slave_samples,
    slave_samples_many,
    slave_samples_reference,
)
from drake_grasp.enclose.chain import SerialChain, rpy_matrix
from drake_grasp.enclose.hand_plan import (
    FINGER_SLICES,
    PRESHAPE_TYPES,
    PROFILES,
    SLAVES,
    make_preshape,
    path_constraint_error,
    plan_enclose,
)
from drake_grasp.enclose.knots import KnotResult

INDEX = allegro_finger("index")
HAND_Q = np.array([0.0, 0.6, 0.5, 0.4] * 3 + [0.42, 1.07, 0.71, 1.56])
CONTACT = INDEX.point(np.array([0.0, 0.85, 0.7, 0.6]))
FREE = {"index": [0, 1, 2], "middle": [0, 1, 2], "ring": [0, 1, 2], "thumb": [1, 2, 3]}


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_batched_forward_kinematics_equals_the_scalar_chain(name):
    chain = allegro_finger(name)
    Q = np.random.default_rng(1).uniform(chain.lower, chain.upper, (40, 4))
    for j in (None, 0, 1, 2, 3):
        ref = np.array([chain.point(q, j) for q in Q])
        np.testing.assert_allclose(points(chain, Q, j), ref, rtol=0, atol=1e-15)


def test_batched_forward_kinematics_of_a_general_chain_falls_back_to_the_scalar_one():
    chain = SerialChain(np.zeros(3), rpy_matrix((0.1, 0.2, 0.3)), [(0, 0, 0), (0, 0, 0.05), (0.01, 0, 0.04)],
                        [(0, 0.3, 1.0), (0, 1, 0), (1, 1, 0)], (0, 0, 0.03), [-2] * 3, [2] * 3)
    Q = np.random.default_rng(2).uniform(-1, 1, (10, 3))
    np.testing.assert_allclose(points(chain, Q), [chain.point(q) for q in Q], atol=1e-15)
    assert _structure(chain) is None


def _targets_and_starts(chain, rng, n=60, spread=0.02):
    """Reachable targets (tips of random in-limit configurations) and starts that share
    the redundant joint of the target configuration and miss the others by ``spread``."""
    Qt = rng.uniform(chain.lower + 0.05, chain.upper - 0.05, (n, 4))
    Qi = Qt.copy()
    free = FREE[chain.name]
    Qi[:, free] += rng.normal(0, spread, (n, 3))
    return Qt, Qi, points(chain, Qt)


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_closed_form_slave_samples_equal_the_newton_reference(name):
    chain = allegro_finger(name)
    Qt, Qi, X = _targets_and_starts(chain, np.random.default_rng(3))
    Q, miss = slave_samples(chain, Qi, X)
    Qr, miss_r = slave_samples_reference(chain, Qi, X)
    np.testing.assert_allclose(Q, Qr, rtol=0, atol=1e-9)
    assert miss.max() < 1e-14 and miss_r.max() < 1e-13
    # the redundant joint is the start's; the solution is the target's own configuration
    fixed = [k for k in range(4) if k not in FREE[name]]
    np.testing.assert_array_equal(Q[:, fixed], Qi[:, fixed])
    np.testing.assert_allclose(Q, Qt, rtol=0, atol=1e-9)


def test_closed_form_takes_the_branch_of_the_start_behind_the_abduction_axis():
    chain = allegro_finger("middle")
    qt = np.array([0.3, -0.19, -0.17, -0.2])  # fingertip behind the abduction axis (x < 0 in the base)
    assert (points(chain, qt[None], None)[0] - chain.base_p) @ chain.base_R[:, 0] < 0
    Q, miss = slave_samples(chain, (qt + [0.01, 0.01, -0.01, 0.0])[None], chain.point(qt)[None])
    np.testing.assert_allclose(Q[0], qt, atol=1e-12)
    assert miss[0] < 1e-14


@pytest.mark.parametrize("name", ["ring", "thumb"])
def test_unreachable_or_out_of_limit_samples_fall_back_to_the_dls_ik(name):
    chain = allegro_finger(name)
    rng = np.random.default_rng(4)
    Qt, Qi, X = _targets_and_starts(chain, rng, n=6)
    X[0] = chain.base_p + 0.5 * (X[0] - chain.base_p) / np.linalg.norm(X[0] - chain.base_p)  # far out of reach
    limit = np.array(Qt[1])
    limit[FREE[name][1]] = chain.upper[FREE[name][1]] + 0.2  # the target needs a joint past its limit
    X[1] = chain.point(limit)
    Q, miss = slave_samples(chain, Qi, X)
    Qr, miss_r = slave_samples_reference(chain, Qi, X)
    np.testing.assert_allclose(Q, Qr, rtol=0, atol=1e-9)
    np.testing.assert_allclose(miss, miss_r, rtol=0, atol=1e-12)
    assert np.isfinite(Q).all() and (Q >= chain.lower).all() and (Q <= chain.upper).all()
    assert miss[0] > 0.1 and miss[1] > IK_TOL  # reported, not hidden
    assert miss[2:].max() < 1e-14


def test_stacked_fingers_of_one_design_equal_one_at_a_time():
    rng = np.random.default_rng(5)
    items = [(allegro_finger(n),) + _targets_and_starts(allegro_finger(n), rng, n=20)[1:]
             for n in ("middle", "ring", "thumb")]
    many = slave_samples_many(items)
    for (chain, Qi, X), (Q, miss) in zip(items, many):
        Q1, miss1 = slave_samples(chain, Qi, X)
        np.testing.assert_allclose(Q, Q1, rtol=0, atol=1e-15)
        np.testing.assert_allclose(miss, miss1, rtol=0, atol=1e-15)


class _ScalarOnly:
    """A finger without the batched ``points`` (min_momentum_trajectory's scalar path)."""

    def __init__(self, finger):
        self.finger = finger

    def point(self, q):
        return self.finger.point(q)


def test_min_momentum_trajectory_with_batched_points_equals_the_scalar_path():
    plan = plan_enclose("hook", HAND_Q, CONTACT)
    g = plan.grasp.master
    res = KnotResult(g.status, g.knots, g.errors, g.momenta, g.tips)
    for samples in (3, 100, 257):
        a = min_momentum_trajectory(res, 0.5, finger=INDEX, samples=samples)
        b = min_momentum_trajectory(res, 0.5, finger=_ScalarOnly(INDEX), samples=samples)
        np.testing.assert_allclose(a.times, b.times, rtol=0, atol=1e-15)
        np.testing.assert_allclose(a.positions, b.positions, rtol=0, atol=1e-12)


OFFSETS = {"pinch": {"thumb": (0.0, 0.004, 0.0)}, "fingertip": {"middle": (0.0, -0.004, 0.002)},
           "cylindrical": {"ring": (0.0, -0.003, 0.0)}, "hook": {"middle": (0.003, 0.0, 0.0)}}


@pytest.mark.parametrize("kind", PRESHAPE_TYPES)
@pytest.mark.parametrize("offsets", [False, True])
def test_plan_enclose_equals_its_sample_by_sample_reference(kind, offsets):
    kw = {"slave_offsets": OFFSETS[kind]} if offsets else {}
    for profile in PROFILES:
        fast = plan_enclose(kind, HAND_Q, CONTACT, profile=profile, **kw)
        ref = plan_enclose(kind, HAND_Q, CONTACT, profile=profile, batched=False, **kw)
        assert fast.status is ref.status and fast.converged
        np.testing.assert_allclose(fast.trajectory.times, ref.trajectory.times, rtol=0, atol=1e-15)
        np.testing.assert_allclose(fast.trajectory.positions, ref.trajectory.positions, rtol=0, atol=1e-9)
        assert fast.constraint_error == pytest.approx(ref.constraint_error, abs=1e-12)
        pre = make_preshape(kind, HAND_Q)
        checked = path_constraint_error(pre, fast.trajectory.positions, fast.slave_offsets)
        assert checked == pytest.approx(path_constraint_error(pre, fast.trajectory.positions, fast.slave_offsets,
                                                              batched=False), abs=1e-13)
        if profile == "min_momentum":
            assert checked <= fast.constraint_error + 1e-12 and fast.constraint_error < 1e-7


@pytest.mark.parametrize("kind", PRESHAPE_TYPES)
def test_slave_samples_are_the_knots_at_the_ends_and_move_smoothly(kind):
    """The redundant joint follows the slave's knots, so the samples end at the final knot
    without a jump (the earlier sample-to-sample IK drifted along its null space and met
    the final knot with a step of up to 0.019 rad in the last 5 ms)."""
    plan = plan_enclose(kind, HAND_Q, CONTACT)
    P = plan.trajectory.positions
    for i, name in enumerate(SLAVES[kind], start=1):
        qs = P[:, FINGER_SLICES[name]]
        np.testing.assert_array_equal(qs[0], HAND_Q[FINGER_SLICES[name]])
        np.testing.assert_array_equal(qs[-1], plan.grasp.knots[i][-1])
        steps = np.abs(np.diff(qs, axis=0)).max(axis=1)
        assert steps[-1] < 1e-3 and steps[-5:].max() < 1e-3 < steps.max()


@pytest.mark.parametrize("name", FINGER_NAMES)
def test_compiled_forward_kinematics_is_bit_for_bit_the_aligned_one(name):
    chain = allegro_finger(name)
    rng = np.random.default_rng(6)
    for _ in range(300):
        q = tuple(rng.uniform(-2.0, 2.0, 4).tolist())
        frames = chain._frames_aligned(q)
        assert chain._frames_fast(q) == frames
        chain._cache_key = None  # recompute the cached bundle and Jacobian columns at q
        _, _, cols = chain._jac_lists(q, None)
        assert chain._tip_jacobian(q) == (*frames[2], cols)

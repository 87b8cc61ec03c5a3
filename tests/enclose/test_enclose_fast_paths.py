"""The planner's fast paths give the results of their definitions: the grouped Preshape
Jacobian, the cheap conditioning test of the Newton step, axis-aligned forward kinematics,
and the exact-Newton tail of the knot iteration (docs/enclose.md §10)."""

import numpy as np
import pytest

from drake_grasp.enclose import MomentumModel, allegro_finger, estimate_convergence, min_momentum_trajectory
from drake_grasp.enclose.chain import SerialChain, rpy_matrix
from drake_grasp.enclose.hand_plan import EXACT_TAIL, FINGER_SLICES, PRESHAPE_TYPES, make_preshape, plan_enclose
from drake_grasp.enclose.knots import default_model, newton_step
from drake_grasp.enclose.master_slave import plan_grasp
from drake_grasp.enclose.momentum import SPATIAL
from drake_grasp.enclose.preshape import preshape_jacobian
from drake_grasp.enclose.preshape_fields import preshape_jacobian_reference
from drake_grasp.enclose.preshape2d import hook, pinch, planar_hand, unilateral_pinch

INDEX = allegro_finger("index")
HAND_Q = np.array([0.0, 0.6, 0.5, 0.4] * 3 + [0.42, 1.07, 0.71, 1.56])
CONTACT = INDEX.point(np.array([0.0, 0.85, 0.7, 0.6]))


@pytest.mark.parametrize("kind", PRESHAPE_TYPES)
@pytest.mark.parametrize("model", [MomentumModel(SPATIAL, curl_ratio=0.0),
                                   MomentumModel(SPATIAL, curl_ratio=0.5, curl_axis=(0.3, 1.0, 0.2))])
def test_grouped_preshape_jacobian_equals_the_finger_by_finger_definition(kind, model):
    rng = np.random.default_rng(3)
    for _ in range(10):
        hand_q = HAND_Q.copy()
        for name in ("index", "middle", "ring"):
            hand_q[FINGER_SLICES[name]] = rng.uniform([-0.3, 0.2, 0.2, 0.2], [0.3, 1.2, 1.2, 1.2])
        ps = make_preshape(kind, hand_q)
        q = rng.uniform([-0.3, 0.2, 0.2, 0.2], [0.3, 1.2, 1.2, 1.2])
        ref = preshape_jacobian_reference(INDEX, q, CONTACT, model, ps)
        np.testing.assert_allclose(preshape_jacobian(INDEX, q, CONTACT, model, ps), ref,
                                   atol=1e-12 * np.abs(ref).max())


def test_grouped_preshape_jacobian_equals_the_definition_in_the_plane():
    f1, f2 = planar_hand()
    model = MomentumModel()
    rng = np.random.default_rng(4)
    for make in (lambda q: pinch(f2, q, q), lambda q: hook(f2, q, q), lambda q: unilateral_pinch(f2, q, q)):
        for _ in range(10):
            ps = make(rng.uniform([1.0, 0.6], [1.3, 1.0]))
            q, c = rng.uniform([1.0, 0.6], [1.3, 1.0]), f1.point(rng.uniform([1.0, 0.6], [1.3, 1.0]))
            ref = preshape_jacobian_reference(f1, q, c, model, ps)
            np.testing.assert_allclose(preshape_jacobian(f1, q, c, model, ps), ref, atol=1e-12 * np.abs(ref).max())


def test_newton_step_follows_the_svd_conditioning_rule():
    rng = np.random.default_rng(5)
    G = rng.normal(size=3)
    for scale in (1.0, 1e-3, 1e-5, 1e-7, 1e-9):  # smallest singular value relative to the largest
        U, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        V, _ = np.linalg.qr(rng.normal(size=(4, 4)))
        J = U @ np.diag([1.0, 0.5, scale]) @ V[:3]
        dq = newton_step(J, G, cond_max=1e8)
        if scale < 1e-8:  # cond(J) = 1e9 > cond_max
            assert dq is None
        elif scale < 1e-6:  # cond 1e7: a step, from normal equations of condition 1e14
            assert dq is not None and np.isfinite(dq).all()
        else:
            np.testing.assert_allclose(dq, -np.linalg.pinv(J) @ G, rtol=1e-6)
    assert newton_step(np.zeros((3, 4)), G, 1e8) is None
    assert newton_step(np.full((3, 4), np.nan), G, 1e8) is None


def test_axis_aligned_forward_kinematics_equals_rodrigues():
    rng = np.random.default_rng(6)
    axes = [(0, 0, 1), (0, -1, 0), (1, 0, 0), (0, 1, 0), (-1, 0, 0)]
    chain = SerialChain((0.01, -0.02, 0.03), rpy_matrix((0.3, -0.7, 1.1)), rng.normal(scale=0.03, size=(5, 3)),
                        axes, (0.0, 0.0, 0.02), -np.pi * np.ones(5), np.pi * np.ones(5))
    fingers = [chain] + [allegro_finger(n) for n in ("index", "middle", "ring", "thumb")]
    for f in fingers:
        assert f._aligned is not None
        for _ in range(20):
            q = tuple(rng.uniform(-2.0, 2.0, f.n))
            for a, b in zip(f._frames_aligned(q), f._frames_general(q)):
                np.testing.assert_allclose(np.array(a), np.array(b), atol=1e-15)


@pytest.mark.parametrize("kind", PRESHAPE_TYPES)
def test_exact_tail_keeps_the_preshape_path_and_finishes_quadratically(kind):
    model = default_model(INDEX)
    ps = make_preshape(kind, HAND_Q)
    full = plan_grasp(INDEX, CONTACT, ps, model)
    tail = plan_grasp(INDEX, CONTACT, ps, model, exact_tail=EXACT_TAIL)
    assert full.converged and tail.converged
    assert tail.master.iterations < full.master.iterations or kind == "pinch" and tail.master.iterations <= 5
    assert tail.master.fallbacks == 0
    assert tail.master.errors[-1] <= 1e-6
    assert tail.master.arrival_momentum < 1e-5  # G3 = -r / dt at the contact
    # the knots agree until the tail starts ...
    start = int(np.argmax(tail.master.errors <= EXACT_TAIL * tail.master.errors[0]))
    np.testing.assert_array_equal(tail.master.knots[:start + 1], full.master.knots[:start + 1])
    # ... and the timed fingertip paths differ by micrometres (the start is 43 mm away)
    paths = []
    for plan in (full, tail):
        traj = min_momentum_trajectory(plan.master, 0.5, finger=INDEX, samples=200)
        paths.append(np.array([INDEX.point(q) for q in traj.positions]))
    assert np.max(np.linalg.norm(paths[0] - paths[1], axis=1)) < 2e-5  # m
    # the tail converges quadratically: each error about the square of the last (in m)
    tail_errors = tail.master.errors[start:]
    tail_errors = tail_errors[tail_errors > 1e-12]
    if len(tail_errors) >= 3:
        assert estimate_convergence(tail_errors, tail=1).order > 1.6


def test_exact_tail_outside_zero_one_is_refused():
    from drake_grasp.enclose import plan_knots
    from drake_grasp.errors import InvalidInputError

    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(InvalidInputError, match="exact_tail"):
            plan_knots(INDEX, [0.0, 0.6, 0.5, 0.4], CONTACT, exact_tail=bad)


def test_plan_enclose_uses_the_exact_tail_and_keeps_the_coupling():
    plan = plan_enclose("hook", HAND_Q, CONTACT, samples=40)
    paper = plan_enclose("hook", HAND_Q, CONTACT, samples=40, exact_tail=0.0)
    assert plan.converged and paper.converged
    assert plan.grasp.master.iterations < paper.grasp.master.iterations
    assert plan.constraint_error < 1e-6
    np.testing.assert_allclose(plan.final[FINGER_SLICES["index"]], paper.final[FINGER_SLICES["index"]], atol=1e-4)
    assert np.isfinite(plan.plan_cpu_s) and plan.plan_cpu_s > 0

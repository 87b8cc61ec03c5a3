"""Alg. 2 on a small hierarchy: pruning, reachability bound, improvement."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drake_grasp.adaptation.gaiting import FingertipWorkspace, GaitSearch
from drake_grasp.adaptation.virtual_frame import rest_lengths
from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis import build_hierarchy


@pytest.fixture(scope="module")
def plane_search():
    # Fingertip units on a 10 x 10 cm plate z = 0 (object frame = hand frame), normals +z.
    g = np.linspace(-0.05, 0.05, 21)
    pts = np.array([[x, y, 0.0] for x in g for y in g])
    normals = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    h = build_hierarchy(pts, normals, max_leaf_units=4, top_partitions=4, branching=4, seed=0)
    # Every finger reaches the whole slab above the plate.
    box = np.array([[x, y, z] for x in np.linspace(-0.06, 0.06, 31) for y in np.linspace(-0.06, 0.06, 31)
                    for z in np.linspace(0.0, 0.03, 8)])
    ws = FingertipWorkspace({0: box, 1: box, 2: box})
    return GaitSearch(h, pts, normals, ws, max_nodes=400), pts


def _tips(points):
    return np.asarray(points, float) + [0, 0, 0.012]


def test_plan_moves_one_finger_toward_the_target_rest_length(plane_search):
    search, _ = plane_search
    tips = _tips([[0.0, -0.03, 0], [0.03, 0.02, 0], [-0.03, 0.02, 0]])  # thumb, index, middle
    L_star = rest_lengths(tips) + [0.0, 0.01, 0.0]  # index 1 cm farther from the centre
    plan = search.plan_finger(1, tips, RigidTransform(), L_star)
    assert plan.improves and plan.objective < 0.5 * plan.start_objective
    moved = tips.copy()
    moved[1] = plan.p_hat
    # Eq. 20: the other fingertips keep their contacts, so only L changes through the index.
    err_before = np.linalg.norm(rest_lengths(tips) - L_star)
    assert np.linalg.norm(rest_lengths(moved) - L_star) < err_before
    assert plan.p_hat[2] == pytest.approx(0.012)  # on the surface, offset by the tip radius
    assert 0 < plan.nodes_explored <= 400


def test_both_fingers_planned_and_the_better_kept(plane_search):
    search, _ = plane_search
    tips = _tips([[0.0, -0.03, 0], [0.03, 0.02, 0], [-0.03, 0.02, 0]])
    L_star = rest_lengths(tips) + [0.0, 0.0, 0.012]  # only the middle should move
    best = search.plan(tips, RigidTransform(), L_star)
    singles = [search.plan_finger(f, tips, RigidTransform(), L_star) for f in (1, 2)]
    assert best.finger == 2
    assert best.objective == pytest.approx(min(p.objective for p in singles))


def test_reachability_bound_prunes_unreachable_nodes(plane_search):
    search, pts = plane_search
    tips = _tips([[0.0, -0.03, 0], [0.03, 0.02, 0], [-0.03, 0.02, 0]])
    # Only x <= 0.035 is reachable for the index: a far target must not pull it beyond.
    reach = np.array([p for p in pts if p[0] <= 0.035]) + [0, 0, 0.012]
    narrow = GaitSearch(search.h, pts, np.tile([0, 0, 1.0], (len(pts), 1)),
                        FingertipWorkspace({0: reach, 1: reach, 2: reach}), eps_r=0.002)
    L_star = rest_lengths(tips) + [0.0, 0.05, 0.0]
    plan = narrow.plan_finger(1, tips, RigidTransform(), L_star)
    assert plan.p_hat[0] <= 0.035 + 0.004 + narrow.eps_r


def test_thumb_is_never_relocated(plane_search):
    search, _ = plane_search
    with pytest.raises(InvalidInputError, match="index"):
        search.plan_finger(0, _tips(np.zeros((3, 3))), RigidTransform(), np.zeros(3))


def test_workspace_residual_is_zero_inside_and_the_distance_outside():
    box = np.array([[x, y, 0.0] for x in np.linspace(0, 0.1, 26) for y in np.linspace(0, 0.1, 26)])
    ws = FingertipWorkspace({1: box})
    assert ws.residual(1, [[0.05, 0.05, 0.0]])[0] == 0.0
    assert ws.residual(1, [[0.05, 0.05, 0.02]])[0] == pytest.approx(0.02, abs=0.006)

"""Alg. 2 on a small hierarchy: pruning, reachability bound, improvement."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drake_grasp.adaptation.gaiting import FingertipWorkspace, GaitSearch, relocatable_fingers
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


def test_the_fingers_option_plans_only_the_fingertips_it_names(plane_search):
    search, pts = plane_search
    tips = _tips([[0.0, -0.03, 0], [0.03, 0.02, 0], [-0.03, 0.02, 0]])
    L_star = rest_lengths(tips) + [0.0, 0.012, 0.0]  # the index would be the better move
    assert search.plan(tips, RigidTransform(), L_star).finger == 1
    middle_only = GaitSearch(search.h, pts, np.tile([0, 0, 1.0], (len(pts), 1)), search.workspace, max_nodes=400,
                             fingers=[2])
    plan = middle_only.plan(tips, RigidTransform(), L_star)
    assert plan.finger == 2 and middle_only.fingers == (2,)
    # only the middle is searched (not both planned and the index filtered out afterwards)
    assert plan.nodes_explored == middle_only.plan_finger(2, tips, RigidTransform(), L_star).nodes_explored
    assert search.plan(tips, RigidTransform(), L_star).nodes_explored > plan.nodes_explored
    for bad in ((), (0, 2), (3,), "x", "12", [1.9], [True], None, 2):
        with pytest.raises(InvalidInputError, match="fingers"):
            GaitSearch(search.h, pts, np.tile([0, 0, 1.0], (len(pts), 1)), search.workspace, fingers=bad)
    assert relocatable_fingers({2, 1}) == relocatable_fingers([1, 2, 2]) == (1, 2)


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


@pytest.fixture(scope="module")
def cylinder_search():
    # Units on a cylinder (radius 3 cm, height 10 cm, axis z = up), normals radial; COM at
    # the origin; every finger reaches the whole shell around it.
    r = 0.03
    ang = np.linspace(-np.pi, np.pi, 48, endpoint=False)
    zs = np.linspace(-0.05, 0.05, 21)
    pts = np.array([[r * np.cos(a), r * np.sin(a), z] for a in ang for z in zs])
    normals = pts * [1, 1, 0] / r
    h = build_hierarchy(pts, normals, max_leaf_units=4, top_partitions=4, branching=4, seed=0)
    g = np.linspace(-0.06, 0.06, 25)
    box = np.array([[x, y, z] for x in g for y in g for z in g])
    ws = FingertipWorkspace({0: box, 1: box, 2: box})

    def make(**kw):
        return GaitSearch(h, pts, normals, ws, **{"com": np.zeros(3), **kw})
    return make


def _cyl_tips():
    r, a = 0.03 + 0.012, np.pi / 6  # tip centres 12 mm off the surface
    return np.array([[-r, 0, 0], [r * np.cos(a), r * np.sin(a), 0.02], [r * np.cos(a), -r * np.sin(a), -0.02]])


def test_the_capacity_objective_moves_a_fingertip_to_a_grasp_that_carries_more(cylinder_search):
    from drake_grasp.adaptation.load_capacity import gravity_capacity

    search = cylinder_search(objective="capacity", max_move=0.03, capacity_gain=0.05)
    tips, up = _cyl_tips(), np.array([0.0, 0.0, 1.0])
    plan = search.plan(tips, RigidTransform(), np.full(3, 0.05), up)
    assert plan.improves and plan.finger in (1, 2)
    assert np.linalg.norm(plan.p_hat - tips[plan.finger]) <= 0.03 + 1e-9

    def capacity(t):  # contacts: the tip centres pulled back onto the surface
        p = t - 0.012 * (t * [1, 1, 0]) / np.linalg.norm(t[:, :2], axis=1, keepdims=True)
        return gravity_capacity(p, p * [1, 1, 0] / 0.03, up, np.zeros(3))
    moved = tips.copy()
    moved[plan.finger] = plan.p_hat
    assert capacity(moved) == pytest.approx(-plan.objective, rel=1e-6)
    assert capacity(moved) > capacity(tips) + 0.05
    with pytest.raises(InvalidInputError, match="up_O"):
        search.plan(tips, RigidTransform(), np.full(3, 0.05))


def test_a_grasp_that_already_carries_enough_is_not_relocated(cylinder_search):
    tips, up = _cyl_tips(), np.array([0.0, 0.0, 1.0])
    free = cylinder_search(objective="capacity", max_move=0.03, capacity_gain=0.05)
    plan = free.plan(tips, RigidTransform(), np.full(3, 0.05), up)
    current = -plan.start_objective - 0.05  # the grasp's capacity now (N per N)
    assert plan.improves and current > 0
    above = cylinder_search(objective="capacity", max_move=0.03, capacity_gain=0.05, capacity_below=current + 1e-6)
    same = above.plan(tips, RigidTransform(), np.full(3, 0.05), up)
    assert same.improves and np.allclose(same.p_hat, plan.p_hat)  # below the bound: the same plan
    gated = cylinder_search(objective="capacity", max_move=0.03, capacity_gain=0.05, capacity_below=current - 1e-6)
    g = gated.plan(tips, RigidTransform(), np.full(3, 0.05), up)
    assert not g.improves and g.nodes_explored == 0 and g.objective == pytest.approx(-current)
    np.testing.assert_allclose(g.p_hat, tips[g.finger])  # stays where it is
    for bad in (0.0, -1.0, float("nan"), "x"):
        with pytest.raises(InvalidInputError, match="capacity_below"):
            cylinder_search(objective="capacity", capacity_below=bad)
    with pytest.raises(InvalidInputError, match="capacity_below acts only"):
        cylinder_search(capacity_below=1.2)  # Eq. 19's objective


def test_a_fingertip_is_not_lifted_when_the_other_two_would_let_the_object_turn_over(cylinder_search):
    tips, up = _cyl_tips(), np.array([0.0, 0.0, 1.0])
    search = cylinder_search(min_margin=0.0)  # Alg. 2's objective, with the pendulum check
    # index lifted: thumb (z 0) and middle (z -2 cm) hold, the axis passes under the COM
    units = search.current_units(tips)
    assert search.margin(1, units, up) < 0 < search.margin(2, units, up)
    L_star = rest_lengths(tips) + [0.0, 0.01, 0.01]
    index = search.plan_finger(1, tips, RigidTransform(), L_star, up)
    assert not index.improves and index.objective == np.inf and index.nodes_explored == 0
    assert search.plan(tips, RigidTransform(), L_star, up).finger == 2
    # upside down, the roles swap
    assert search.plan_finger(2, tips, RigidTransform(), L_star, -up).objective == np.inf


def test_load_aware_options_are_validated(cylinder_search):
    with pytest.raises(InvalidInputError, match="objective"):
        cylinder_search(objective="fastest")
    with pytest.raises(InvalidInputError, match="unknown gait planner option.*min_margn"):
        cylinder_search(min_margn=0.01)
    with pytest.raises(InvalidInputError, match="max_move"):
        cylinder_search(max_move=0.0)
    with pytest.raises(InvalidInputError, match="com"):
        cylinder_search(objective="capacity", com=None)
    for bad in ({"min_margin": float("nan")}, {"min_margin": float("inf")}, {"max_move": "a"},
                {"max_evaluations": 0}, {"max_evaluations": 1.5}, {"capacity_mu": None}, {"capacity_edges": 2}):
        with pytest.raises(InvalidInputError):
            cylinder_search(**bad)
    with pytest.raises(InvalidInputError, match="up_O"):  # the pendulum check alone needs it too
        cylinder_search(min_margin=0.0).plan(_cyl_tips(), RigidTransform(), np.full(3, 0.05))


def test_the_planner_system_gives_the_search_the_up_direction_from_the_object_pose(cylinder_search):
    from pydrake.common.value import AbstractValue
    from pydrake.math import RollPitchYaw

    from drake_grasp.adaptation.gaiting import GaitingPlanner

    tips = _cyl_tips()
    L_star = rest_lengths(tips) + [0.0, 0.01, 0.01]
    chosen = {}
    for name, X in (("upright", RigidTransform()), ("upside down", RigidTransform(RollPitchYaw(np.pi, 0, 0), [0] * 3))):
        planner = GaitingPlanner(cylinder_search(min_margin=0.0), object_body_index=1, hand_body_index=0)
        ctx = planner.CreateDefaultContext()
        planner.GetInputPort("gait_request").FixValue(ctx, np.r_[1.0, L_star])
        planner.GetInputPort("fingertip_positions").FixValue(ctx, tips.ravel())
        planner.GetInputPort("body_poses").FixValue(ctx, AbstractValue.Make([X, X]))  # hand and object turn together
        planner.ExecuteForcedEvents(ctx)
        chosen[name] = int(planner.GetOutputPort("gait_plan").Eval(ctx)[1])
    assert chosen == {"upright": 2, "upside down": 1}

"""Alg. 1 and the realisation step: Kabsch, refinement, collision check, determinism, failures."""

import json

import numpy as np
import pytest
import trimesh

from drake_grasp.objects import GraspObject, get_object
from drake_grasp.models.allegro import TIP_RADIUS
from drake_grasp.models.allegro_fk import hand_q_from_fingers
from drake_grasp.synthesis.grasp_pose import _limits, kabsch, refine_grasp
from drake_grasp.synthesis.hand_collision import BOX_CORNERS, HandCollisionChecker, hand_boxes
from drake_grasp.synthesis.hfts_planner import HFTSPlanner, PlannerSettings


def test_kabsch_recovers_a_rigid_motion():
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    src = rng.normal(size=(3, 3))
    R, t = kabsch(src, src @ q.T + [0.1, -0.2, 0.3])
    np.testing.assert_allclose(R, q, atol=1e-10)
    np.testing.assert_allclose(t, [0.1, -0.2, 0.3], atol=1e-10)


def test_refinement_reaches_nearby_contacts(small_table):
    rng = np.random.default_rng(1)
    worst = []
    for i in rng.choice(len(small_table), 10, replace=False):
        c, d = small_table.centres[i], small_table.pads[i]
        targets = c + rng.normal(0, 0.003, (3, 3))
        R, p = kabsch(c, targets)
        fit = refine_grasp(small_table.q[i], R, p, targets, d)
        worst.append(fit.position_error.max())
    assert np.median(worst) < 2e-4  # m


def test_refinement_moves_the_palm_when_a_joint_is_at_its_limit():
    """A bottle2 realisation (T_p = 10) on which clipping the Gauss-Newton step at the joint
    limits stalled 4.2 mm off a contact: with the limited joints held (active set) the palm
    and the other joints take up the motion and every tip reaches its target."""
    q0 = [1.095617, 0.707135, 1.135731, -0.147851, 0.332796, 0.366758, 0.652295, 0.081388,
          -0.209521, 0.32108, 1.601939, -0.200659]
    R = np.array([[0.988323, 0.082881, -0.12786], [0.151517, -0.445763, 0.882235],
                  [0.016125, -0.891306, -0.453115]])
    u, _, vt = np.linalg.svd(R)
    targets = np.array([[0.011823, -0.03486, 0.129986], [-0.025817, 0.030174, 0.026211],
                        [-0.021186, 0.032206, 0.127987]])
    inward = np.array([[-0.226708, 0.973963, 0.0], [0.416539, -0.909118, 0.0], [0.320337, -0.947304, 0.0]])
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    fit = refine_grasp(np.array(q0), u @ vt, np.array([-0.078005, -0.115528, 0.180049]), targets, inward)
    lower, upper = _limits()
    assert np.all(fit.q >= lower) and np.all(fit.q <= upper)
    assert fit.position_error.max() < 1e-6  # m (was 4.2e-3 with the clipped step)
    assert fit.pad_angle.max() < 0.5  # rad, on the pad


def test_collision_checker_sees_a_palm_inside_the_object():
    obj = get_object("box")
    pts, _ = obj.sample_surface(2000, seed=0)
    checker = HandCollisionChecker(pts, obj.parts)
    far = checker.check(np.eye(3), np.array([0.5, 0.0, 0.3]), np.zeros(16), contact_fingers=())
    assert far["object_clear"] and far["table_clear"]
    inside = checker.check(np.eye(3), np.array([0.0, 0.0, 0.02]), np.zeros(16), contact_fingers=())
    assert not inside["object_clear"]
    low = checker.check(np.eye(3), np.array([0.5, 0.0, -0.05]), np.zeros(16), contact_fingers=())
    assert not low["table_clear"]


def test_contact_fingers_distal_box_end_may_touch_but_other_links_may_not():
    """The rule for the distal box of a contact finger (its end near the tip may touch) holds in
    both the surface-sample and the convex-part test; a middle link corner inside still collides."""
    q = hand_q_from_fingers(np.full(12, 0.3))
    boxes = hand_boxes(q)
    tip = boxes.tips["index"]

    def cube_at(box: int) -> trimesh.Trimesh:
        """A 6 mm cube in the box's own frame holding the box corner nearest the tip 2.5 mm deep."""
        signs = BOX_CORNERS[np.argmin(np.linalg.norm(
            boxes.centres[box] + (BOX_CORNERS * boxes.half[box]) @ boxes.rotations[box].T - tip, axis=1))]
        corner = boxes.centres[box] + boxes.rotations[box] @ (signs * boxes.half[box])
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = boxes.rotations[box], corner + boxes.rotations[box] @ (signs * 0.0005)
        return trimesh.creation.box(extents=(0.006, 0.006, 0.006), transform=X)

    def parts_only(cube) -> HandCollisionChecker:  # the convex-part test alone (no surface samples)
        return HandCollisionChecker(np.zeros((0, 3)), [cube])

    distal = next(i for i in range(len(boxes.half)) if boxes.distal[i] and boxes.finger[i] == "index")
    cube = cube_at(distal)
    pts, _ = trimesh.sample.sample_surface_even(cube, 400, seed=0)
    with_samples = HandCollisionChecker(np.asarray(pts), [cube])
    I, O = np.eye(3), np.zeros(3)
    assert with_samples.check(I, O, q, contact_fingers=("index",))["object_clear"]
    assert parts_only(cube).check(I, O, q, contact_fingers=("index",))["object_clear"]
    hit = parts_only(cube).check(I, O, q, contact_fingers=("middle",))
    assert not hit["object_clear"] and hit["penetration"] == pytest.approx(0.0025, abs=2e-4)
    middle_link = distal - 1  # the index link before the distal one: never exempt
    hit = parts_only(cube_at(middle_link)).check(I, O, q, contact_fingers=("index",))
    assert not hit["object_clear"] and hit["penetration"] == pytest.approx(0.0025, abs=2e-4)


def test_checking_several_palm_positions_at_once_is_checking_each():
    obj = get_object("box")
    pts, _ = obj.sample_surface(2000, seed=0)
    checker = HandCollisionChecker(pts, obj.parts)
    rng = np.random.default_rng(3)
    verdicts = set()
    for _ in range(40):
        R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        R *= np.sign(np.linalg.det(R))
        start = rng.uniform([-0.15, -0.15, 0.0], [0.15, 0.15, 0.2])
        path = start - np.array([1.0, 0.5, 0.0])[:, None] * 0.08 * R[:, 0]
        q = hand_q_from_fingers(rng.uniform(0.0, 1.0, 12))
        each = [checker.check(R, p, q, contact_fingers=()) for p in path]
        both = checker.check(R, path, q, contact_fingers=())
        assert both["object_clear"] == all(c["object_clear"] for c in each)
        assert both["table_clear"] == all(c["table_clear"] for c in each)
        assert np.isclose(both["lowest"], min(c["lowest"] for c in each))
        assert np.isclose(both["penetration"], max(c["penetration"] for c in each))
        verdicts.add((both["object_clear"], both["table_clear"]))
    assert len(verdicts) >= 3  # clear, in the object, under the table all occur


def test_same_seed_same_grasp(small_table):
    planner = HFTSPlanner(get_object("cylinder"), small_table, num_samples=1500)
    a = planner.plan(7).to_json()
    b = HFTSPlanner(get_object("cylinder"), small_table, num_samples=1500).plan(7).to_json()
    a.pop("time_s"), b.pop("time_s")
    assert json.dumps(a) == json.dumps(b)


def test_successful_grasps_are_consistent(full_table):
    planner = HFTSPlanner(get_object("cylinder"), full_table, num_samples=1500,
                          settings=PlannerSettings(max_residual=0.03))
    results = [planner.plan(s) for s in range(15)]
    ok = [r for r in results if r.success]
    assert ok, [r.reason for r in results]
    restarts = planner.settings.restarts
    assert all(1 <= r.descents <= 1 + restarts and r.to_json()["descents"] == r.descents for r in ok)
    assert any(r.descents == 1 for r in ok) and all(r.descents == 1 + restarts for r in results if not r.success)
    for r in ok:
        g = r.grasp
        assert g.quality > 0 and g.position_error <= planner.settings.max_position_error
        assert g.theta == g.quality - planner.settings.alpha * g.residual
        # The fingertip spheres touch the contacts: centres at p + r n in the object frame.
        from drake_grasp.models.allegro_fk import finger_fk

        for k, name in enumerate(("thumb", "index", "middle")):
            sl = {"thumb": slice(12, 16), "index": slice(0, 4), "middle": slice(4, 8)}[name]
            c_H, _ = finger_fk(name, g.hand_q[sl])
            c_O = g.R_OH @ c_H + g.p_OH
            np.testing.assert_allclose(c_O, g.contacts[k] + TIP_RADIUS * g.normals[k], atol=2e-3)
        assert planner.checker.check(g.R_OH, g.p_OH, g.hand_q)["object_clear"]
    assert hand_q_from_fingers(np.zeros(12)).shape == (16,)


def test_no_flat_region_is_a_clear_failure(small_table):
    tiny = trimesh.creation.icosphere(subdivisions=3, radius=0.008)
    tiny.apply_translation([0, 0, 0.008])
    obj = GraspObject(name="tiny_sphere", mass=0.01, mesh=tiny, parts=(tiny,))
    planner = HFTSPlanner(obj, small_table, num_samples=1000)
    result = planner.plan(0)
    assert not result.success and result.grasp is None
    assert "no fingertip-sized flat region" in result.reason
    assert json.loads(json.dumps(result.to_json()))["success"] is False


def test_screens_prune_before_quality(small_table):
    """Screened-out nodes get θ = −1 − violation and Q = 0 without an epsilon evaluation."""
    planner = HFTSPlanner(get_object("cylinder"), small_table, num_samples=1500)
    planner.plan(3)
    vals = {nd: v for nd, v in planner._cache.items()}
    rejected = [nd for nd, v in vals.items() if v[0] <= -1.0]
    assert rejected and sum(planner.screened.values()) >= len(rejected)
    assert all(vals[nd][4] == 0.0 for nd in rejected)
    assert not set(rejected) & set(planner.graph._quality)  # no Q computed for them
    for nd, v in vals.items():  # survivors: θ = Q − α R exactly
        if v[4] > 0:
            assert v[0] == v[4] - planner.settings.alpha * v[5]


def test_start_nodes_are_feasible_and_cached(small_table):
    planner = HFTSPlanner(get_object("cylinder"), small_table, num_samples=1500)
    starts = planner.start_nodes()
    assert starts is planner.start_nodes()
    first = planner.graph.num_levels - 2
    assert all(nd.level == first for nd in starts)
    theta = planner.evaluate(starts)[:, 0]
    # All feasible (θ > 0), or, when fewer than min_starts are, the min_starts best.
    assert np.all(theta > 0) or len(starts) == planner.settings.min_starts
    assert len(starts) >= min(planner.settings.min_starts, planner.graph.level_size(first))
    wide = HFTSPlanner(get_object("cylinder"), small_table, num_samples=1500, settings=PlannerSettings(min_starts=16))
    assert len(wide.start_nodes()) >= 16


def test_starts_are_ranked_and_drawn_without_replacement_in_a_run(small_table):
    """Ranked starts (fewer feasible than min_starts): screen-passing ones before screened-out
    ones; a run's descents take the start_window best unused starts, never one start twice
    until all were used."""
    planner = HFTSPlanner(get_object("cylinder"), small_table, num_samples=1500,
                          settings=PlannerSettings(min_starts=64, start_window=3))
    starts = planner.start_nodes()
    theta = planner.evaluate(starts)[:, 0]
    passing = theta > -1.0
    assert np.all(np.diff(passing.astype(int)) <= 0)  # no passing start after a screened-out one
    assert planner._starts_ranked  # min_starts = 64 > the feasible starts of this small table
    rng = np.random.default_rng(0)
    planner._used_starts = set()
    drawn = [planner._draw_start(rng) for _ in range(len(starts))]
    assert len(set(drawn)) == len(starts)  # without replacement
    for k, g in enumerate(drawn):  # always among the 3 best not drawn before
        fresh = [nd for nd in starts if nd not in drawn[:k]]
        assert g in fresh[:3]
    assert planner._draw_start(rng) in starts  # all used: begins again


def test_screen_rejects_a_palm_inside_the_object(small_table):
    """The depth-grid probe agrees with the exact checker on a grossly colliding hand pose."""
    planner = HFTSPlanner(get_object("box"), small_table, num_samples=1500)
    probes = planner._screen.base_probes
    assert planner.depth(probes + [0.0, 0.0, 0.03]).max() > 0.01  # palm probes moved into the box
    assert planner.depth(probes + [0.3, 0.0, 0.3]).max() < 0


def test_finger_check_rejects_in_the_planner_with_its_own_reason(full_table):
    """A planner whose finger check reports crossed fingers realises nothing and says why;
    the candidates are counted under that reason, not as arm failures."""
    planner = HFTSPlanner(get_object("cylinder"), full_table, num_samples=1500,
                          settings=PlannerSettings(max_residual=0.03, restarts=3))  # the first two candidates are below the table
    seen = []

    def crossed(hand_q):
        seen.append(np.asarray(hand_q).shape)
        return 0.005, "link_1-link_5"

    planner.set_finger_check(crossed)
    result = planner.plan(0, arm_check=lambda cand: np.zeros(7))
    assert not result.success and result.reason.startswith("fingers cross")
    assert seen and all(s == (16,) for s in seen)
    assert planner.rejections.get("fingers cross at contact", 0) >= 1
    assert "the arm cannot reach the palm pose" not in planner.rejections
    planner.set_finger_check(lambda hand_q: (0.0, ""))
    assert planner.plan(0).success

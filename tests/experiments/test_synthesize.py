"""A synthesised HFTS grasp on the cylinder holds in simulation; the CLI prints its records.

A grasp that does not hold ends as a failed trial with its reason: dropped before the
test, or pushed out of the hand during it (the simulation stops there, finite)."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from drake_grasp.objects import get_object
from drake_grasp.station import Scenario
from drake_grasp.station.scenario import apply_overrides
from drake_grasp.synthesis.planning import arm_checker, make_planner, synthesize
from drake_grasp.experiments.grasp_execution import DIRECTIONS, DisturbanceSource, execute_grasp


@pytest.fixture(scope="module")
def cylinder_grasp(kinematics):
    scenario = apply_overrides(Scenario(), {"object.name": "cylinder", "plant.friction": 1.0})
    planner = make_planner(get_object("cylinder"), scenario=scenario, progress=False)
    result, runs, _ = synthesize(planner, np.random.default_rng(0), arm_check=arm_checker(scenario, kinematics),
                                 max_runs=30)
    return scenario, result


def test_cylinder_grasp_is_synthesised(cylinder_grasp):
    _, result = cylinder_grasp
    assert result.success, result.reason
    assert result.grasp.quality > 0 and result.grasp.arm_q is not None


def test_cylinder_grasp_holds_six_directions(cylinder_grasp, kinematics, tmp_path):
    from drake_grasp.station.replay import save_replay, start_meshcat

    scenario, result = cylinder_grasp
    meshcat, stations = start_meshcat(), []
    out = execute_grasp(scenario, result.grasp, kin=kinematics, meshcat=meshcat, on_station=stations.append)
    assert out["held"], out
    assert out["max_displacement_m"] < 0.02, out
    assert out["stable_2cm"] and out["stable_10cm"] and out["failure"] is None, out
    assert set(out["displacement_m"]) == {"+x", "-x", "+y", "-y", "+z", "-z"}
    assert out["approach_moved_m"] < 0.005, out  # the approach does not push the object
    assert len(out["contacts"]) >= 2, out
    json.dumps(out)  # a plain JSON-able record
    assert meshcat.HasPath("/disturbance/head")  # the replay draws the pushes
    html = save_replay(meshcat, stations[0].visualizer, tmp_path / "replay.html")
    assert html.stat().st_size > 100_000


def test_dropped_object_fails_before_the_test(cylinder_grasp, kinematics):
    """Fingers that never close: the object stays on the table; no force is applied to it."""
    scenario, result = cylinder_grasp
    limp = dataclasses.replace(result.grasp, hand_q_close=result.grasp.hand_q_open)
    out = execute_grasp(scenario, limp, kin=kinematics)
    assert not out["held"] and not out["stable_2cm"] and not out["stable_10cm"]
    assert out["failure"].startswith("not held after the lift"), out
    assert out["displacement_m"] == {} and "diverged" not in out
    assert abs(out["lifted_m"]) < 0.02


def test_object_pushed_out_ends_cleanly(cylinder_grasp, kinematics):
    """A push far beyond the grip (200 N/kg) takes the object out of the hand in the first
    direction; the trial ends there as a failure with finite numbers, not NaN."""
    scenario, result = cylinder_grasp
    out = execute_grasp(scenario, result.grasp, kin=kinematics, force_per_kg=200.0)
    assert out["held"] and not out["stable_2cm"] and not out["stable_10cm"]
    assert out["failure"] == "the object left the hand under the +x push (> 10 cm)", out
    assert list(out["displacement_m"]) == ["+x"] and "diverged" not in out
    assert np.isfinite(out["max_displacement_m"]) and out["max_displacement_m"] >= 0.10


def test_disturbance_source_sequence():
    """10·m along +x, −x, +y, −y, +z, −z (world), 2 s each from t_start; nothing before or after."""
    from pydrake.multibody.tree import BodyIndex

    system = DisturbanceSource(BodyIndex(3), np.array([0.0, 0.0, 0.05]), 2.5, 5.0, 2.0)
    context = system.CreateDefaultContext()
    port = system.get_output_port()
    forces = []
    for t in (0.0, 4.99, 5.5, 7.5, 9.5, 11.5, 13.5, 15.5, 17.01):
        context.SetTime(t)
        value = port.Eval(context)
        forces.append(value[0].F_Bq_W.translational() if value else None)
    assert forces[0] is None and forces[1] is None and forces[-1] is None
    for f, direction in zip(forces[2:8], DIRECTIONS.values()):
        np.testing.assert_allclose(f, 2.5 * np.array(direction, float))


@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.6, 1.0])
@pytest.mark.parametrize("name", ["bottle1", "milk", "rivella"])
def test_paper_objects_hold(name, mu, kinematics):
    scenario = apply_overrides(Scenario(), {"object.name": name, "plant.friction": mu})
    planner = make_planner(get_object(name), scenario=scenario, progress=False)
    result, _, _ = synthesize(planner, np.random.default_rng(1), arm_check=arm_checker(scenario, kinematics),
                              max_runs=40)
    assert result.success, result.reason
    assert execute_grasp(scenario, result.grasp, kin=kinematics)["stable_10cm"]


def test_cli_synthesize_prints_records():
    done = subprocess.run([sys.executable, "-m", "drake_grasp", "synthesize", "--object", "cylinder", "--trials", "1",
                           "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    record = json.loads(done.stdout.strip().splitlines()[0])
    for key in ("contacts", "normals", "joint_angles", "palm_pose", "Q", "R", "theta", "adaptability", "time_s",
                "success", "held", "stable", "passed", "collision_free"):
        assert key in record
    # not simulated: planning decides; held/stable say nothing was tested
    assert record["success"] and record["passed"] and record["collision_free"]
    assert record["held"] is None and record["stable"] is None
    assert "1/1 passed" in done.stderr


def test_record_keys_follow_the_simulation():
    """A planned grasp that is held but fails the six-direction test: success, not stable, not passed."""
    from types import SimpleNamespace

    from drake_grasp.experiments.synthesize import distinct_share, result_record

    grasp = SimpleNamespace(quality=0.1)
    result = SimpleNamespace(success=True, grasp=grasp, to_json=lambda: {"success": True, "reason": "ok"})
    held_not_stable = [{"mu": 0.6, "held": True, "stable_2cm": False}, {"mu": 1.0, "held": True, "stable_2cm": True}]
    rec = result_record(result, 1, 0.1, held_not_stable)
    assert rec["success"] and rec["held"] and rec["stable"] is False and rec["passed"] is False
    rec = result_record(result, 1, 0.1, [{"mu": 1.0, "held": True, "stable_2cm": True}])
    assert rec["passed"] and rec["stable"]
    a = np.zeros((3, 3))
    assert distinct_share([a, a + 0.005, a + [0.02, 0, 0]]) == pytest.approx(2 / 3)


def test_cli_criteria_planner_records_its_criteria():
    done = subprocess.run([sys.executable, "-m", "drake_grasp", "synthesize", "--object", "cylinder", "--planner",
                           "criteria", "--trials", "1", "--arm-ik", "drake", "--json"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode in (0, 1), done.stderr
    record = json.loads(done.stdout.strip().splitlines()[0])
    for key in ("eta_ftr", "eta_vtr", "GQ", "JTR", "vtr_Gh", "contacts", "passed"):
        assert key in record
    assert "Traceback" not in done.stderr
    bad = subprocess.run([sys.executable, "-m", "drake_grasp", "synthesize", "--object", "cylinder", "--planner",
                          "criteria", "--gamma", "1.5"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "gamma" in bad.stderr


def test_cli_unknown_object_exits_2():
    done = subprocess.run([sys.executable, "-m", "drake_grasp", "synthesize", "--object", "nope"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "valid" in done.stderr


def test_cli_mesh_without_flat_region_exits_1(tmp_path):
    import trimesh

    tiny = trimesh.creation.icosphere(subdivisions=3, radius=0.008)
    tiny.apply_translation([0, 0, 0.008])
    path = tmp_path / "tiny.obj"
    tiny.export(path)
    done = subprocess.run([sys.executable, "-m", "drake_grasp", "synthesize", "--mesh", str(path), "--mass", "0.01",
                           "--trials", "1"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 1, done.stderr
    assert "no fingertip-sized flat region" in done.stdout + done.stderr
    assert "Traceback" not in done.stderr


def test_finger_clearance_finds_crossed_fingers():
    """Index spread towards the middle finger and the middle towards the index: their
    proximal links overlap (a configuration the planner once returned); the open hand is clear."""
    from drake_grasp.synthesis.planning import FINGER_OVERLAP, finger_clearance

    crossed = np.array([-0.436, 1.165, 0.006, 0.051, 0.47, 1.055, 0.24, -0.124, 0, 0, 0, 0, 1.395, 0.057, 0.06, 0.071])
    depth, pair = finger_clearance().overlap(crossed)
    assert depth > 10 * FINGER_OVERLAP
    assert set(pair.split("-")) <= {f"link_{i}" for i in range(8)}  # index (0-3) against middle (4-7)
    assert finger_clearance().overlap(np.zeros(16)) == (0.0, "")


@pytest.mark.parametrize("bad", [{"squeeze": 0.0}, {"squeeze": float("nan")}, {"force_per_kg": -1.0}])
def test_execute_grasp_refuses_bad_settings(cylinder_grasp, kinematics, bad):
    from drake_grasp.errors import InvalidInputError

    scenario, result = cylinder_grasp
    with pytest.raises(InvalidInputError, match=next(iter(bad))):
        execute_grasp(scenario, result.grasp, kin=kinematics, **bad)


def test_arm_map_check_gives_grasps_the_drake_ik_reaches(kinematics):
    """The CLI's default arm check: the arm map screens inside Alg. 1, the numpy IK solves the
    arm, and Drake's IK (an independent solver) reaches the same palm pose."""
    from pydrake.math import RigidTransform, RotationMatrix

    from drake_grasp.synthesis.planning import attach_arm_map, object_pose
    from drake_grasp.synthesis.arm_reach import NOMINAL_ARM

    scenario = apply_overrides(Scenario(), {"object.name": "bottle1"})
    planner = make_planner(get_object("bottle1"), scenario=scenario, progress=False)
    check = attach_arm_map(planner, scenario, kinematics, seed=0)
    assert planner.arm_reach is not None
    R_WO, p_WO = object_pose(scenario)
    rng = np.random.default_rng(3)
    for _ in range(3):
        result, _, _ = synthesize(planner, rng, arm_check=check, max_runs=10)
        assert result.success, result.reason
        cand = result.grasp
        X_WH = RigidTransform(RotationMatrix(R_WO @ cand.R_OH), R_WO @ cand.p_OH + p_WO)
        kinematics.palm_ik(X_WH, NOMINAL_ARM, cand.hand_q_open, restarts=4)  # raises if unreachable

"""A synthesised HFTS grasp on the cylinder holds in simulation; the CLI prints its records."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_grasp.objects import get_object
from drake_grasp.station import Scenario
from drake_grasp.station.scenario import apply_overrides
from drake_grasp.tasks.synthesize import arm_checker, execute_grasp, make_planner, synthesize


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


def test_cylinder_grasp_holds_six_directions(cylinder_grasp, kinematics):
    scenario, result = cylinder_grasp
    out = execute_grasp(scenario, result.grasp, kin=kinematics)
    assert out["held"], out
    assert out["max_displacement_m"] < 0.02, out
    assert set(out["displacement_m"]) == {"+x", "-x", "+y", "-y", "+z", "-z"}
    assert not [k for k in out if k.startswith("_")]  # a plain JSON-able record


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
                "stable", "collision_free"):
        assert key in record
    assert record["stable"] and record["collision_free"]
    assert "trials gave a stable" in done.stderr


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
    assert "no fingertip-sized flat region" in done.stdout
    assert "Traceback" not in done.stderr

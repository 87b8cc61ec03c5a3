"""The reach diagram end to end, and the scene loader's checks."""

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.reach.scene import ReachScene, SceneObject, load_scene


@pytest.fixture(scope="module")
def default_reach():
    from drake_grasp.experiments.reach import run_reach

    return run_reach(load_scene(), seed=0, out_dir=None, replay=False, duration=3.0)


def test_reach_arrives_among_obstacles_without_contact(default_reach):
    r = default_reach
    assert r.arrived and not r.touched and r.success
    assert r.final_position_error_m < 0.01 and r.final_angle_error_rad < 0.05
    assert len(r.min_clearance_m) == 3
    assert all(0.0 < c < 0.5 for c in r.min_clearance_m.values())
    assert 0.0 < r.min_clearance_target_m
    assert r.sim_time_s < 3.0 and r.diff_ik_failures == 0


def test_reach_records_a_classification_history(default_reach):
    h = default_reach.classification_history
    assert len(h) >= 2 and h[0]["t"] == 0.0
    for record in h:
        assert [o["object"] for o in record["objects"]] == ["jug", "milk", "spray", "box"]
        assert all(o["entropy"] >= 0 for o in record["objects"] if "entropy" in o)
    # The hand approaches the target, so later views of it are closer.
    assert h[-1]["objects"][0]["distance_m"] < h[0]["objects"][0]["distance_m"]
    assert default_reach.field_rebuilds >= 2  # new evidence changed the field on line


@pytest.fixture(scope="module")
def cluttered():
    from drake_grasp.reach.scene import SCENE_DIR
    from drake_grasp.experiments.reach import run_reach

    scene = load_scene(SCENE_DIR / "cluttered.yaml")
    free = run_reach(scene, seed=0, out_dir=None, duration=3.0)
    scene.arm_clearance.enabled = False
    unguarded = run_reach(scene, seed=0, out_dir=None, duration=3.0)
    return free, unguarded


def test_cluttered_reach_bends_around_the_box_without_contact(cluttered):
    r, _ = cluttered
    assert r.success and r.diff_ik_failures == 0
    # The straight line start -> pre-grasp runs through the box; the measured path
    # leaves it by 8 cm (measured 0.080 m) and is ~25 % longer.
    assert r.path_deviation_m > 0.06
    assert r.path_length_m > 1.15 * r.straight_distance_m
    # The dampers (safety distance 15 mm) hold the arm off the box and the wrist off the bottle.
    assert r.min_clearance_m["0:box"] > 0.01 and r.min_clearance_m["1:bottle1"] > 0.01
    assert r.diff_ik_constrained_ticks > 0


def test_without_the_collision_dampers_the_arm_touches_the_box(cluttered):
    _, r = cluttered
    assert r.touched and r.min_clearance_m["0:box"] < 0.0


def write(tmp_path, text):
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    return path


def test_unknown_object_in_scene(tmp_path):
    path = write(tmp_path, "target: {name: teapot, position: [0.6, 0.0, 0.0]}\n")
    with pytest.raises(UnknownNameError, match="teapot.*valid:.*jug"):
        load_scene(path)


def test_target_inside_an_obstacle():
    scene = ReachScene()
    scene.obstacles[0] = SceneObject("milk", [0.64, 0.02, 0.0])
    with pytest.raises(InvalidInputError, match="target is inside an obstacle"):
        scene.validate()


def test_bad_yaml_and_counts(tmp_path):
    with pytest.raises(InvalidInputError, match="does not fit the ReachScene schema"):
        load_scene(write(tmp_path, "target: {name: jug, colour: red}\n"))
    with pytest.raises(InvalidInputError, match="2 to 4 obstacles"):
        load_scene(write(tmp_path, "obstacles: [{name: milk, position: [0.5, 0.3, 0.0]}]\n"))
    with pytest.raises(InvalidInputError, match="does not exist"):
        load_scene(tmp_path / "missing.yaml")


def test_cli_exit_code_2_on_bad_scene(tmp_path, capsys):
    from drake_grasp.cli import main

    path = write(tmp_path, "target: {name: teapot, position: [0.6, 0.0, 0.0]}\n")
    assert main(["reach", "--scene", str(path), "--json"]) == 2
    assert "unknown object 'teapot'" in capsys.readouterr().err


def test_extra_objects_are_welded_with_collision_geometry():
    from drake_grasp.reach.scene import make_reach_station

    station = make_reach_station(scene=ReachScene())
    assert [b.name() for b in station.extra_bodies] == ["milk", "spray", "box"]
    plant = station.plant
    for body in station.extra_bodies:
        assert not body.is_floating_base_body() and plant.GetCollisionGeometriesForBody(body)
    context = plant.CreateDefaultContext()
    p = plant.EvalBodyPoseInWorld(context, station.extra_bodies[0]).translation()
    assert np.allclose(p, [0.72, 0.22, 0.0])

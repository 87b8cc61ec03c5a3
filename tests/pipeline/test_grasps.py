"""The grasp choices planned before the simulation: poses, preshape, contacts."""

from pathlib import Path

import numpy as np
import pytest

from drake_grasp.adaptation.grasp import HAND_CLOSED, HAND_PRESHAPE
from drake_grasp.enclose.allegro_kinematics import allegro_finger
from drake_grasp.errors import UnknownNameError
from drake_grasp.pipeline import PipelineScenario, choose_grasp, load_pipeline_scenario


@pytest.fixture(scope="module")
def station_and_kin():
    from drake_grasp.reach.scene import make_reach_station
    from drake_grasp.station.kinematics import RobotKinematics

    scenario = load_pipeline_scenario(object_name="bottle1")
    station = make_reach_station(scene=scenario.scene)
    return scenario, station, RobotKinematics(station.scenario.models)


def _check_poses(g, scenario, standoff=None):
    R = g.X_grasp.rotation().matrix()
    standoff = scenario.scene.standoff if standoff is None else standoff
    assert np.allclose(g.X_pre.rotation().matrix(), R) and np.allclose(g.X_lift.rotation().matrix(), R)
    assert np.allclose(g.X_grasp.translation() - g.X_pre.translation(), standoff * R[:, 0])
    assert np.allclose(g.X_lift.translation() - g.X_grasp.translation(), [0, 0, scenario.lift_height])


def test_fingertip_choice(station_and_kin):
    scenario, station, kin = station_and_kin
    g = choose_grasp(scenario, station, kin)
    assert g.kind == "fingertip"
    _check_poses(g, scenario)
    assert np.allclose(g.q_open, HAND_PRESHAPE) and np.allclose(g.q_closed, HAND_CLOSED)
    assert set(g.timed) == {"thumb"} and np.allclose(g.q_nominal, scenario.scene.iiwa_q0)
    assert g.record["planned_obstacle_clearance_m"] > 0.05  # the default scene's obstacles are far


def test_unknown_grasp_is_refused():
    with pytest.raises(UnknownNameError, match="fingertip"):
        PipelineScenario(grasp="magic").validate()


@pytest.mark.slow  # HFTS planner set-up (fingertip space, hierarchy, arm map): ~15 s
def test_hfts_choice(station_and_kin):
    import dataclasses

    scenario, station, kin = station_and_kin
    scenario = dataclasses.replace(scenario, grasp="hfts")
    g = choose_grasp(scenario, station, kin)
    assert g.kind == "hfts" and g.record["candidates"] >= 1
    assert g.record["standoff_m"] in (0.12, 0.1, 0.08)  # 12 cm, shortened when an obstacle blocks the pre-grasp
    _check_poses(g, scenario, g.record["standoff_m"])
    assert set(g.timed) == {"middle", "thumb"}
    # the master contact is the index tip past its contact configuration, toward the close
    tip = allegro_finger("index").point(g.q_closed[0:4])
    assert np.linalg.norm(g.master_contact - tip) < np.linalg.norm(allegro_finger("index").point(g.q_open[0:4]) - tip)
    kin.palm_ik(g.X_pre, g.q_nominal, g.q_open)  # reachable from its nominal configuration



def test_fingertip_choice_turns_away_from_a_blocking_obstacle():
    from drake_grasp.reach.clearance import ArmClearance, obstacles_from_station
    from drake_grasp.reach.scene import make_reach_station
    from drake_grasp.station.kinematics import RobotKinematics

    scenario = load_pipeline_scenario(scene=Path(__file__).resolve().parents[2] / "drake_grasp/reach/scenes/cluttered.yaml", object_name="bottle1")
    station = make_reach_station(scene=scenario.scene)
    kin = RobotKinematics(station.scenario.models)
    g = choose_grasp(scenario, station, kin)
    # unturned, every IK solution at the grasp pose puts iiwa_link_6 ~5 cm into the bottle obstacle
    assert g.record["unturned_obstacle_clearance_m"] < 0
    assert g.record["turn_deg"] != 0 and g.record["standoff_m"] <= scenario.scene.standoff
    R = g.X_grasp.rotation().matrix()
    assert np.allclose(g.X_grasp.translation() - g.X_pre.translation(), g.record["standoff_m"] * R[:, 0])
    assert np.isclose(R[2, 0], 0.0, atol=1e-9)  # still a horizontal approach (turned about the vertical)
    clearance = ArmClearance(obstacles_from_station(station), g.q_open, model_set=station.scenario.models,
                             influence_distance=0.2)
    kin.palm_ik(g.X_grasp, g.q_nominal, g.q_open)  # q_nominal is an IK solution of the grasp pose ...
    assert clearance.distances(g.q_nominal).min() >= scenario.scene.arm_clearance.safety_distance  # ... and clear
    assert g.record["planned_obstacle_clearance_m"] >= scenario.scene.arm_clearance.safety_distance

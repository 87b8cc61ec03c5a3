"""The pipeline's ``criteria`` grasp source: choose_grasp plans with the criteria planner on the arm."""

import dataclasses

import numpy as np
import pytest

from drake_grasp.pipeline import PipelineScenario, choose_grasp, load_pipeline_scenario
from drake_grasp.synthesis.hfts_planner import SynthesisResult
from drake_grasp.synthesis.realise import GraspCandidate


@pytest.fixture(scope="module")
def station_and_kin():
    from drake_grasp.reach.scene import make_reach_station
    from drake_grasp.station.kinematics import RobotKinematics

    scenario = dataclasses.replace(load_pipeline_scenario(object_name="bottle1"), grasp="criteria")
    station = make_reach_station(scene=scenario.scene)
    return scenario, station, RobotKinematics(station.scenario.models)


def test_criteria_is_a_grasp_source():
    PipelineScenario(grasp="criteria").validate()


def _candidate(theta: float, yaw: float) -> GraspCandidate:
    c, s = np.cos(yaw), np.sin(yaw)
    q = np.zeros(16)
    return GraspCandidate(contacts=np.eye(3) * 0.03, normals=np.eye(3), hand_q=q, hand_q_open=q, hand_q_close=q + 0.1,
                          R_OH=np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), p_OH=np.array([0.0, 0.0, 0.1]),
                          quality=0.01, residual=0.0, theta=theta, adaptability=0.0, position_error=0.0, pad_angle=0.0)


def test_choose_grasp_uses_the_criteria_planner(station_and_kin, monkeypatch):
    """The criteria branch (with a stand-in planner): its grasps are the candidates, HFTS is not built."""
    import drake_grasp.pipeline.grasps as grasps
    import drake_grasp.synthesis.criteria_setup as setup
    import drake_grasp.synthesis.planning as planning

    scenario, station, kin = station_and_kin
    made = []

    class Planner:
        failure = None

    def fake_planner(grasp_object, station_scenario, kin_, *, seed):
        made.append((grasp_object.name, seed))
        return Planner(), None

    thetas = iter(np.linspace(0.9, 0.2, 20))

    def fake_plan(planner, rng, *, arm_check, max_runs):
        g = _candidate(float(next(thetas)), float(rng.uniform(-1, 1)))
        return SynthesisResult(True, "ok", g, 0.01, 1, 1, g.theta, True), 1, 0.01

    def no_hfts(*a, **k):
        raise AssertionError("the criteria source must not build the HFTS planner")

    def first(scenario_, station_, kin_, batch, X_WO, seed, unreachable, blocked):
        from pydrake.math import RigidTransform

        turn, _, g = batch[0]
        return turn, g, RigidTransform([0, 0, -0.12]), RigidTransform(), RigidTransform([0, 0, 0.1]), g.hand_q_open, \
            np.zeros(7), 0.12

    monkeypatch.setattr(setup, "arm_criteria_planner", fake_planner)
    monkeypatch.setattr(setup, "plan_until_found", fake_plan)
    monkeypatch.setattr(planning, "make_planner", no_hfts)
    monkeypatch.setattr(grasps, "_first_executable", first)  # the stand-in grasps need not be executable
    g = choose_grasp(scenario, station, kin, seed=3)
    assert made == [("bottle1", 3)] and g.kind == "criteria"
    assert g.record["candidates"] == 8 and g.record["eta_g"] == pytest.approx(0.9)
    assert np.allclose(g.q_closed, 0.1) and set(g.timed) == {"middle", "thumb"}


@pytest.mark.slow  # criteria planner + arm map set-up and up to 8 plans on the arm: ~30 s
def test_criteria_choice_is_executable(station_and_kin):
    scenario, station, kin = station_and_kin
    g = choose_grasp(scenario, station, kin)
    assert g.kind == "criteria" and g.record["candidates"] >= 1 and g.record["eta_g"] > 0
    R = g.X_grasp.rotation().matrix()
    assert np.allclose(g.X_grasp.translation() - g.X_pre.translation(), g.record["standoff_m"] * R[:, 0])
    assert set(g.timed) == {"middle", "thumb"}
    kin.palm_ik(g.X_pre, g.q_nominal, g.q_open)  # reachable from its nominal configuration

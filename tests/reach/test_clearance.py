"""ArmClearance (signed distances, damper rows) and the diff IK's QP, in isolation."""

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach.clearance import ArmClearance, obstacles_from_station
from drake_grasp.reach.diff_ik import CONSTRAINED, SOLVED, solve_arm_velocity
from drake_grasp.reach.scene import load_scene, make_reach_station
from drake_grasp.experiments.station_check import PRESHAPE

Q = np.array([0.579, 1.01, 0.038, -1.945, -0.978, 1.706, -1.714])  # cluttered.yaml's start


@pytest.fixture(scope="module")
def station():
    return make_reach_station(scene=load_scene())


@pytest.fixture(scope="module")
def wide(station):
    return ArmClearance(obstacles_from_station(station), PRESHAPE, influence_distance=0.5)


def test_distances_match_the_station_query(station, wide):
    # Same shapes, same robot: the robot-only copy sees the station's clearances.
    from drake_grasp.reach.monitor import ClearanceMonitor

    context = station.diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=Q, hand_q=PRESHAPE)
    monitor = ClearanceMonitor(station.plant, [station.robot.iiwa, station.robot.allegro], station.extra_bodies, 0.5)
    mc = monitor.CreateDefaultContext()
    monitor.get_input_port().FixValue(mc, station.diagram.GetOutputPort("query_object").Eval(context))
    assert np.allclose(monitor.get_output_port().Eval(mc), wide.distances(Q), atol=1e-6)


def test_damper_rows_are_distance_gradients(wide):
    rows = wide.rows(Q)
    i = int(np.argmin(rows.distance))
    k = rows.obstacle[i]
    h = 1e-5  # GJK distances are accurate to ~1e-9 m: a central difference to ~1e-4
    fd = [(wide.distances(Q + h * e)[k] - wide.distances(Q - h * e)[k]) / (2 * h) for e in np.eye(7)]
    assert np.allclose(rows.A[i], fd, atol=1e-3)
    assert rows.b[i] == pytest.approx(-wide.gain * (rows.distance[i] - wide.safety[k]) / wide.period)


def test_only_pairs_within_the_influence_distance(station, wide):
    d_all = wide.distances(Q)
    d_i = float(np.median(d_all)) + 1e-3  # some obstacles inside, some outside
    near = ArmClearance(obstacles_from_station(station), PRESHAPE, influence_distance=d_i, safety_distance=0.01)
    rows = near.rows(Q)
    assert len(rows.b) > 0 and np.all(rows.distance < d_i)
    assert set(rows.obstacle.tolist()) == set(np.flatnonzero(d_all < d_i).tolist())
    assert np.allclose(rows.min_distance, np.minimum(d_all, d_i), atol=1e-9)


def test_qp_respects_a_damper_and_keeps_the_rest_of_the_motion():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 7))
    V = np.r_[0.0, 0.0, 0.0, 0.1, 0.0, -0.1]
    kw = dict(dt=0.01, q_limits=(-3 * np.ones(7), 3 * np.ones(7)), v_max=1.0, a_max=100.0, q_nominal=np.zeros(7))
    free = solve_arm_velocity(J, V, np.zeros(7), np.zeros(7), **kw)
    assert free.status == SOLVED and np.allclose(J @ free.v, V, atol=1e-3)
    # A damper forbidding any motion along -z of the palm: the x motion survives.
    A, b = J[5:6], np.zeros(1)  # palm z velocity >= 0
    held = solve_arm_velocity(J, V, np.zeros(7), np.zeros(7), A=A, b=b, **kw)
    assert (A @ held.v)[0] >= -1e-6 and held.active_dampers == 1
    assert (J @ held.v)[3] == pytest.approx(0.1, abs=5e-3)


def test_qp_never_infeasible_when_braking():
    # The old QP's failure: a large previous velocity and a palm asked to stop at once.
    J = np.random.default_rng(1).normal(size=(6, 7))
    v_prev = np.full(7, 0.5)
    kw = dict(dt=0.01, q_limits=(-3 * np.ones(7), 3 * np.ones(7)), v_max=1.0, a_max=10.0, q_nominal=np.zeros(7))
    sol = solve_arm_velocity(J, np.zeros(6), np.zeros(7), v_prev, **kw)
    assert sol.status in (SOLVED, CONSTRAINED)
    assert np.all(np.abs(sol.v - v_prev) <= 10.0 * 0.01 + 1e-9)


def test_bad_clearance_settings(station):
    obstacles = obstacles_from_station(station)
    with pytest.raises(InvalidInputError, match="safety_distance < influence_distance"):
        ArmClearance(obstacles, PRESHAPE, influence_distance=0.01, safety_distance=0.02)
    with pytest.raises(InvalidInputError, match="at least one obstacle"):
        ArmClearance([], PRESHAPE)

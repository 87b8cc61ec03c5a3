"""The joint-space turn: the move's profile, the path checks and planner, the sequencer's
``turn`` phase, the diff IK playing the move and the palm command holding the orientation."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from drake_grasp.pipeline import PalmCommand, PhaseSequencer, PipelineTiming, SequencerConfig
from drake_grasp.pipeline.sequencer import PHASES, REACH, TURN
from drake_grasp.pipeline.turn import (
    JointMove, move_duration, path_margin, plan_joint_move, rrt_connect, scene_margin_fn, shortcut,
)

Q0 = np.array([0.485, 0.747, -0.04, -1.702, -0.847, 2.055, -2.089])  # the default scene's start
V_MAX = np.array([1.2, 1.2, 1.4, 1.0, 1.8, 1.9, 1.9])


def test_move_respects_velocity_and_acceleration_limits_and_rests_at_waypoints():
    q1, q2 = Q0 + [0.5, -0.3, 0, 0.2, 1.5, 0, 3.0], Q0 + [0.4, 0, 0.1, 0, 1.0, 0.2, 3.2]
    durations = np.array([move_duration(Q0, q1, V_MAX, 10.0), move_duration(q1, q2, V_MAX, 10.0)])
    move = JointMove(np.array([Q0, q1, q2]), durations, 0.0, 0.0, "")
    t = np.linspace(0, move.duration, 2001)
    q, v = map(np.array, zip(*(move.sample(x) for x in t)))
    assert np.allclose(q[0], Q0) and np.allclose(q[-1], q2) and np.allclose(move.sample(1e3)[0], q2)
    assert np.all(np.abs(v) <= V_MAX * (1 + 1e-6))
    assert np.max(np.abs(v).max(0) / V_MAX) == pytest.approx(1.0, abs=1e-3)  # the limiting joint reaches it
    a = np.diff(v, axis=0) / np.diff(t)[:, None]
    assert np.all(np.abs(a) <= 10.0 * 1.01)
    assert np.allclose(move.sample(durations[0])[1], 0.0, atol=1e-9)  # at rest at the via configuration
    assert np.allclose(q[1:] - q[:-1], v[:-1] * np.diff(t)[:, None], atol=2e-3)  # v is q's derivative


def _ball(centre, radius):
    return lambda q: float(np.linalg.norm(np.asarray(q) - centre) - radius)


def test_path_margin_finds_a_ball_on_the_straight_path():
    goal = Q0 + 2.0
    assert path_margin(_ball((Q0 + goal) / 2, 0.5), Q0, goal) == pytest.approx(-0.5, abs=0.05)
    assert path_margin(_ball(Q0 + 5.0, 0.5), Q0, goal) > 0


def test_rrt_connect_goes_around_and_shortcut_keeps_the_path_clear():
    goal = Q0 + 2.0
    margin = _ball((Q0 + goal) / 2, 1.0)
    lo, hi = Q0 - 3, goal + 3
    path = rrt_connect(margin, Q0, goal, lo, hi, np.random.default_rng(0))
    assert path is not None and np.allclose(path[0], Q0) and np.allclose(path[-1], goal)
    short = shortcut(margin, path, np.random.default_rng(0))
    assert 3 <= len(short) <= len(path)
    assert all(path_margin(margin, a, b) >= 0 for a, b in zip(short[:-1], short[1:]))
    again = rrt_connect(margin, Q0, goal, lo, hi, np.random.default_rng(0))
    assert len(again) == len(path) and all(np.array_equal(a, b) for a, b in zip(path, again))  # same seed
    assert rrt_connect(lambda q: -1.0, Q0, goal, lo, hi, np.random.default_rng(0), iterations=20) is None


@pytest.fixture(scope="module")
def default_station():
    from drake_grasp.adaptation.grasp import HAND_PRESHAPE
    from drake_grasp.pipeline import load_pipeline_scenario
    from drake_grasp.reach.scene import make_reach_station
    from drake_grasp.station.kinematics import RobotKinematics

    scenario = load_pipeline_scenario(object_name="bottle1")
    station = make_reach_station(scene=scenario.scene)
    kin = RobotKinematics(station.scenario.models)
    return scenario, station, kin, kin.clamp_hand(HAND_PRESHAPE)


def test_plan_joint_move_reaches_a_turned_palm_pose_clear_of_the_scene(default_station):
    scenario, station, kin, hand_q = default_station
    # a palm pose turned ~170 deg from the start, above the table in front of the arm (the
    # goal of bottle1's HFTS pre-grasp, seed 0)
    q_goal = np.array([-0.375, 1.283, 0.0, -2.025, 1.555, 1.819, 1.427])
    X_goal = kin.palm_pose(q_goal, hand_q)
    margin = scene_margin_fn(scenario.scene, station, hand_q, extra=0.005)
    assert margin(Q0) > 0.05
    move = plan_joint_move(kin, margin, Q0, X_goal, hand_q, v_max=V_MAX, a_max=10.0, seed=0)
    assert move is not None and move.turn_deg > 150
    assert np.allclose(move.q_start, Q0)
    X = kin.palm_pose(move.q_goal, hand_q)
    assert np.linalg.norm(X.translation() - X_goal.translation()) < 2e-3
    assert X.rotation().InvertAndCompose(X_goal.rotation()).ToAngleAxis().angle() < 0.02
    assert move.min_margin >= 0 and "joint-space move" in move.reason
    wp = move.waypoints
    assert all(path_margin(margin, a, b) >= 0 for a, b in zip(wp[:-1], wp[1:]))


def test_table_is_in_the_margin(default_station):
    scenario, station, kin, hand_q = default_station
    margin = scene_margin_fn(scenario.scene, station, hand_q)
    low = kin.palm_ik(RigidTransform(kin.palm_pose(Q0, hand_q).rotation(), [0.45, 0.1, 0.0]), Q0, hand_q)
    assert margin(low) < 0 < margin(Q0)  # the palm at the table top is inside the table's 1 cm


def test_sequencer_starts_in_turn_with_the_reason_and_hands_over_to_the_reach():
    X_pre = RigidTransform(RotationMatrix.MakeZRotation(0.3), [0.5, 0.0, 0.2])
    cfg = SequencerConfig(timing=PipelineTiming(reach_timeout=0.5), turn_duration=1.0, turn_reason="palm turn 170 deg")
    seq = PhaseSequencer(X_pre, [0.1, 0.0, 0.1], cfg)
    ctx = seq.CreateDefaultContext()
    seq.GetInputPort("supervisor_phase").FixValue(ctx, np.zeros(3))
    seq.GetInputPort("object_state").FixValue(ctx, np.r_[1.0, np.zeros(5), 0.0001, np.zeros(6)])
    seq.GetInputPort("palm_pose_measured").FixValue(ctx, RigidTransform([0.5, 0.3, 0.2]))
    sim = Simulator(seq, ctx)
    sim.AdvanceTo(0.9)
    assert seq.GetOutputPort("phase").Eval(ctx)[0] == TURN  # no timeout during the move
    log = seq.GetOutputPort("phase_log").Eval(ctx)
    assert log == [(0.0, "reach", "turn", "palm turn 170 deg")]
    sim.AdvanceTo(1.2)
    assert seq.GetOutputPort("phase").Eval(ctx)[0] == REACH
    sim.AdvanceTo(1.55)  # the reach's timeout counts from its own start (1.1 s)
    assert seq.GetOutputPort("phase").Eval(ctx)[0] == REACH
    sim.AdvanceTo(1.7)
    assert PHASES[int(seq.GetOutputPort("phase").Eval(ctx)[0])] == "failed"


def test_diff_ik_plays_the_move_during_the_turn(default_station):
    from drake_grasp.pipeline.commands import PhaseWindow
    from drake_grasp.reach.diff_ik import PalmDiffIK

    _, _, kin, hand_q = default_station
    q1 = Q0 + [0.3, 0.0, 0.0, 0.2, 0.5, 0.0, 1.0]
    move = JointMove(np.array([Q0, q1]), np.array([move_duration(Q0, q1, V_MAX, 10.0)]), 0.0, 0.0, "")
    ik = PalmDiffIK(kin, hand_q, q1, joint_move=move)  # null space at the goal, as the builder sets it
    window = PhaseWindow(TURN)
    w_ctx = window.CreateDefaultContext()

    def set_phase(phase):
        window.get_input_port().FixValue(w_ctx, phase)
        ik.GetInputPort("joint_move").FixValue(ctx, window.get_output_port().Eval(w_ctx))

    ctx = ik.CreateDefaultContext()
    ik.GetInputPort("palm_pose_desired").FixValue(ctx, kin.palm_pose(Q0, hand_q))
    ik.GetInputPort("palm_velocity_desired").FixValue(ctx, np.zeros(6))
    ik.GetInputPort("iiwa_state_measured").FixValue(ctx, np.r_[Q0, np.zeros(7)])
    set_phase([TURN, 0.0, np.inf, np.inf])
    sim = Simulator(ik, ctx)
    sim.AdvanceTo(0.5 * move.duration)
    x = ik.GetOutputPort("iiwa_state_desired").Eval(ctx)
    q, v = move.sample(0.5 * move.duration)
    assert np.allclose(x[:7], q, atol=0.02) and np.allclose(x[7:], v, atol=0.05)
    sim.AdvanceTo(move.duration + 0.05)
    assert np.allclose(ik.GetOutputPort("iiwa_state_desired").Eval(ctx)[:7], q1, atol=1e-6)
    # in the reach it is the diff IK again: it holds the palm where it is (target = current pose)
    ik.GetInputPort("palm_pose_desired").FixValue(ctx, kin.palm_pose(q1, hand_q))
    set_phase([REACH, move.duration, np.inf, np.inf])
    sim.AdvanceTo(move.duration + 0.3)
    assert np.allclose(ik.GetOutputPort("iiwa_state_desired").Eval(ctx)[:7], q1, atol=1e-3)


def test_palm_command_holds_the_pregrasp_orientation_after_a_turn():
    R = RotationMatrix.MakeZRotation(0.2)
    X_pre, X_grasp, X_lift = (RigidTransform(R, p) for p in ([0.4, 0, 0.1], [0.5, 0, 0.1], [0.5, 0, 0.2]))
    p_HC = np.array([0.03, 0.0, 0.10])
    cmd = PalmCommand(X_pre, X_grasp, X_lift, approach=1.0, lift=1.0, hold_orientation=True, p_HC=p_HC)
    ctx = cmd.CreateDefaultContext()
    field = RigidTransform(RotationMatrix.MakeXRotation(1.0), [0.3, 0.1, 0.3])  # the field's slerped orientation
    V = np.r_[0.5, 0.0, 0.0, 0.1, 0.0, 0.0]
    cmd.GetInputPort("reach_pose_desired").FixValue(ctx, field)
    cmd.GetInputPort("reach_velocity_desired").FixValue(ctx, V)
    cmd.GetInputPort("phase").FixValue(ctx, [REACH, 2.0, np.inf, np.inf])
    X = cmd.GetOutputPort("palm_pose_desired").Eval(ctx)
    assert np.allclose(X.rotation().matrix(), R.matrix())
    assert np.allclose(X.multiply(p_HC), field.multiply(p_HC))  # the field's palm point, kept
    r = field.rotation().multiply(p_HC)
    assert np.allclose(cmd.GetOutputPort("palm_velocity_desired").Eval(ctx), np.r_[0, 0, 0, V[3:] + np.cross(V[:3], r)])
    cmd.GetInputPort("phase").FixValue(ctx, [TURN, 0.0, np.inf, np.inf])  # during the turn: passed through
    assert np.allclose(cmd.GetOutputPort("palm_pose_desired").Eval(ctx).GetAsMatrix4(), field.GetAsMatrix4())

"""The pipeline's other parts in isolation: palm and hand commands, the grip's close,
the fingertip contacts and the enclose plan, the scenario's checks and the CLI's errors."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from drake_grasp.adaptation.grasp import HAND_CLOSED, HAND_PRESHAPE, fingertip_grasp_frame
from drake_grasp.adaptation.supervisor import CLOSE, HOLD, SupervisorConfig, SupervisorState
from drake_grasp.cli import main
from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.pipeline import (
    HandCommandSelector, PalmCommand, PipelineScenario, close_step, fingertip_contacts, load_pipeline_scenario,
    palm_command,
)
from drake_grasp.pipeline.sequencer import APPROACH, ENCLOSE, GRIP, HOLD as P_HOLD, LIFT, REACH

R = RotationMatrix.MakeZRotation(0.2)
X_PRE, X_GRASP, X_LIFT = (RigidTransform(R, p) for p in ([0.4, 0, 0.1], [0.5, 0, 0.1], [0.5, 0, 0.2]))


def test_palm_command_approach_and_lift_are_minimum_jerk():
    kw = dict(p_pre=X_PRE.translation(), p_grasp=X_GRASP.translation(), p_lift=X_LIFT.translation(),
              approach=1.0, lift=2.0)
    p, v = palm_command(APPROACH, 3.0, 3.0, **kw)
    assert np.allclose(p, X_PRE.translation()) and np.allclose(v, 0)
    p, v = palm_command(APPROACH, 3.5, 3.0, **kw)
    assert np.allclose(p, [0.45, 0, 0.1]) and v[0] == pytest.approx(0.1 * 1.875)  # peak speed 15/8 x mean
    p, _ = palm_command(ENCLOSE, 9.0, 5.0, **kw)
    assert np.allclose(p, X_GRASP.translation())
    p, v = palm_command(LIFT, 11.0, 10.0, **kw)
    assert np.allclose(p, [0.5, 0, 0.15]) and v[2] > 0
    p, v = palm_command(P_HOLD, 20.0, 12.0, **kw)
    assert np.allclose(p, X_LIFT.translation()) and np.allclose(v, 0)


def test_palm_command_system_passes_the_reach_through_then_frees_the_target():
    sys_ = PalmCommand(X_PRE, X_GRASP, X_LIFT, approach=1.0, lift=1.0, n_clearance=3, target_index=2)
    ctx = sys_.CreateDefaultContext()
    reach_pose = RigidTransform([0.1, 0.2, 0.3])
    sys_.GetInputPort("reach_pose_desired").FixValue(ctx, reach_pose)
    sys_.GetInputPort("reach_velocity_desired").FixValue(ctx, np.arange(6.0))
    sys_.GetInputPort("phase").FixValue(ctx, [REACH, 0, np.inf, np.inf])
    assert np.allclose(sys_.GetOutputPort("palm_pose_desired").Eval(ctx).translation(), [0.1, 0.2, 0.3])
    assert np.allclose(sys_.GetOutputPort("palm_velocity_desired").Eval(ctx), np.arange(6.0))
    assert np.allclose(sys_.GetOutputPort("clearance_active").Eval(ctx), [1, 1, 1])
    sys_.GetInputPort("phase").FixValue(ctx, [GRIP, 0, np.inf, np.inf])
    X = sys_.GetOutputPort("palm_pose_desired").Eval(ctx)
    assert np.allclose(X.GetAsMatrix4(), X_GRASP.GetAsMatrix4())
    assert np.allclose(sys_.GetOutputPort("clearance_active").Eval(ctx), [1, 1, 0])


def test_hand_selector_by_phase():
    sel = HandCommandSelector(HAND_PRESHAPE)
    ctx = sel.CreateDefaultContext()
    sel.GetInputPort("enclose_state_desired").FixValue(ctx, np.full(32, 1.0))
    sel.GetInputPort("supervisor_state_desired").FixValue(ctx, np.full(32, 2.0))
    out = {}
    for phase in (REACH, APPROACH, ENCLOSE, GRIP, P_HOLD):
        sel.GetInputPort("phase").FixValue(ctx, [phase, 0, 0, 0])
        out[phase] = sel.get_output_port().Eval(ctx).copy()
    assert np.allclose(out[REACH][:16], HAND_PRESHAPE) and np.allclose(out[APPROACH][:16], HAND_PRESHAPE)
    assert np.all(out[ENCLOSE] == 1.0) and np.all(out[GRIP] == 2.0) and np.all(out[P_HOLD] == 2.0)


def _close(s, t, q_from, tip_force, t0=1.0):
    return close_step(s, SupervisorConfig(), t, t0=t0, q_from=q_from, hand_q=q_from, tip_force=np.asarray(tip_force),
                      rest_length=np.full(3, 0.04), fingertips=np.r_[[0.1, 0, 0.05], [0.1, 0.04, 0.15], [0.1, 0, 0.15]])


def test_close_starts_from_the_enclosed_hand_not_the_preshape():
    q_from = HAND_PRESHAPE + 0.5 * (HAND_CLOSED - HAND_PRESHAPE)
    s = _close(SupervisorState(), 1.0, q_from, [0.0, 0.0, 0.0])
    assert s.phase == CLOSE
    assert np.allclose(s.q_target, q_from)  # no snap back to HAND_PRESHAPE
    s = _close(s, 1.4, q_from, [0.0, 1.0, 0.0])  # the index touches: frozen at its measured joints
    assert s.frozen[1] and not s.frozen[0]
    assert np.all(s.q_target[12:16] >= q_from[12:16] - 1e-12)  # the thumb keeps closing
    s = _close(s, 1.5, q_from, [1.0, 1.0, 1.0])
    assert s.phase == HOLD and s.log[-1][3] == "contact on all three fingertips"
    assert np.allclose(s.rest_length, 0.03) and s.centre[0] == 1.0


def test_close_times_out_into_the_hold():
    s = _close(SupervisorState(), 1.0, HAND_PRESHAPE, [0, 0, 0])
    s = _close(s, 1.0 + SupervisorConfig().close_duration + 0.2, HAND_PRESHAPE, [0, 0, 0])
    assert s.phase == HOLD and s.log[-1][3] == "close timeout"


@pytest.fixture(scope="module")
def bottle_contacts():
    from drake_grasp.objects import get_object
    from drake_grasp.station import load_scenario, object_pose_on_table

    sc = load_scenario(overrides={"object.name": "bottle1"})
    obj = get_object("bottle1")
    X_WH = fingertip_grasp_frame(sc, obj)
    return obj, X_WH.inverse() @ object_pose_on_table(sc)


def test_fingertip_contacts_touch_the_surface(bottle_contacts):
    import trimesh

    from drake_grasp.enclose.allegro_kinematics import TIP_RADIUS

    obj, X_HO = bottle_contacts
    c = fingertip_contacts(obj, X_HO, HAND_PRESHAPE, HAND_CLOSED)
    mesh = obj.mesh.copy()
    mesh.apply_transform(X_HO.GetAsMatrix4())
    depth = trimesh.proximity.signed_distance(mesh, c.master[None])[0] + TIP_RADIUS  # > 0: inside
    assert depth == pytest.approx(0.001, abs=2e-4)  # the tip sphere 1 mm into the surface
    assert set(c.touch) == {"index", "middle", "thumb"} and all(0 < u < 1 for u in c.touch.values())


def _pipeline_planner(thumb_q, **kwargs):
    """The enclose planner with the pipeline's options (builder._add_enclose)."""
    from drake_grasp.enclose.system import EncloseKnotPlanner
    from drake_grasp.pipeline.enclose import FALLBACKS, HELD_FINGERS

    kwargs = {"fallbacks": FALLBACKS, **kwargs}
    return EncloseKnotPlanner(check_collisions=False, held_fingers=HELD_FINGERS, timed_fingers={"thumb": thumb_q},
                              enable_port=True, initial_q=HAND_PRESHAPE, plan_once=True, **kwargs)


def test_enclose_plan_reaches_the_contact_and_keeps_the_ring(bottle_contacts):
    from drake_grasp.enclose.allegro_kinematics import allegro_finger

    obj, X_HO = bottle_contacts
    c = fingertip_contacts(obj, X_HO, HAND_PRESHAPE, HAND_CLOSED)
    planner = _pipeline_planner(c.thumb_q, duration=0.5)
    _, _, status, traj = planner.plan("cylindrical", c.master, HAND_PRESHAPE, t0=2.0)
    assert status.ok, status.message
    assert traj.start_time() == pytest.approx(2.0) and traj.end_time() == pytest.approx(2.5)
    q_end = traj.value(2.5).ravel()
    assert np.allclose(allegro_finger("index").point(q_end[0:4]), c.master, atol=1e-5)
    assert np.allclose(q_end[8:12], HAND_PRESHAPE[8:12])  # the ring stays at its preshape
    assert np.allclose(q_end[12:16], c.thumb_q)  # the thumb arrives with the master
    # and with the master's vanishing speed: the thumb's last step is far shorter than its first
    q = np.array([traj.value(t).ravel() for t in np.linspace(2.0, 2.5, 51)])
    steps = np.linalg.norm(np.diff(q[:, 12:16], axis=0), axis=1)
    assert steps[-1] < 0.1 * steps.max()


def test_scenario_checks():
    with pytest.raises(UnknownNameError, match="valid"):
        load_pipeline_scenario(object_name="teapot")
    s = PipelineScenario()
    s.timing.hold = -1.0
    with pytest.raises(InvalidInputError, match="timing.hold"):
        s.validate()
    s = PipelineScenario(adaptation="pray")
    with pytest.raises(UnknownNameError):
        s.validate()
    with pytest.raises(InvalidInputError, match="does not exist"):
        load_pipeline_scenario(scene="missing.yaml")
    with pytest.raises(InvalidInputError, match="turn_threshold_deg"):
        PipelineScenario(turn_threshold_deg=200.0).validate()
    for noise in (-0.01, float("nan"), 2.0):
        with pytest.raises(InvalidInputError, match="tactile_noise"):
            PipelineScenario(tactile_noise=noise).validate()
    assert load_pipeline_scenario(object_name="jug").scene.target.name == "jug"


@pytest.mark.parametrize("argv, message", [
    (["pipeline", "--object", "teapot"], "valid: bottle1"),
    (["pipeline", "--scene", "missing.yaml"], "does not exist"),
    (["pipeline", "--hold", "-1"], "--hold"),
    (["pipeline", "--replay", "out/x.txt"], ".html"),
    (["pipeline", "--model", "missing_model.npz"], "stability model missing_model.npz does not exist"),
])
def test_cli_bad_input_exits_2(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_cli_unknown_adaptation_mode_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["pipeline", "--adaptation", "pray"])
    assert exc.value.code == 2 and "invalid choice" in capsys.readouterr().err


def test_enclose_falls_back_to_a_preshape_whose_slaves_follow(bottle_contacts):
    obj, X_HO = bottle_contacts
    c = fingertip_contacts(obj, X_HO, HAND_PRESHAPE, HAND_CLOSED)
    planner = _pipeline_planner(c.thumb_q, fallbacks=("cylindrical",))
    kind, _, status, _ = planner.plan("pinch", c.master, HAND_PRESHAPE)  # the pinch's thumb cannot follow
    assert status.ok and kind == "pinch"  # the input's kind is kept, so the planner does not replan
    assert status.message.startswith("planned as cylindrical (pinch:")
    planner = _pipeline_planner(c.thumb_q, fallbacks=())
    _, _, status, traj = planner.plan("pinch", c.master, HAND_PRESHAPE, t0=1.0)
    assert not status.ok and "thumb" in status.message
    assert np.allclose(traj.value(1.2).ravel(), HAND_PRESHAPE)  # holds the measured hand


def test_cli_unreachable_pregrasp_exits_1(tmp_path, capsys):
    import json

    path = tmp_path / "short.yaml"
    path.write_text("timing: {reach_timeout: 0.05}\nadaptation: none\nstability_model: false\n")
    code = main(["pipeline", "--object", "milk", "--scenario", str(path), "--json"])
    record = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert code == 1 and not record["success"]
    assert record["final_phase"] == "failed" and record["failure"].startswith("unreachable")
    assert record["phase_log"][-1][1:3] == ["reach", "failed"]


def test_pipeline_scenario_yaml_is_checked(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("timing: {hold: 0}\n")
    with pytest.raises(InvalidInputError, match="timing.hold"):
        load_pipeline_scenario(path)
    path.write_text("colour: red\n")
    with pytest.raises(InvalidInputError, match="does not fit"):
        load_pipeline_scenario(path)


def test_the_pipeline_scenario_carries_the_controller_config(tmp_path):
    path = tmp_path / "controller.yaml"
    path.write_text("adaptation: force\ncontroller: {impedance: {max_stiffness: 800.0}, "
                    "supervisor: {stiffness_rate: 1200.0}, gait_search: {fingers: [2]}}\n")
    sc = load_pipeline_scenario(path)
    assert sc.controller.impedance.max_stiffness == 800.0 and sc.controller.gait_search.fingers == (2,)
    cfg = sc.supervisor_config()  # the scenario's condition and close time win
    assert (cfg.adaptation, cfg.close_duration, cfg.stiffness_rate) == ("force", sc.timing.close, 1200.0)
    assert PipelineScenario().controller.impedance.max_stiffness == 600.0  # the package's defaults
    path.write_text("controller: {supervisor: {stifness_rate: 1.0}}\n")
    with pytest.raises(InvalidInputError, match="stifness_rate"):
        load_pipeline_scenario(path)
    path.write_text("controller: {impedance: {max_stiffness: 100.0}}\n")  # below K0 = 240 N/m
    with pytest.raises(InvalidInputError, match="controller: supervisor stiffness .* exceeds max_stiffness"):
        load_pipeline_scenario(path)


def test_run_pipeline_refuses_a_bad_record_period():
    from drake_grasp.pipeline import run_pipeline

    with pytest.raises(InvalidInputError, match="record_period"):
        run_pipeline(PipelineScenario().validate(), record=lambda r: None, record_period=0.0)

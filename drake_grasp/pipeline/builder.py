"""``build_pipeline_diagram``: every phase's systems around one station, in one diagram.

::

    station ─body_poses→ palm_pose ─→ perception ─reach_targets→ reach_field ─┐
       │                     └──────→ sequencer ←─ supervisor.phase, object_state
       │                                  │ phase
       │           reach_field ─pose, V→ palm_command ─pose, V, clearance_active→ diff_ik ─→ station.iiwa
       │                                  │
       ├─hand_state→ enclose_planner ─────┤ (enabled from the enclose phase)
       │                                  ▼
       │           preshape / enclose / supervisor ─→ hand_selector ─→ station.hand_state_desired
       ├─contact_results, body_poses→ tactile ─→ supervisor ←→ stability (GMM), gaiting
       └─hand_state→ impedance ─hand_torque_ff→ station

Planning that happens before the simulation (in Python, here): the grasp
(:func:`~drake_grasp.pipeline.grasps.choose_grasp`: the scripted fingertip grasp or an
HFTS grasp), its pre-grasp and lift poses (checked with the arm IK: an unreachable pose
fails here with UnreachableTargetError), the fingertip contacts, and, when the pre-grasp's
palm is turned more than ``scenario.turn_threshold_deg`` from the start, the joint-space
path of the ``turn`` phase (:func:`~drake_grasp.pipeline.turn.plan_turn`). Everything else
happens on line, in the one simulation.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_grasp.pipeline.scenario import PipelineScenario
from drake_grasp.pipeline.sequencer import ENCLOSE, TURN, PhaseSequencer, SequencerConfig
from drake_grasp.reach.system import P_HC_DEFAULT

CONTROL_PERIOD = 0.01  # s, reach field, diff IK, sequencer, supervisor
MONITOR_PERIOD = 0.05  # s, clearance log


@dc.dataclass
class PipelineDiagram:
    """The built diagram and handles into it (see :func:`build_pipeline_diagram`)."""

    diagram: object
    station: object
    sequencer: object
    supervisor: object
    enclose: object
    perception: object
    reach_field: object
    diff_ik: object
    tactile: object
    impedance: object
    estimator: object | None
    planner: object | None
    clearance_log: object
    X_pre: object
    X_grasp: object
    X_lift: object
    hand_q: np.ndarray
    grasp: object  # GraspChoice
    iiwa_q0: np.ndarray
    move: object | None = None  # JointMove of the turn phase, or None
    stability_log: object | None = None  # VectorLogSink of the estimator's (score, m_d, nearest, decision)
    stability_threshold: float | None = None


def build_pipeline_diagram(*, scenario: PipelineScenario, seed: int = 0, meshcat=None,
                           asset_dir=None) -> PipelineDiagram:
    """The station and every phase's systems, wired (module docstring).

    Args:
        scenario: a :class:`PipelineScenario` (validated here).
        seed: seed of the simulated views and of the IK restarts.
        meshcat: a Meshcat to draw into, or None.
        asset_dir: where the station writes its object files (default: a temp dir).
    """
    from pydrake.systems.framework import DiagramBuilder

    from drake_grasp.adaptation.diagram import wire_adaptation
    from drake_grasp.pipeline.grip import grip_supervisor
    from drake_grasp.reach.monitor import BodyPoseSelector
    from drake_grasp.reach.scene import make_reach_station
    from drake_grasp.station.kinematics import RobotKinematics

    scenario.validate()
    scene, timing = scenario.scene, scenario.timing
    station = make_reach_station(scene=scene, meshcat=meshcat, asset_dir=asset_dir)
    kin = RobotKinematics(station.scenario.models)
    grasp, move = _plan_grasp_and_turn(scenario, station, kin, seed)

    b = DiagramBuilder()
    st = b.AddNamedSystem("station", station.diagram)
    hand_body = station.plant.GetBodyByName("hand_root", station.robot.allegro)
    palm = b.AddNamedSystem("palm_pose", BodyPoseSelector(hand_body))
    b.Connect(st.GetOutputPort("body_poses"), palm.get_input_port())
    seq = _add_sequencer(b, st, palm, scenario, grasp, move)
    phase = seq.GetOutputPort("phase")
    perception, field, diff_ik = _add_reach(b, st, palm, phase, station, kin, scenario, grasp, move, seed)
    enclose = _add_enclose(b, st, phase, grasp, timing)

    # -- grip, monitor, adapt (the adaptation diagram's wiring) -----------------------------
    impedance, cfg = scenario.controller.impedance, scenario.supervisor_config()
    model, gait_planner, noise = _adaptation_parts(scenario, station, seed)
    loop = wire_adaptation(b, st, station, grip_supervisor(cfg, impedance=impedance, period=CONTROL_PERIOD,
                                                           q_closed=grasp.q_closed),
                           model=model, impedance=impedance, planner=gait_planner, tactile_noise=noise)
    tactile, imp, sup, estimator, planner = loop.tactile, loop.impedance, loop.supervisor, loop.estimator, loop.planner
    b.Connect(phase, sup.GetInputPort("pipeline_phase"))
    b.Connect(sup.GetOutputPort("phase"), seq.GetInputPort("supervisor_phase"))

    clearance_log, stability_log = _add_hand_command_and_logs(b, st, phase, station, enclose, sup, grasp.q_open,
                                                              estimator if model is not None else None)
    diagram = b.Build()
    diagram.set_name("pipeline")
    return PipelineDiagram(diagram=diagram, station=station, sequencer=seq, supervisor=sup, enclose=enclose,
                           perception=perception, reach_field=field, diff_ik=diff_ik, tactile=tactile, impedance=imp,
                           estimator=estimator, planner=planner, clearance_log=clearance_log, X_pre=grasp.X_pre,
                           X_grasp=grasp.X_grasp, X_lift=grasp.X_lift, hand_q=grasp.q_open, grasp=grasp,
                           iiwa_q0=np.asarray(scene.iiwa_q0, float), move=move, stability_log=stability_log,
                           stability_threshold=float(model.threshold) if model is not None else None)


def _plan_grasp_and_turn(scenario, station, kin, seed):
    """The planning before the simulation: the grasp and, for a large palm turn, the
    joint-space move of the ``turn`` (the grasp's record notes it)."""
    from drake_grasp.pipeline.grasps import choose_grasp
    from drake_grasp.pipeline.turn import plan_turn

    grasp = choose_grasp(scenario, station, kin, seed=seed)
    move, turn_record = plan_turn(scenario, station, kin, grasp, seed=seed)
    grasp = dc.replace(grasp, record={**grasp.record, "reach_turn": turn_record})
    if move is not None:  # the diff IK continues from the move's goal: keep its null space there
        grasp = dc.replace(grasp, q_nominal=move.q_goal.copy())
    return grasp, move


def _add_sequencer(b, st, palm, scenario, grasp, move):
    timing = scenario.timing
    seq = b.AddNamedSystem("sequencer", PhaseSequencer(grasp.X_pre, np.asarray(P_HC_DEFAULT, float), SequencerConfig(
        timing=timing, lift_height=scenario.lift_height, drop_height=scenario.drop_height,
        turn_duration=move.duration if move is not None else None, turn_reason=move.reason if move is not None else ""),
        period=CONTROL_PERIOD,
        X_grasp=grasp.X_grasp))
    b.Connect(palm.get_output_port(), seq.GetInputPort("palm_pose_measured"))
    b.Connect(st.GetOutputPort("object_state"), seq.GetInputPort("object_state"))
    return seq


def _add_reach(b, st, palm, phase, station, kin, scenario, grasp, move, seed):
    """Perception, field, palm command and diff IK (which plays the ``turn``'s move)."""
    from drake_grasp.objects import get_object
    from drake_grasp.pipeline.commands import PalmCommand, PhaseWindow
    from drake_grasp.reach.classifier import default_classifier
    from drake_grasp.reach.clearance import arm_clearance
    from drake_grasp.reach.diff_ik import PalmDiffIK
    from drake_grasp.reach.perception import ReachPerception, SceneItem
    from drake_grasp.reach.prototypes import OBJECT_CLASSES
    from drake_grasp.reach.scene import object_pose
    from drake_grasp.reach.system import ReachFieldController

    scene, timing = scenario.scene, scenario.timing
    p_HC = np.asarray(P_HC_DEFAULT, float)
    hand_q, X_pre, X_grasp, X_lift = grasp.q_open, grasp.X_pre, grasp.X_grasp, grasp.X_lift
    items = [SceneItem(o.name, get_object(o.name).mesh, object_pose(o).GetAsMatrix4(), OBJECT_CLASSES.get(o.name, "?"))
             for o in [scene.target, *scene.obstacles]]
    classifier = default_classifier() if scene.view_period > 0 else None
    perception = b.AddNamedSystem("perception", ReachPerception(
        classifier, items, X_pre.multiply(p_HC), X_pre.rotation().matrix(), p_HC=p_HC,
        view_period=scene.view_period or 1.0, seed=seed))
    field = b.AddNamedSystem("reach_field", ReachFieldController(
        period=CONTROL_PERIOD, max_palm_speed=scene.max_palm_speed, p_HC=p_HC))
    b.Connect(palm.get_output_port(), perception.GetInputPort("palm_pose_measured"))
    b.Connect(palm.get_output_port(), field.GetInputPort("palm_pose_measured"))
    b.Connect(perception.GetOutputPort("reach_targets"), field.GetInputPort("reach_targets"))
    clearance = arm_clearance(scene, station, hand_q, period=CONTROL_PERIOD)  # obstacles, then the target (last)
    n_clear = len(clearance.names) if clearance is not None else 0
    command = b.AddNamedSystem("palm_command", PalmCommand(
        X_pre, X_grasp, X_lift, approach=timing.approach, lift=timing.lift, n_clearance=n_clear,
        target_index=n_clear - 1 if clearance is not None else None, hold_orientation=move is not None, p_HC=p_HC))
    b.Connect(phase, command.GetInputPort("phase"))
    b.Connect(field.GetOutputPort("palm_pose_desired"), command.GetInputPort("reach_pose_desired"))
    b.Connect(field.GetOutputPort("palm_velocity_desired"), command.GetInputPort("reach_velocity_desired"))
    diff_ik = b.AddNamedSystem("diff_ik", PalmDiffIK(kin, hand_q, grasp.q_nominal, period=CONTROL_PERIOD,
                                                    clearance=clearance, clearance_gate=clearance is not None,
                                                    joint_move=move))
    if move is not None:
        window = b.AddNamedSystem("turn_window", PhaseWindow(TURN))
        b.Connect(phase, window.get_input_port())
        b.Connect(window.get_output_port(), diff_ik.GetInputPort("joint_move"))
    b.Connect(command.GetOutputPort("palm_pose_desired"), diff_ik.GetInputPort("palm_pose_desired"))
    b.Connect(command.GetOutputPort("palm_velocity_desired"), diff_ik.GetInputPort("palm_velocity_desired"))
    if clearance is not None:
        b.Connect(command.GetOutputPort("clearance_active"), diff_ik.GetInputPort("clearance_active"))
    b.Connect(st.GetOutputPort("iiwa_state_measured"), diff_ik.GetInputPort("iiwa_state_measured"))
    b.Connect(diff_ik.GetOutputPort("iiwa_state_desired"), st.GetInputPort("iiwa_state_desired"))
    return perception, field, diff_ik


def _add_enclose(b, st, phase, grasp, timing):
    """The enclose planner on the grasp's contacts, planning once from the enclose phase on
    (:mod:`~drake_grasp.pipeline.enclose`)."""
    from pydrake.common.value import AbstractValue
    from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

    from drake_grasp.enclose.system import EncloseKnotPlanner
    from drake_grasp.pipeline.commands import PhaseAtLeast
    from drake_grasp.pipeline.enclose import FALLBACKS, HELD_FINGERS, PRESHAPE_KIND

    enclose = b.AddNamedSystem("enclose_planner", EncloseKnotPlanner(
        duration=timing.enclose, period=CONTROL_PERIOD,
        check_collisions=False,  # the ring's stand-in path would be checked, not the hand's
        fallbacks=FALLBACKS, held_fingers=HELD_FINGERS, timed_fingers=grasp.timed,
        enable_port=True, initial_q=grasp.q_open, plan_once=True))
    kind = b.AddNamedSystem("enclose_preshape", ConstantValueSource(AbstractValue.Make(PRESHAPE_KIND)))
    master = b.AddNamedSystem("master_contact", ConstantVectorSource(grasp.master_contact))
    enabled = b.AddNamedSystem("enclose_enabled", PhaseAtLeast(ENCLOSE))
    b.Connect(kind.get_output_port(), enclose.GetInputPort("preshape"))
    b.Connect(master.get_output_port(), enclose.GetInputPort("master_contact"))
    b.Connect(st.GetOutputPort("hand_state_measured"), enclose.GetInputPort("hand_state"))
    b.Connect(phase, enabled.get_input_port())
    b.Connect(enabled.get_output_port(), enclose.GetInputPort("enabled"))
    return enclose


def _adaptation_parts(scenario, station, seed):
    """The stability model, the gaiting planner and the tactile noise of ``scenario`` (each None when off)."""
    model = None
    if scenario.stability_model:
        from drake_grasp.adaptation.stability_model import StabilityModel

        model = StabilityModel.load(scenario.stability_model_path or None)
    gait_planner = None
    if scenario.adaptation == "gait":
        from drake_grasp.adaptation.gaiting import gaiting_planner_for

        gait_planner = gaiting_planner_for(station, config=scenario.controller.gait_search)
    noise = None
    if scenario.tactile_noise > 0:
        from drake_grasp.adaptation.tactile import TactileNoise

        noise = TactileNoise(noise=scenario.tactile_noise, seed=seed)
    return model, gait_planner, noise


def _add_hand_command_and_logs(b, st, phase, station, enclose, sup, hand_q, estimator):
    """The hand's command (preshape, enclose plan or supervisor, by phase), the clearance
    monitor, and the logs of clearance and (with a stability ``estimator``) stability."""
    from pydrake.systems.primitives import LogVectorOutput

    from drake_grasp.pipeline.commands import HandCommandSelector
    from drake_grasp.reach.monitor import ClearanceMonitor

    hand = b.AddNamedSystem("hand_selector", HandCommandSelector(hand_q))
    b.Connect(phase, hand.GetInputPort("phase"))
    b.Connect(enclose.GetOutputPort("hand_state_desired"), hand.GetInputPort("enclose_state_desired"))
    b.Connect(sup.GetOutputPort("hand_state_desired"), hand.GetInputPort("supervisor_state_desired"))
    b.Connect(sup.GetOutputPort("phase"), hand.GetInputPort("supervisor_phase"))
    b.Connect(hand.get_output_port(), st.GetInputPort("hand_state_desired"))
    watched = [station.object_body, *station.extra_bodies]
    monitor = b.AddNamedSystem("clearance", ClearanceMonitor(station.plant, [station.robot.iiwa, station.robot.allegro],
                                                             watched))
    b.Connect(st.GetOutputPort("query_object"), monitor.get_input_port())
    clearance_log = LogVectorOutput(monitor.get_output_port(), b, MONITOR_PERIOD)
    stability_log = (LogVectorOutput(estimator.GetOutputPort("stability"), b, MONITOR_PERIOD)
                     if estimator is not None else None)
    return clearance_log, stability_log

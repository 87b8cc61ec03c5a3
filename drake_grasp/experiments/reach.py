"""The reach task: recognise the scene, drive the palm through the Newton field to the
pre-grasp stand-off pose among fixed obstacles, without touching anything.

Diagram (``build_reach_diagram``)::

    station.body_poses ─▶ palm_pose ─▶ perception ─reach_targets─▶ controller
                                  └──────────────────────────────▶ controller
    controller.palm_pose_desired, palm_velocity_desired ─▶ diff_ik ─▶ station.iiwa_state_desired
    station.iiwa_state_measured ─▶ diff_ik        preshape ─▶ station.hand_state_desired
    station.query_object ─▶ clearance ─▶ logger

The pre-grasp pose is the demo's side grasp pose (:func:`drake_grasp.experiments.station_check.grasp_frame`)
moved back by ``scene.standoff`` along the approach.
"""

from __future__ import annotations

import dataclasses as dc
import time
from pathlib import Path

import numpy as np

from drake_grasp.reach.clearance import arm_clearance
from drake_grasp.reach.scene import ReachScene, make_reach_station, object_pose, station_scenario
from drake_grasp.reach.system import P_HC_DEFAULT

CONTROL_PERIOD = 0.01  # s
LOG_PERIOD = 0.01  # s, clearance sampling
ARRIVE_POSITION_TOL = 0.01  # m, measured palm point to the pre-grasp point
ARRIVE_ANGLE_TOL = 0.05  # rad
ARRIVE_DWELL = 0.2  # s within tolerance before the reach counts as done
PATH_PERIOD = 0.025  # s, palm path sampling (and arrival checks)


def path_deviation(path: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
    """``(|goal - path[0]|, max distance of the path's points from the segment path[0]-goal)`` (m)."""
    start, goal = np.asarray(path[0], float), np.asarray(goal, float)
    u = goal - start
    length = float(np.linalg.norm(u))
    if length < 1e-12:
        return 0.0, float(np.max(np.linalg.norm(path - start, axis=1)))
    t = np.clip((path - start) @ u / length**2, 0.0, 1.0)
    return length, float(np.max(np.linalg.norm(path - (start + t[:, None] * u), axis=1)))


@dc.dataclass
class ReachResult:
    """What happened in one reach (SI units)."""

    target: str
    obstacles: list
    arrived: bool
    touched: bool
    final_position_error_m: float
    final_angle_error_rad: float
    min_clearance_m: dict  # obstacle name (with index) -> smallest robot-obstacle distance
    min_clearance_target_m: float
    sim_time_s: float
    wall_time_s: float
    realtime_factor: float
    field_rebuilds: int
    diff_ik_failures: int
    classification_history: list
    straight_distance_m: float = 0.0  # |pre-grasp point - start palm point|
    path_length_m: float = 0.0  # of the measured palm point
    path_deviation_m: float = 0.0  # largest distance of the palm point from the straight segment
    diff_ik_constrained_ticks: int = 0  # ticks where limits or collision dampers cut the palm velocity
    min_clearance_commanded_m: dict = dc.field(default_factory=dict)  # diff IK's own (commanded q)
    replay: str | None = None
    palm_path: np.ndarray | None = dc.field(default=None, repr=False)  # (k, 3) palm point (m), not in JSON

    @property
    def success(self) -> bool:
        return self.arrived and not self.touched

    def to_json(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in dc.fields(self) if f.name != "palm_path"}
        return {**out, "success": self.success}


@dc.dataclass
class ReachDiagram:
    diagram: object
    station: object
    controller: object
    perception: object
    diff_ik: object
    clearance_log: object
    status_log: object
    commanded_clearance_log: object | None
    X_pre: object  # RigidTransform, hand_root at the pre-grasp pose
    p_HC: np.ndarray
    hand_q: np.ndarray


def pregrasp_pose(scene: ReachScene, grasp_object):
    """X_WH at the pre-grasp pose: the demo's grasp pose moved back by ``scene.standoff``."""
    from pydrake.math import RigidTransform

    from drake_grasp.experiments.station_check import grasp_frame

    X_grasp = grasp_frame(station_scenario(scene), grasp_object)
    approach = X_grasp.rotation().col(0)
    return RigidTransform(X_grasp.rotation(), X_grasp.translation() - scene.standoff * approach)


def build_reach_diagram(scene: ReachScene, *, seed: int = 0, meshcat=None, asset_dir=None) -> ReachDiagram:
    """The station, perception, field controller, diff IK and clearance monitor, wired."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

    from drake_grasp.objects import get_object
    from drake_grasp.reach.classifier import default_classifier
    from drake_grasp.reach.diff_ik import PalmDiffIK
    from drake_grasp.reach.monitor import BodyPoseSelector, ClearanceMonitor
    from drake_grasp.reach.perception import ReachPerception, SceneItem
    from drake_grasp.reach.prototypes import OBJECT_CLASSES
    from drake_grasp.reach.system import ReachFieldController
    from drake_grasp.station.kinematics import RobotKinematics
    from drake_grasp.experiments.station_check import PRESHAPE

    scene.validate()
    station = make_reach_station(scene=scene, meshcat=meshcat, asset_dir=asset_dir)
    kin = RobotKinematics(station.scenario.models)
    hand_q = kin.clamp_hand(PRESHAPE)
    p_HC = np.asarray(P_HC_DEFAULT, float)
    X_pre = pregrasp_pose(scene, station.grasp_object)
    # Fails early, with UnreachableTargetError, if the arm cannot take the pre-grasp pose.
    kin.palm_ik(X_pre, scene.iiwa_q0, hand_q, restarts=8, seed=seed)

    items = [
        SceneItem(o.name, get_object(o.name).mesh, object_pose(o).GetAsMatrix4(), OBJECT_CLASSES.get(o.name, "?"))
        for o in [scene.target, *scene.obstacles]
    ]
    classifier = default_classifier() if scene.view_period > 0 else None
    b = DiagramBuilder()
    st = b.AddNamedSystem("station", station.diagram)
    hand_body = station.plant.GetBodyByName("hand_root", station.robot.allegro)
    palm = b.AddNamedSystem("palm_pose", BodyPoseSelector(hand_body))
    perception = b.AddNamedSystem(
        "perception",
        ReachPerception(
            classifier,
            items,
            X_pre.multiply(p_HC),
            X_pre.rotation().matrix(),
            p_HC=p_HC,
            view_period=scene.view_period or 1.0,
            seed=seed,
        ),
    )
    controller = b.AddNamedSystem(
        "reach_field", ReachFieldController(period=CONTROL_PERIOD, max_palm_speed=scene.max_palm_speed, p_HC=p_HC)
    )
    clearance = arm_clearance(scene, station, hand_q, period=CONTROL_PERIOD)
    diff_ik = b.AddNamedSystem(
        "diff_ik", PalmDiffIK(kin, hand_q, scene.iiwa_q0, period=CONTROL_PERIOD, clearance=clearance)
    )
    hand = b.AddNamedSystem("hand_preshape", ConstantVectorSource(np.r_[hand_q, np.zeros(16)]))
    zero_ff = b.AddNamedSystem("hand_torque_ff_zero", ConstantVectorSource(np.zeros(16)))
    watched = [station.object_body, *station.extra_bodies]
    monitor = b.AddNamedSystem(
        "clearance", ClearanceMonitor(station.plant, [station.robot.iiwa, station.robot.allegro], watched)
    )
    b.Connect(st.GetOutputPort("body_poses"), palm.get_input_port())
    b.Connect(palm.get_output_port(), perception.GetInputPort("palm_pose_measured"))
    b.Connect(palm.get_output_port(), controller.GetInputPort("palm_pose_measured"))
    b.Connect(perception.GetOutputPort("reach_targets"), controller.GetInputPort("reach_targets"))
    b.Connect(controller.GetOutputPort("palm_pose_desired"), diff_ik.GetInputPort("palm_pose_desired"))
    b.Connect(controller.GetOutputPort("palm_velocity_desired"), diff_ik.GetInputPort("palm_velocity_desired"))
    b.Connect(st.GetOutputPort("iiwa_state_measured"), diff_ik.GetInputPort("iiwa_state_measured"))
    b.Connect(diff_ik.GetOutputPort("iiwa_state_desired"), st.GetInputPort("iiwa_state_desired"))
    b.Connect(hand.get_output_port(), st.GetInputPort("hand_state_desired"))
    b.Connect(zero_ff.get_output_port(), st.GetInputPort("hand_torque_ff"))
    b.Connect(st.GetOutputPort("query_object"), monitor.get_input_port())
    clearance_log = LogVectorOutput(monitor.get_output_port(), b, LOG_PERIOD)
    status_log = LogVectorOutput(diff_ik.GetOutputPort("status"), b, CONTROL_PERIOD)
    commanded_log = (
        LogVectorOutput(diff_ik.GetOutputPort("clearance"), b, CONTROL_PERIOD) if clearance is not None else None
    )
    diagram = b.Build()
    diagram.set_name("reach")
    return ReachDiagram(
        diagram, station, controller, perception, diff_ik, clearance_log, status_log, commanded_log, X_pre, p_HC, hand_q
    )


def run_reach(
    scene: ReachScene,
    *,
    seed: int = 0,
    out_dir: str | Path | None = "out",
    replay: bool = False,
    dot: bool = False,
    duration: float | None = None,
) -> ReachResult:
    """Builds the reach diagram, simulates until the palm arrives (or ``duration``), reports."""
    from pydrake.systems.analysis import Simulator

    from drake_grasp.station.replay import save_diagram, save_replay, start_meshcat

    out = Path(out_dir) if out_dir else None
    meshcat = start_meshcat() if replay else None
    if meshcat is not None:
        p = np.asarray(scene.target.position, float)
        meshcat.SetCameraPose(p + [0.35, -1.0, 0.65], p + [-0.15, 0, 0.1])
    rd = build_reach_diagram(scene, seed=seed, meshcat=meshcat)
    station = rd.station
    if out and dot:
        save_diagram(rd.diagram, out / "reach_diagram.dot")
    context = rd.diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=scene.iiwa_q0, hand_q=rd.hand_q)
    simulator = Simulator(rd.diagram, context)
    simulator.set_target_realtime_rate(0)
    if station.visualizer is not None:
        station.visualizer.StartRecording(False)
    horizon = scene.duration if duration is None else float(duration)
    path, (dp, da), wall = _advance_until_arrived(rd, simulator, context, horizon)
    replay_path = None
    if meshcat is not None and out is not None:
        replay_path = str(save_replay(meshcat, station.visualizer, out / "reach.html"))
    return _reach_result(scene, rd, context, path, (dp, da), wall, replay_path)


def _advance_until_arrived(rd: ReachDiagram, simulator, context, horizon: float):
    """Advances in ``PATH_PERIOD`` steps until the palm has stayed within the arrival
    tolerances for ``ARRIVE_DWELL`` s, or to ``horizon``. Returns the palm contact-centre
    path (n, 3) m, the final (position m, angle rad) errors and the wall time (s)."""
    station = rd.station
    plant, pc = station.plant, station.plant_context(context)
    hand_body = plant.GetBodyByName("hand_root", station.robot.allegro)
    p_pre = rd.X_pre.multiply(rd.p_HC)
    path = []

    def errors():
        X = hand_body.EvalPoseInWorld(pc)
        path.append(X.multiply(rd.p_HC))
        dp = float(np.linalg.norm(path[-1] - p_pre))
        da = float(X.rotation().InvertAndCompose(rd.X_pre.rotation()).ToAngleAxis().angle())
        return dp, da

    wall = time.perf_counter()
    simulator.Initialize()
    errors()
    inside_since = None
    t = 0.0
    while t < horizon - 1e-9:
        t = min(horizon, t + PATH_PERIOD)
        simulator.AdvanceTo(t)
        dp, da = errors()
        if dp <= ARRIVE_POSITION_TOL and da <= ARRIVE_ANGLE_TOL:
            inside_since = t if inside_since is None else inside_since
            if t - inside_since >= ARRIVE_DWELL - 1e-9:
                break
        else:
            inside_since = None
    wall = time.perf_counter() - wall
    final = errors()
    return np.asarray(path), final, wall


def _reach_result(scene: ReachScene, rd: ReachDiagram, context, path: np.ndarray, final: tuple[float, float],
                  wall: float, replay_path: str | None) -> ReachResult:
    """The :class:`ReachResult` of a finished run from its logs and the palm path."""
    dp, da = final
    p_pre = rd.X_pre.multiply(rd.p_HC)
    clearance = rd.clearance_log.FindLog(context).data()
    min_clear = clearance.min(axis=1) if clearance.size else np.full(1 + len(scene.obstacles), np.inf)
    statuses = rd.status_log.FindLog(context).data()
    history = list(rd.perception.GetOutputPort("classification_history").Eval(rd.perception.GetMyContextFromRoot(context)))
    controller_state = rd.controller.state(rd.controller.GetMyContextFromRoot(context))
    names = [f"{i}:{o.name}" for i, o in enumerate(scene.obstacles)]
    commanded = {}
    if rd.commanded_clearance_log is not None:
        data = rd.commanded_clearance_log.FindLog(context).data()
        labels = [*names, "target"]  # ArmClearance order: obstacles, then the target
        commanded = {n: round(float(c), 4) for n, c in zip(labels, data.min(axis=1))} if data.size else {}
    straight, deviation = path_deviation(path, p_pre)
    sim_time = float(context.get_time())
    return ReachResult(
        target=scene.target.name,
        obstacles=[o.name for o in scene.obstacles],
        arrived=bool(dp <= ARRIVE_POSITION_TOL and da <= ARRIVE_ANGLE_TOL),
        touched=bool(np.min(min_clear) <= 0.0),
        final_position_error_m=round(dp, 5),
        final_angle_error_rad=round(da, 5),
        min_clearance_m={n: round(float(c), 4) for n, c in zip(names, min_clear[1:])},
        min_clearance_target_m=round(float(min_clear[0]), 4),
        sim_time_s=round(sim_time, 3),
        wall_time_s=round(wall, 3),
        realtime_factor=round(sim_time / wall, 3) if wall > 0 else float("inf"),
        field_rebuilds=int(controller_state.rebuilds),
        diff_ik_failures=int(np.sum(statuses == 1.0)),
        classification_history=history,
        straight_distance_m=round(straight, 4),
        path_length_m=round(float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))), 4),
        path_deviation_m=round(deviation, 4),
        diff_ik_constrained_ticks=int(np.sum(statuses == 2.0)),
        min_clearance_commanded_m=commanded,
        replay=replay_path,
        palm_path=path,
    )

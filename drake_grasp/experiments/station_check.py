"""The main demo: a scripted side power grasp — preshape, approach, close, lift, hold.

The hand approaches the object horizontally from the robot's side with the palm
facing it and the fingers across its vertical axis, closes its fingers and thumb
around it (joint targets past contact, so the effort-limited PD squeezes), lifts it by
``lift_height`` and holds it. Later phases (reach, synthesis, enclose, adaptation)
replace pieces of this script; this one uses none of them, so the station can be
checked on its own.

Grasp geometry in the hand frame H (``hand_root``: x out of the palm, z along the
fingers): the object's vertical axis runs along H's y axis through
(palm face + gap + object half-width, ·, ``GRASP_Z``).
"""

from __future__ import annotations

import dataclasses as dc
import time
from pathlib import Path

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.station import Scenario, make_station
from drake_grasp.station.kinematics import RobotKinematics

PALM_FACE_X = 0.0111  # the palm box's front face in H (m)
GRASP_Z = 0.075  # object axis height along the fingers in H (m)
PALM_GAP = 0.006  # palm-to-object gap at the grasp pose (m)
APPROACH_DISTANCE = 0.10  # pre-grasp stand-off along the approach direction (m)
# Allegro joint targets (rad): index j0-3, middle j4-7, ring j8-11, thumb j12-15.
PRESHAPE = np.array([0, 0.05, 0.1, 0.1] * 3 + [1.396, 0.35, 0.0, 0.0])
CLOSED = np.array([0, 1.35, 1.35, 1.2] * 3 + [1.396, 0.35, 1.35, 1.4])


@dc.dataclass
class DemoTiming:
    """Durations of the demo's segments (s)."""

    approach: float = 1.5
    close: float = 1.0
    settle: float = 0.5
    lift: float = 1.5
    hold: float = 2.0

    @property
    def total(self) -> float:
        return self.approach + self.close + self.settle + self.lift + self.hold


@dc.dataclass
class DemoResult:
    object: str
    lifted_height_m: float
    held: bool
    sim_time_s: float
    wall_time_s: float
    realtime_factor: float
    replay: str | None
    creep_mm: float  # object displacement in the hand frame during the hold
    tilt_deg: float  # how far the object's vertical axis turned from start to end

    def to_json(self) -> dict:
        return dc.asdict(self)


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def grasp_frame(scenario: Scenario, grasp_object):
    """X_WH at the grasp pose, for an object standing at ``scenario.object.position``."""
    from pydrake.math import RigidTransform, RotationMatrix

    p_obj = np.asarray(scenario.object.position, float)
    approach = np.array([p_obj[0], p_obj[1], 0.0])
    if np.linalg.norm(approach) < 0.2:
        raise InvalidInputError(
            f"object.position {p_obj.tolist()} is within 0.2 m of the arm base; place it 0.4-0.8 m away"
        )
    approach /= np.linalg.norm(approach)
    x_h = approach
    y_h = np.array([0.0, 0.0, 1.0])
    z_h = np.cross(x_h, y_h)
    R_WH = RotationMatrix(np.column_stack([x_h, y_h, z_h]))
    # Half-width of the object along the approach direction near the grasp height.
    height = float(grasp_object.extents[2])
    z_grasp = float(np.clip(0.4 * height, 0.06, 0.12))
    pts, _ = grasp_object.sample_surface(4000, seed=0)
    yaw = scenario.object.yaw
    c, s = np.cos(yaw), np.sin(yaw)
    pts_w = pts @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    band = pts_w[np.abs(pts_w[:, 2] - z_grasp) < 0.01]
    if len(band) == 0:
        band = pts_w
    near = float(np.min(band @ x_h))  # nearest surface along the approach (<= 0)
    x_axis_in_h = PALM_FACE_X + PALM_GAP - near
    p_axis = p_obj + np.array([0, 0, z_grasp])
    p_WH = p_axis - R_WH.multiply(np.array([x_axis_in_h, 0.0, GRASP_Z]))
    return RigidTransform(R_WH, p_WH)


def plan_demo(scenario: Scenario, grasp_object, timing: DemoTiming, lift_height: float, kin: RobotKinematics):
    """Arm and hand trajectories (PiecewisePolynomial) of the scripted grasp."""
    from pydrake.math import RigidTransform
    from pydrake.trajectories import PiecewisePolynomial

    X_grasp = grasp_frame(scenario, grasp_object)
    R = X_grasp.rotation()
    approach = R.col(0)
    hand_pre = kin.clamp_hand(PRESHAPE)
    hand_closed = kin.clamp_hand(CLOSED)
    nominal = np.array([0.0, 1.3, 0.0, -1.6, 0.0, 1.2, 0.0])

    def line(p0, p1, n):
        return [p0 + (p1 - p0) * s for s in _min_jerk(np.linspace(0, 1, n))]

    p_grasp = X_grasp.translation()
    p_pre = p_grasp - APPROACH_DISTANCE * approach
    p_lift = p_grasp + np.array([0, 0, lift_height])
    q = kin.palm_ik(RigidTransform(R, p_pre), nominal, hand_pre, restarts=16)
    arm_knots, times = [q], [0.0]
    t0 = 0.0
    for p0, p1, duration, start in (
        (p_pre, p_grasp, timing.approach, 0.0),
        (p_grasp, p_lift, timing.lift, timing.approach + timing.close + timing.settle),
    ):
        if start > t0:  # dwell
            arm_knots.append(arm_knots[-1])
            times.append(start)
        n = 8
        for k, p in enumerate(line(p0, p1, n)[1:], start=1):
            q = kin.palm_ik(RigidTransform(R, p), arm_knots[-1], hand_pre)
            arm_knots.append(q)
            times.append(start + duration * k / (n - 1))
        t0 = times[-1]
    arm_knots.append(arm_knots[-1])
    times.append(timing.total)
    arm = PiecewisePolynomial.CubicShapePreserving(np.array(times), np.array(arm_knots).T, zero_end_point_derivatives=True)

    t_close = timing.approach
    s = np.linspace(0, 1, 11)
    hand_times = [0.0] + list(t_close + timing.close * s) + [timing.total]
    hand_knots = [hand_pre] + [hand_pre + (hand_closed - hand_pre) * v for v in _min_jerk(s)] + [hand_closed]
    hand = PiecewisePolynomial.CubicShapePreserving(
        np.array(hand_times), np.array(hand_knots).T, zero_end_point_derivatives=True
    )
    return arm, hand


def build_demo_diagram(station, arm_traj, hand_traj):
    """The station driven by the arm and hand trajectories (zero torque feedforward)."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource

    builder = DiagramBuilder()
    st = builder.AddNamedSystem("station", station.diagram)
    arm_src = builder.AddNamedSystem("arm_trajectory", TrajectorySource(arm_traj, output_derivative_order=1))
    hand_src = builder.AddNamedSystem("hand_trajectory", TrajectorySource(hand_traj, output_derivative_order=1))
    zero_ff = builder.AddNamedSystem("hand_torque_ff_zero", ConstantVectorSource(np.zeros(16)))
    builder.Connect(arm_src.get_output_port(), st.GetInputPort("iiwa_state_desired"))
    builder.Connect(hand_src.get_output_port(), st.GetInputPort("hand_state_desired"))
    builder.Connect(zero_ff.get_output_port(), st.GetInputPort("hand_torque_ff"))
    diagram = builder.Build()
    diagram.set_name("demo")
    return diagram


def run_demo(
    scenario: Scenario,
    *,
    timing: DemoTiming | None = None,
    lift_height: float = 0.10,
    out_dir: str | Path | None = "out",
    replay: bool = True,
    dot: bool = True,
) -> DemoResult:
    """Builds the station, runs the scripted grasp and returns what happened."""
    from pydrake.systems.analysis import Simulator

    from drake_grasp.station.replay import save_diagram, save_replay, start_meshcat

    timing = timing or DemoTiming()
    out = Path(out_dir) if out_dir else None
    meshcat = start_meshcat() if replay else None
    station = make_station(scenario=scenario, meshcat=meshcat)
    kin = RobotKinematics(scenario.models)
    if meshcat is not None:
        p_obj = np.asarray(scenario.object.position, float)
        meshcat.SetCameraPose(p_obj + [0.55, -0.75, 0.45], p_obj + [0, 0, 0.1])
    arm_traj, hand_traj = plan_demo(scenario, station.grasp_object, timing, lift_height, kin)

    diagram = build_demo_diagram(station, arm_traj, hand_traj)
    if out and dot:
        save_diagram(diagram, out / "demo_diagram.dot")

    context = diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=arm_traj.value(0).ravel(), hand_q=hand_traj.value(0).ravel())
    plant, pc = station.plant, station.plant_context(context)
    def com_height():
        return float(plant.CalcCenterOfMassPositionInWorld(pc, [station.object_instance])[2])

    z0 = com_height()
    R0 = station.object_body.EvalPoseInWorld(pc).rotation()
    hand_body = plant.GetBodyByName("hand_root", station.robot.allegro)

    def object_in_hand():
        X_WH = hand_body.EvalPoseInWorld(pc)
        return (X_WH.inverse() @ station.object_body.EvalPoseInWorld(pc)).translation()

    simulator = Simulator(diagram, context)
    simulator.set_target_realtime_rate(0)
    if station.visualizer is not None:
        station.visualizer.StartRecording(False)
    simulator.Initialize()
    wall = time.perf_counter()
    t_hold = timing.total - timing.hold
    simulator.AdvanceTo(t_hold)
    p_hold_start = object_in_hand()
    simulator.AdvanceTo(timing.total)
    wall = time.perf_counter() - wall
    p_hold_end = object_in_hand()
    z1 = com_height()
    R1 = station.object_body.EvalPoseInWorld(pc).rotation()
    tilt = float(np.degrees(np.arccos(np.clip(R0.col(2) @ R1.col(2), -1.0, 1.0))))
    creep = float(np.linalg.norm(p_hold_end - p_hold_start))
    lifted = float(z1 - z0)
    held = bool(lifted >= 0.8 * lift_height and creep < 0.01 and np.all(np.isfinite(p_hold_end)))
    replay_path = None
    if meshcat is not None and out is not None:
        replay_path = str(save_replay(meshcat, station.visualizer, out / "demo.html"))
    return DemoResult(
        object=station.grasp_object.name,
        lifted_height_m=round(lifted, 4),
        held=held,
        sim_time_s=round(timing.total, 3),
        wall_time_s=round(wall, 3),
        realtime_factor=round(timing.total / wall, 3),
        replay=replay_path,
        creep_mm=round(1000 * creep, 3),
        tilt_deg=round(tilt, 2),
    )

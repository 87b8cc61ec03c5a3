"""One simulated enclose in the station: the momentum and impulse of the master fingertip at
first contact (``docs/enclose.md`` §11). At the first step where ``contact_results`` shows
the master's distal link (``link_3``) touching the object, :func:`run_enclose` records:

* ``momentum`` = ``m_tip |v_tip|`` (kg m/s): ``v_tip`` the velocity of the index
  fingertip-sphere centre relative to the hand at the step before, from the plant state;
  ``m_tip`` the mass of the distal link ``link_3`` (0.0264 kg; not the finger's effective
  mass, which depends on the configuration — the ratios between profiles do not);
* ``impulse`` (N s): the integral of the magnitude of the net contact force between
  ``link_3`` and the object over the first ``IMPULSE_WINDOW`` (20 ms) after the touch;
* the master joints' tracking error (desired minus measured) up to the touch;
* diagnostics: the first hand-object contact (time, bodies), the object's displacement
  and the palm's drift up to the touch, the planned master path left at the touch.
"""

from __future__ import annotations

import dataclasses as dc
import time
from pathlib import Path

import numpy as np

from drake_grasp.enclose.allegro_kinematics import allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES, MASTER, PROFILES
from drake_grasp.station import Scenario, make_station
from drake_grasp.experiments.enclose.params import DISTAL_LINK, IMPULSE_WINDOW
from drake_grasp.experiments.enclose.geometry import settled_state
from drake_grasp.experiments.enclose.setups import EncloseSetup, enclose_setup


@dc.dataclass
class EncloseTrial:
    """One simulated enclose (SI units; None where the master never touched)."""

    object: str
    preshape: str
    profile: str
    plan_status: str
    touched: bool
    t_contact: float | None
    tip_speed: float | None  # m/s, master fingertip relative to the hand, at first contact
    momentum: float | None  # kg m/s, m_tip |v_tip|
    impulse: float | None  # N s over IMPULSE_WINDOW after the touch
    m_tip: float
    tracking_error_max: float  # rad, master joints, up to the touch
    tracking_error_rms: float
    slave_constraint_error: float  # m, along the planned path
    plan_time_ms: float  # the knot plan (plan_grasp)
    plan_fingers: int
    wall_time_s: float
    replay: str | None = None
    # diagnostics of the first contact (SI units; None where nothing touched)
    first_touch_time: float | None = None  # s, first step with any hand-object contact
    first_touch_bodies: tuple = ()  # hand bodies touching the object at that step
    object_displacement: float | None = None  # m, object origin moved before the master touched
    master_remaining_path: float | None = None  # m, planned fingertip path left at the touch
    master_gap: float | None = None  # m, measured fingertip to the planned contact at the touch
    planned_tip_speed: float | None = None  # m/s, desired fingertip speed just before the touch
    hand_drift: float | None = None  # m, hand frame H moved (arm PD) from the start to the touch

    def to_json(self) -> dict:
        return dc.asdict(self)


def build_enclose_diagram(station, setup: EncloseSetup, planner):
    """The station with the arm held at ``setup.iiwa_q`` and the hand driven by ``planner``."""
    from pydrake.common.value import AbstractValue
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

    builder = DiagramBuilder()
    st = builder.AddNamedSystem("station", station.diagram)
    pl = builder.AddNamedSystem("enclose_planner", planner)
    arm = builder.AddNamedSystem("arm_hold", ConstantVectorSource(np.concatenate([setup.iiwa_q, np.zeros(7)])))
    kind = builder.AddNamedSystem("preshape", ConstantValueSource(AbstractValue.Make(setup.preshape)))
    contact = builder.AddNamedSystem("master_contact", ConstantVectorSource(setup.contact))
    zero_ff = builder.AddNamedSystem("hand_torque_ff_zero", ConstantVectorSource(np.zeros(16)))
    builder.Connect(arm.get_output_port(), st.GetInputPort("iiwa_state_desired"))
    builder.Connect(kind.get_output_port(), pl.GetInputPort("preshape"))
    builder.Connect(contact.get_output_port(), pl.GetInputPort("master_contact"))
    builder.Connect(st.GetOutputPort("hand_state_measured"), pl.GetInputPort("hand_state"))
    builder.Connect(pl.GetOutputPort("hand_state_desired"), st.GetInputPort("hand_state_desired"))
    builder.Connect(zero_ff.get_output_port(), st.GetInputPort("hand_torque_ff"))
    diagram = builder.Build()
    diagram.set_name("enclose")
    return diagram


def run_enclose(scenario: Scenario, *, preshape: str, profile: str = "min_momentum", duration: float = 0.5,
                kin=None, setup: EncloseSetup | None = None, meshcat=None, replay_path: str | Path | None = None,
                record: dict | None = None, settle: bool = True) -> EncloseTrial:
    """One simulated enclose; see the module doc for what is measured.

    ``record``, if given, receives per-step arrays ``t``, ``tip_speed`` (m/s), ``force`` (N).
    """
    from pydrake.systems.analysis import Simulator

    from drake_grasp.enclose.system import EncloseKnotPlanner
    from drake_grasp.station.kinematics import RobotKinematics

    if profile not in PROFILES:
        from drake_grasp.errors import UnknownNameError

        raise UnknownNameError("enclose profile", profile, PROFILES)
    wall = time.perf_counter()
    station = make_station(scenario=scenario, meshcat=meshcat)
    kin = kin or RobotKinematics(scenario.models)
    setup = setup or enclose_setup(station, kin, preshape)
    x_settled = settled_state(station, setup.iiwa_q, setup.hand_q0) if settle else None
    planner = EncloseKnotPlanner(duration=duration, profile=profile)
    diagram = build_enclose_diagram(station, setup, planner)
    context = diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=setup.iiwa_q, hand_q=setup.hand_q0)
    plant, pc = station.plant, station.plant_context(context)
    if settle:
        plant.SetPositionsAndVelocities(pc, x_settled)
    m_tip = float(plant.GetBodyByName(DISTAL_LINK[MASTER], station.robot.allegro).default_mass())
    p_obj0 = plant.EvalBodyPoseInWorld(pc, station.object_body).translation().copy()
    p_H0 = plant.GetFrameByName("hand_root", station.robot.allegro).CalcPoseInWorld(pc).translation().copy()

    simulator = Simulator(diagram, context)
    simulator.set_target_realtime_rate(0)
    if station.visualizer is not None:
        station.visualizer.StartRecording(False)
    simulator.Initialize()
    status = planner.GetOutputPort("plan_status").Eval(planner.GetMyContextFromRoot(context))
    dt = scenario.plant.time_step
    trace = _step_until_impulse(simulator, context, station, planner, duration, dt, p_obj0, p_H0)
    wall = time.perf_counter() - wall
    ts, speeds, forces = np.array(trace.ts), np.array(trace.speeds), np.array(trace.forces)
    if record is not None:
        record.update(t=ts, tip_speed=speeds, force=forces)
    t_contact = trace.t_contact
    touched = t_contact is not None
    k = int(np.searchsorted(ts, t_contact)) if touched else None
    v_touch = trace.v_touch if touched else None
    impulse = float(np.sum(forces[k:]) * dt) if touched else None
    errs = np.abs(np.array(trace.errs)) if trace.errs else np.zeros((1, 4))
    replay = None
    if meshcat is not None and replay_path is not None:
        from drake_grasp.station.replay import save_replay

        replay = str(save_replay(meshcat, station.visualizer, replay_path))
    plan = status.plan
    remaining = gap = planned_speed = None
    if touched and plan is not None and plan.converged:
        remaining, planned_speed = _planned_path_at(plan.trajectory, t_contact - status.start_time)
        gap = float(np.linalg.norm(trace.tip_at_touch - setup.contact))
    return EncloseTrial(
        object=station.grasp_object.name, preshape=setup.preshape, profile=profile, plan_status=status.status,
        touched=touched, t_contact=t_contact, tip_speed=v_touch,
        momentum=m_tip * v_touch if touched else None, impulse=impulse, m_tip=m_tip,
        tracking_error_max=float(errs.max()), tracking_error_rms=float(np.sqrt(np.mean(errs ** 2))),
        slave_constraint_error=float(plan.constraint_error) if plan else float("nan"),
        plan_time_ms=1e3 * plan.plan_time_s if plan else float("nan"),
        plan_fingers=len(plan.fingers) if plan else 0, wall_time_s=wall, replay=replay,
        first_touch_time=trace.first_touch_time, first_touch_bodies=trace.first_touch_bodies,
        object_displacement=trace.displacement, master_remaining_path=remaining, master_gap=gap,
        planned_tip_speed=planned_speed, hand_drift=trace.drift)


@dc.dataclass
class _Trace:
    """What :func:`_step_until_impulse` records (SI units; None where the master never touched)."""

    ts: list = dc.field(default_factory=list)  # s
    speeds: list = dc.field(default_factory=list)  # m/s, master fingertip relative to the hand
    forces: list = dc.field(default_factory=list)  # N, |master distal link-object contact force|
    errs: list = dc.field(default_factory=list)  # rad, master joint tracking errors up to the touch
    t_contact: float | None = None
    v_touch: float | None = None  # m/s, the fingertip speed the step before the touch
    first_touch_time: float | None = None
    first_touch_bodies: tuple = ()
    displacement: float | None = None
    tip_at_touch: np.ndarray | None = None
    drift: float | None = None


def _step_until_impulse(simulator, context, station, planner, duration: float, dt: float, p_obj0, p_H0) -> _Trace:
    """Steps the enclose by ``dt`` until ``duration`` + 0.25 s, or ``IMPULSE_WINDOW`` after the
    master fingertip first touches the object, recording speed, force and the touch."""
    plant, pc = station.plant, station.plant_context(context)
    hand = station.robot.allegro
    H = plant.GetFrameByName("hand_root", hand)
    tip = plant.GetFrameByName(f"{MASTER}_tip", hand)
    distal = plant.GetBodyByName(DISTAL_LINK[MASTER], hand)
    obj_index = station.object_body.index()
    contact_port = station.diagram.GetOutputPort("contact_results")
    st_ctx = station.diagram.GetMyContextFromRoot(context)
    pl_ctx = planner.GetMyContextFromRoot(context)
    sl = FINGER_SLICES[MASTER]
    hand_bodies = {plant.get_body(b).index(): plant.get_body(b).name() for b in plant.GetBodyIndices(hand)}
    tr = _Trace()
    t_end = duration + 0.25
    while context.get_time() < t_end - 1e-9:
        simulator.AdvanceTo(context.get_time() + dt)
        t = context.get_time()
        f, touching = _master_force(contact_port.Eval(st_ctx), distal.index(), obj_index, hand_bodies)
        if touching and tr.first_touch_time is None:
            tr.first_touch_time, tr.first_touch_bodies = t, tuple(sorted(touching))
        v = tip.CalcSpatialVelocity(pc, H, H).translational()
        tr.ts.append(t)
        tr.speeds.append(float(np.linalg.norm(v)))
        tr.forces.append(float(np.linalg.norm(f)))
        if tr.t_contact is None:
            q_d = planner.GetOutputPort("hand_state_desired").Eval(pl_ctx)[:16][sl]
            tr.errs.append(q_d - plant.GetPositions(pc, hand)[sl])
            if tr.forces[-1] > 0:
                tr.t_contact = t
                tr.v_touch = tr.speeds[-2] if len(tr.speeds) > 1 else 0.0
                tr.displacement = float(np.linalg.norm(
                    plant.EvalBodyPoseInWorld(pc, station.object_body).translation() - p_obj0))
                tr.tip_at_touch = tip.CalcPose(pc, H).translation().copy()
                tr.drift = float(np.linalg.norm(H.CalcPoseInWorld(pc).translation() - p_H0))
                t_end = min(t_end, t + IMPULSE_WINDOW)
    return tr


def _master_force(results, distal_index, obj_index, hand_bodies: dict) -> tuple[np.ndarray, set]:
    """The contact force on the master's distal link from the object (3, N) and the names of
    the hand bodies touching the object, from one step's contact results."""
    f = np.zeros(3)
    touching = set()
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        a, b = info.bodyA_index(), info.bodyB_index()
        if {a, b} == {distal_index, obj_index}:
            f += info.contact_force() * (1.0 if b == distal_index else -1.0)
        if obj_index in (a, b) and (b if a == obj_index else a) in hand_bodies:
            touching.add(hand_bodies[b if a == obj_index else a])
    return f, touching


def _planned_path_at(traj, t_rel: float) -> tuple[float, float]:
    """(fingertip path left m, planned fingertip speed m/s) of the master's planned
    trajectory at ``t_rel`` s after the plan started (0, 0 past its end)."""
    master = allegro_finger(MASTER)
    sl = FINGER_SLICES[MASTER]
    tips = np.array([master.point(q[sl]) for q in traj.positions])
    seg = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    k = int(np.clip(np.searchsorted(traj.times, t_rel), 1, len(traj.times) - 1))
    w = (t_rel - traj.times[k - 1]) / max(traj.times[k] - traj.times[k - 1], 1e-12)
    remaining = float((1 - min(max(w, 0.0), 1.0)) * seg[k - 1] + seg[k:].sum()) if t_rel < traj.duration else 0.0
    planned_speed = float(seg[k - 1] / max(traj.times[k] - traj.times[k - 1], 1e-12)) if t_rel < traj.duration else 0.0
    return remaining, planned_speed

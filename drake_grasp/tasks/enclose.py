"""The enclose experiment: momentum of the master fingertip at first contact, in the station.

The hand is held still at the demo's side-grasp pose (:func:`~.demo.grasp_frame`: palm
beside the object, fingers across its vertical axis, which runs along the hand frame's
``y``). For a preshape the setup (:func:`enclose_setup`) chooses, all in the hand frame H:

* **the master (index) contact**: the fingertip-sphere centre touching the object's
  surface at the angle ``phi`` about the object's axis (in H's x-z plane) whose
  contact configuration leaves the master's other links clearest of the object
  (object surface samples, capsule model), pushed ``SQUEEZE`` into the surface so that
  the motion ends in contact;
* **the master start**: the contact configuration opened toward the demo's open hand
  until the fingertip is ``approach`` from its contact;
* **each slave's start**, from the coupling backwards: the slave's own target touches
  the object (middle, ring: the same ``phi``; thumb: ``phi + pi``, the opposite side)
  when the master arrives, so its start is ``x_i0 = x_if - P_i (p_d(q_mf) - p_d(q_m0))``.

The run (:func:`run_enclose`) drives the station with an :class:`EncloseKnotPlanner`
(profile ``min_momentum``, ``linear`` or ``minimum_jerk``, same duration), steps 1 ms at a
time and, at the first step where ``contact_results`` shows the master's distal link
(``link_3``) touching the object, records:

* ``momentum`` = ``m_tip |v_tip|`` (kg m/s): ``v_tip`` the velocity of the index
  fingertip-sphere centre relative to the hand, from the plant state; ``m_tip`` the
  mass of the distal link ``link_3`` (0.0264 kg; not the finger's effective mass, which
  depends on the configuration — the ratios between profiles do not depend on it);
* ``impulse`` (N s): the integral of the magnitude of the net contact force between
  ``link_3`` and the object over the first 20 ms after the touch;
* the master joints' tracking error (desired minus measured) up to the touch.
"""

from __future__ import annotations

import dataclasses as dc
import time
from pathlib import Path

import numpy as np

from drake_grasp.enclose.allegro_kinematics import LINK_RADIUS, TIP_RADIUS, allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES, MASTER, PRESHAPE_TYPES, PROFILES, SLAVES, \
    make_preshape, plan_enclose, preshape_name
from drake_grasp.enclose.master_slave import solve_ik
from drake_grasp.errors import PlanningError
from drake_grasp.station import Scenario, make_station, object_pose_on_table

SQUEEZE = 0.001  # m: how far the planned contact lies inside the simulated surface
SLAVE_STANDOFF = 0.004  # m: slaves stop this far out, so the master's is the first touch
IMPULSE_WINDOW = 0.020  # s
OPEN_HAND = np.array([0.0, 0.05, 0.1, 0.1] * 3 + [1.396, 0.35, 0.0, 0.0])
DISTAL_LINK = {"index": "link_3", "middle": "link_7", "ring": "link_11", "thumb": "link_15"}


@dc.dataclass
class EncloseSetup:
    """Where the hand is and what it aims at (hand frame H, SI units)."""

    preshape: str
    iiwa_q: np.ndarray
    hand_q0: np.ndarray
    contact: np.ndarray  # master fingertip-sphere centre at contact (squeezed), m
    phi: float  # contact angle about the object's axis, rad
    X_WH: object
    approach: float = 0.04  # m, straight distance from the master's start tip to its contact
    slaves_touch_early: list = dc.field(default_factory=list)  # slave geometries touching first


def _object_in_hand(scenario: Scenario, grasp_object, X_WH, n: int = 6000):
    pts, normals = grasp_object.sample_surface(n, seed=0)
    X_HO = X_WH.inverse() @ object_pose_on_table(scenario)
    R = X_HO.rotation().matrix()
    return pts @ R.T + X_HO.translation(), normals @ R.T, X_HO.translation()


def _surface_point(pts, normals, axis_xz, phi, y, band=0.004, dphi=np.radians(4.0)):
    """The sample farthest from the axis near angle ``phi`` (from +x toward +z) at height ``y``."""
    rel = pts[:, [0, 2]] - axis_xz
    ang = np.arctan2(rel[:, 1], rel[:, 0])
    sel = (np.abs(pts[:, 1] - y) < band) & (np.abs(np.angle(np.exp(1j * (ang - phi)))) < dphi)
    if not sel.any():
        return None
    i = np.flatnonzero(sel)[np.argmax(np.linalg.norm(rel[sel], axis=1))]
    return pts[i], normals[i]


def _link_clearance(finger, q, pts, upto: int) -> float:
    """Smallest gap between the capsules of segments ``0..upto-1`` and the surface samples (m)."""
    seg = finger.segments(q)
    best = np.inf
    for a, b in zip(seg[:upto], seg[1:upto + 1]):
        d = b - a
        t = np.clip((pts - a) @ d / max(d @ d, 1e-18), 0.0, 1.0)
        best = min(best, float(np.min(np.linalg.norm(a + t[:, None] * d - pts, axis=1))))
    return best - LINK_RADIUS


def _is_master(geometry_name: str) -> bool:
    name = geometry_name.split("::")[-1]
    return name.startswith(f"{MASTER}_tip") or name in {f"link_{k}_collision" for k in range(4)}


class _TipDistance:
    """Signed distance (m) between the index tip sphere and the object in the station's
    own geometry, with the arm at ``iiwa_q`` and the index at ``q``."""

    def __init__(self, station, iiwa_q):
        self.station = station
        self.context = station.diagram.CreateDefaultContext()
        plant = station.plant
        self.pc = plant.GetMyContextFromRoot(self.context)
        self.sg = station.scene_graph.GetMyContextFromRoot(self.context)
        plant.SetPositions(self.pc, station.robot.iiwa, iiwa_q)
        inspector = station.scene_graph.model_inspector()
        self.tip = next(g for g in inspector.GetAllGeometryIds() if inspector.GetName(g).endswith("index_tip_collision"))
        self.parts = plant.GetCollisionGeometriesForBody(station.object_body)

    def touching(self, hand_q) -> list[str]:
        """Names of the hand geometries touching the object at ``hand_q``."""
        self.station.plant.SetPositions(self.pc, self.station.robot.allegro, hand_q)
        query = self.station.scene_graph.get_query_output_port().Eval(self.sg)
        inspector = self.station.scene_graph.model_inspector()
        parts = set(self.parts)
        return [inspector.GetName(d.id_B if d.id_A in parts else d.id_A)
                for d in query.ComputeSignedDistancePairwiseClosestPoints(0.0)
                if (d.id_A in parts) != (d.id_B in parts) and d.distance <= 0]

    def __call__(self, hand_q) -> float:
        self.station.plant.SetPositions(self.pc, self.station.robot.allegro, hand_q)
        query = self.station.scene_graph.get_query_output_port().Eval(self.sg)
        return min(query.ComputeSignedDistancePairClosestPoints(self.tip, g).distance for g in self.parts)


def enclose_setup(station, kin, preshape: str, *, approaches=(0.04, 0.03, 0.025)) -> EncloseSetup:
    """Arm configuration, hand start and master contact for ``preshape`` (see module doc).

    Raises:
        PlanningError: no contact angle gives a reachable, collision-free setup.
    """
    from drake_grasp.tasks.demo import grasp_frame

    kind = preshape_name(preshape)
    scenario, grasp_object = station.scenario, station.grasp_object
    X_WH = grasp_frame(scenario, grasp_object)
    iiwa_q = kin.palm_ik(X_WH, [0.0, 1.3, 0.0, -1.6, 0.0, 1.2, 0.0], OPEN_HAND, restarts=16)
    tip_distance = _TipDistance(station, iiwa_q)
    pts, normals, origin = _object_in_hand(scenario, grasp_object, X_WH)
    axis_xz = origin[[0, 2]]
    master = allegro_finger(MASTER)
    seed = np.array([0.0, 0.8, 0.8, 0.8])
    y_m = float(master.point(seed)[1])
    candidates = []
    for phi in np.radians(np.arange(0.0, 125.0, 5.0)):
        sp = _surface_point(pts, normals, axis_xz, phi, y_m)
        if sp is None:
            continue
        q, err = solve_ik(master, seed, sp[0] + TIP_RADIUS * sp[1], tol=1e-9, max_iter=60)
        if err > 1e-6:
            continue
        clear = _link_clearance(master, q, pts, 4)  # base .. distal joint: everything but link_3
        if clear > 0.003:
            candidates.append((clear, phi, sp, q))
    candidates.sort(key=lambda c: -c[0])  # clearest first
    failures = []
    from drake_grasp.enclose.collision import FingerCollisionChecker

    checker = FingerCollisionChecker()
    fallback = None
    for approach, (_, phi, (p_s, n_s), q_mc) in ((a, c) for a in approaches for c in candidates):
        try:
            hand_q0, contact = _starts(kind, master, q_mc, p_s, n_s, phi, pts, normals, axis_xz, approach,
                                       tip_distance)
        except PlanningError as exc:
            failures.append(f"phi {np.degrees(phi):.0f} deg, approach {1e3 * approach:.0f} mm: {exc}")
            continue
        # the hand must not touch the object before the master is within 3 mm of its contact
        path = plan_enclose(kind, hand_q0, contact).trajectory.positions
        far = [q for q in path if np.linalg.norm(master.point(q[FINGER_SLICES[MASTER]]) - contact) > 0.003]
        touches = [tip_distance.touching(q) for q in far[::2]]
        early = next((t for t in touches if any(_is_master(n) for n in t)), None)
        if early:
            failures.append(f"phi {np.degrees(phi):.0f} deg, approach {1e3 * approach:.0f} mm: "
                            f"{', '.join(early)} touch the object early")
            continue
        clear = checker.path_clearance(path[::4])
        if clear.collides():
            failures.append(f"phi {np.degrees(phi):.0f} deg, approach {1e3 * approach:.0f} mm: "
                            f"{clear.pair[0]} and {clear.pair[1]} collide")
            continue
        slaves_early = sorted({n.split("::")[-1] for t in touches for n in t})
        setup = EncloseSetup(kind, iiwa_q, hand_q0, contact, float(phi), X_WH, approach, slaves_early)
        if not slaves_early:
            return setup
        fallback = fallback or setup  # a slave touches first: keep looking for a cleaner one
    if fallback is not None:
        return fallback
    raise PlanningError(f"{kind} on {grasp_object.name}: no reachable index contact with the other links clear"
                        + (" and the slaves able to follow: " + "; ".join(failures) if failures else ""))


def _starts(kind, master, q_mc, p_s, n_s, phi, pts, normals, axis_xz, approach, tip_distance):
    """Hand start configuration and squeezed master contact for one master contact angle."""
    # the samples are a mesh's; move the tip along the normal until the simulated
    # geometry says it touches, then push it SQUEEZE in
    touch = p_s + TIP_RADIUS * n_s
    hand = OPEN_HAND.copy()
    for _ in range(4):
        q_mc, _ = solve_ik(master, q_mc, touch, tol=1e-9, max_iter=60)
        hand[FINGER_SLICES[MASTER]] = q_mc
        d = tip_distance(hand)
        if abs(d) < 1e-5:
            break
        touch = touch - d * n_s
    contact = touch - SQUEEZE * n_s
    q_mc, _ = solve_ik(master, q_mc, contact, tol=1e-9, max_iter=60)
    q_open = OPEN_HAND[FINGER_SLICES[MASTER]]
    lo_s, hi_s = 0.0, 1.0
    for _ in range(40):  # the opening that puts the tip `approach` from the contact
        s = 0.5 * (lo_s + hi_s)
        d = np.linalg.norm(master.point(q_mc + s * (q_open - q_mc)) - contact)
        lo_s, hi_s = (s, hi_s) if d < approach else (lo_s, s)
    q_m0 = q_mc + hi_s * (q_open - q_mc)
    hand_q0 = OPEN_HAND.copy()
    hand_q0[FINGER_SLICES[MASTER]] = q_m0
    # the master's knot path does not depend on the slaves' starts: plan it once
    trial = plan_enclose(kind, hand_q0, contact, profile="linear", samples=2)
    if not trial.grasp.master.converged:
        raise PlanningError(f"master plan {trial.grasp.master.status.value}: {trial.grasp.master.message}")
    q_mf = trial.grasp.knots[0][-1]
    ps = make_preshape(kind, hand_q0)
    for name, c in zip(SLAVES[kind], ps.couplings):
        f = allegro_finger(name)
        shift = c.P @ (master.point(q_mf, c.driver) - master.point(q_m0, c.driver))
        if name == "thumb":  # the opposite side first, then further round the object
            q_seed = np.array([1.2, 0.5, 0.8, 0.8])
            y = float(contact[1])
            angles = phi + np.pi + np.radians([0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90])
        else:
            q_seed = q_mc
            y = float(f.point(q_seed)[1])
            angles = [phi]
        err, best = np.inf, None
        for a in angles:
            sp = _surface_point(pts, normals, axis_xz, a, y)
            if sp is None:
                continue
            x_f = sp[0] + (TIP_RADIUS + SLAVE_STANDOFF) * sp[1]
            q_f, err_f = solve_ik(f, q_seed, x_f, tol=1e-9, max_iter=60)
            q_0, err = solve_ik(f, q_f, x_f - shift, tol=1e-9, max_iter=100)
            if err_f < 1e-3 and err < 1e-3:  # a start a hair off only moves the slave's contact
                best = q_0
                break
        if best is None:
            raise PlanningError(f"the {name} cannot reach a coupled start (miss {1e3 * err:.1f} mm)")
        hand_q0[FINGER_SLICES[name]] = best
    return hand_q0, contact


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
                record: dict | None = None) -> EncloseTrial:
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
    planner = EncloseKnotPlanner(duration=duration, profile=profile)
    diagram = build_enclose_diagram(station, setup, planner)
    context = diagram.CreateDefaultContext()
    station.set_initial_state(context, iiwa_q=setup.iiwa_q, hand_q=setup.hand_q0)
    plant, pc = station.plant, station.plant_context(context)
    hand = station.robot.allegro
    H = plant.GetFrameByName("hand_root", hand)
    tip = plant.GetFrameByName(f"{MASTER}_tip", hand)
    distal = plant.GetBodyByName(DISTAL_LINK[MASTER], hand)
    m_tip = float(distal.default_mass())
    obj_index = station.object_body.index()
    contact_port = station.diagram.GetOutputPort("contact_results")
    st_ctx = station.diagram.GetMyContextFromRoot(context)
    pl_ctx = planner.GetMyContextFromRoot(context)
    sl = FINGER_SLICES[MASTER]

    simulator = Simulator(diagram, context)
    simulator.set_target_realtime_rate(0)
    if station.visualizer is not None:
        station.visualizer.StartRecording(False)
    simulator.Initialize()
    status = planner.GetOutputPort("plan_status").Eval(pl_ctx)
    dt = scenario.plant.time_step
    ts, speeds, forces, errs = [], [], [], []
    t_contact = None
    t_end = duration + 0.25
    while context.get_time() < t_end - 1e-9:
        simulator.AdvanceTo(context.get_time() + dt)
        t = context.get_time()
        f = np.zeros(3)
        for i in range(contact_port.Eval(st_ctx).num_point_pair_contacts()):
            info = contact_port.Eval(st_ctx).point_pair_contact_info(i)
            a, b = info.bodyA_index(), info.bodyB_index()
            if {a, b} == {distal.index(), obj_index}:
                f += info.contact_force() * (1.0 if b == distal.index() else -1.0)
        v = tip.CalcSpatialVelocity(pc, H, H).translational()
        ts.append(t)
        speeds.append(float(np.linalg.norm(v)))
        forces.append(float(np.linalg.norm(f)))
        if t_contact is None:
            q_d = planner.GetOutputPort("hand_state_desired").Eval(pl_ctx)[:16][sl]
            errs.append(q_d - plant.GetPositions(pc, hand)[sl])
            if forces[-1] > 0:
                t_contact = t
                v_touch = speeds[-2] if len(speeds) > 1 else 0.0
                t_end = min(t_end, t + IMPULSE_WINDOW)
    wall = time.perf_counter() - wall
    ts, speeds, forces = np.array(ts), np.array(speeds), np.array(forces)
    if record is not None:
        record.update(t=ts, tip_speed=speeds, force=forces)
    touched = t_contact is not None
    k = int(np.searchsorted(ts, t_contact)) if touched else None
    v_touch = v_touch if touched else None
    impulse = float(np.sum(forces[k:]) * dt) if touched else None
    errs = np.abs(np.array(errs)) if errs else np.zeros((1, 4))
    replay = None
    if meshcat is not None and replay_path is not None:
        from drake_grasp.station.replay import save_replay

        replay = str(save_replay(meshcat, station.visualizer, replay_path))
    plan = status.plan
    return EncloseTrial(
        object=station.grasp_object.name, preshape=setup.preshape, profile=profile, plan_status=status.status,
        touched=touched, t_contact=t_contact, tip_speed=v_touch,
        momentum=m_tip * v_touch if touched else None, impulse=impulse, m_tip=m_tip,
        tracking_error_max=float(errs.max()), tracking_error_rms=float(np.sqrt(np.mean(errs ** 2))),
        slave_constraint_error=float(plan.constraint_error) if plan else float("nan"),
        plan_time_ms=1e3 * plan.plan_time_s if plan else float("nan"),
        plan_fingers=len(plan.fingers) if plan else 0, wall_time_s=wall, replay=replay)


def run_table(objects=("cylinder", "bottle1", "box"), preshapes=PRESHAPE_TYPES, profiles=PROFILES, *,
              duration: float = 0.5, base: Scenario | None = None, keep_going: bool = False):
    """Every (object, preshape, profile) trial; one setup per (object, preshape).

    Returns ``(trials, setup failures)``; with ``keep_going`` a setup that fails is
    recorded and skipped instead of raised.
    """
    from drake_grasp.station import load_scenario
    from drake_grasp.station.kinematics import RobotKinematics

    kin = RobotKinematics()
    trials, failures = [], []
    base = base or load_scenario()
    for name in objects:
        scenario = dc.replace(base, object=dc.replace(base.object, name=name))
        station = make_station(scenario=scenario)
        for kind in preshapes:
            try:
                setup = enclose_setup(station, kin, kind)
            except PlanningError as exc:
                if not keep_going:
                    raise
                failures.append(f"{name}/{kind}: {str(exc)[:300]}")
                continue
            for profile in profiles:
                trials.append(run_enclose(scenario, preshape=kind, profile=profile, duration=duration,
                                          kin=kin, setup=setup))
    return trials, failures


def format_table(rows) -> str:
    """The summary rows as a fixed-width text table (momentum in g m/s, impulse in mN s)."""
    head = f"{'object':9} {'preshape':11} {'profile':13} {'p (g m/s)':>9} {'ratio':>6} {'J (mN s)':>9} {'ratio':>6} " \
           f"{'t_c (s)':>7} {'track (mrad)':>12}"
    lines = [head]
    for r in rows:
        def f(x, scale=1.0, fmt="{:9.3f}"):
            return fmt.format(x * scale) if x is not None else fmt.replace("f", "s").replace(".3", "").replace(".2", "").format("-")
        lines.append(f"{r['object']:9} {r['preshape']:11} {r['profile']:13} {f(r['momentum'], 1e3)} "
                     f"{f(r['momentum_ratio'], 1, '{:6.2f}')} {f(r['impulse'], 1e3)} {f(r['impulse_ratio'], 1, '{:6.2f}')} "
                     f"{f(r['t_contact'], 1, '{:7.3f}')} {1e3 * r['tracking_error_max']:12.1f}")
    return "\n".join(lines)


def planning_times(repeats: int = 20) -> dict:
    """Median knot-planning time per finger per plan (ms) for each preshape on a fixed
    Allegro problem (index contact ``q = (0, 0.85, 0.7, 0.6)`` from ``(0, 0.6, 0.5, 0.4)``)."""
    master = allegro_finger(MASTER)
    q0 = OPEN_HAND.copy()
    for name in ("index", "middle", "ring"):
        q0[FINGER_SLICES[name]] = [0.0, 0.6, 0.5, 0.4]
    q0[FINGER_SLICES["thumb"]] = [0.42, 1.07, 0.71, 1.56]
    contact = master.point(np.array([0.0, 0.85, 0.7, 0.6]))
    out = {}
    for kind in PRESHAPE_TYPES:
        times = []
        for _ in range(repeats):
            plan = plan_enclose(kind, q0, contact, samples=2, profile="linear")
            times.append(plan.plan_time_s / len(plan.fingers))
        out[f"{kind}_ms_per_finger"] = 1e3 * float(np.median(times))
        out[f"{kind}_status"] = plan.status.value
    return out


def summarize(trials) -> list[dict]:
    """Per (object, preshape): momentum and impulse of each profile and their ratio to linear."""
    rows = {}
    for tr in trials:
        rows.setdefault((tr.object, tr.preshape), {})[tr.profile] = tr
    out = []
    for (obj, kind), by in rows.items():
        lin = by.get("linear")
        for profile, tr in by.items():
            ratio_m = ratio_i = None
            if lin and lin.momentum and tr.momentum is not None:
                ratio_m = tr.momentum / lin.momentum
            if lin and lin.impulse and tr.impulse is not None:
                ratio_i = tr.impulse / lin.impulse
            out.append(dict(object=obj, preshape=kind, profile=profile, touched=tr.touched,
                            momentum=tr.momentum, impulse=tr.impulse, momentum_ratio=ratio_m,
                            impulse_ratio=ratio_i, tip_speed=tr.tip_speed, t_contact=tr.t_contact,
                            tracking_error_max=tr.tracking_error_max, plan_status=tr.plan_status,
                            plan_time_ms_per_finger=tr.plan_time_ms / max(tr.plan_fingers, 1)))
    return out

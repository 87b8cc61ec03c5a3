"""The enclose experiment: momentum of the master fingertip at first contact, in the station.

The hand is held still at the demo's side-grasp pose (:func:`~.demo.grasp_frame`: palm
beside the object, fingers across its vertical axis, which runs along the hand frame's
``y``). For a preshape the setup (:func:`enclose_setup`) chooses, all in the hand frame H
and in the *settled* station (:func:`settled_state`):

* **the master (index) contact**: first the fingertip-sphere centre touching the object's
  surface at the angle ``phi`` about the object's axis (in H's x-z plane) whose contact
  configuration leaves the master's other links clearest of the object; then
  :func:`aim_at_surface` moves it to ``SQUEEZE`` past the first point at which the planned
  path's master geometry meets the object (Drake signed distance), so the touch comes at
  the end of the path;
* **the master start**: the contact configuration opened toward the demo's open hand
  until the fingertip is ``approach`` from its contact;
* **each slave's start**, from the coupling backwards: the slave's own target stops a
  standoff outside the object (middle, ring: the same ``phi``; thumb: round the object
  from ``phi + pi``) when the master arrives, ``x_i0 = x_if - P_i (p_d(q_mf) - p_d(q_m0))``;
  fingers that take no part are moved clear of the object;
* accepted only if nothing but the master comes near the object along the planned path,
  every geometry starts clear of it and no two fingers collide (:func:`enclose_setup`).

The run (:func:`run_enclose`) starts from the settled state, drives the station with an
:class:`EncloseKnotPlanner` (profile ``min_momentum``, ``linear`` or ``minimum_jerk``, same
duration, same start and final configuration), steps 1 ms at a time and, at the first
step where ``contact_results`` shows the master's distal link (``link_3``) touching the
object, records:

* ``momentum`` = ``m_tip |v_tip|`` (kg m/s): ``v_tip`` the velocity of the index
  fingertip-sphere centre relative to the hand at the step before, from the plant state;
  ``m_tip`` the mass of the distal link ``link_3`` (0.0264 kg; not the finger's effective
  mass, which depends on the configuration — the ratios between profiles do not);
* ``impulse`` (N s): the integral of the magnitude of the net contact force between
  ``link_3`` and the object over the first 20 ms after the touch;
* the master joints' tracking error (desired minus measured) up to the touch;
* diagnostics: the first hand-object contact (time, bodies), the object's displacement
  and the palm's drift up to the touch, the planned master path left at the touch.

Definitions and results: ``docs/enclose.md`` §11.
"""

from __future__ import annotations

import dataclasses as dc
import itertools
import time
from pathlib import Path

import numpy as np

from drake_grasp.enclose.allegro_kinematics import LINK_RADIUS, TIP_RADIUS, allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES, MASTER, PRESHAPE_TYPES, PROFILES, SLAVES, \
    make_preshape, plan_enclose, preshape_name
from drake_grasp.enclose.master_slave import solve_ik
from drake_grasp.errors import PlanningError
from drake_grasp.station import Scenario, make_station, object_pose_on_table

SQUEEZE = 0.001  # m: planned fingertip path beyond the master's first touch (aim_at_surface)
MIN_DEPTH = 0.0005  # m: the final configuration penetrates the object at least this deep
COLLISION_MARGIN = 0.001  # m: fingers stay this far apart along a setup's planned path
SLAVE_STANDOFF = 0.004  # m: slaves stop this far out, so the master's is the first touch
SLAVE_STANDOFFS = (SLAVE_STANDOFF, 0.008, 0.012)  # m: tried in turn where a slave's path grazes the object
START_CLEARANCE = 0.002  # m: every hand geometry starts at least this far from the object
SLAVE_CLEARANCE = 0.0005  # m: non-master geometries stay this far from the object on the whole path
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
    remaining: float = 0.0  # m, planned master tip path left after its first touch (aim_at_surface)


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


SETTLE_TIME = 0.2  # s: the station settles this long, the hand held at its start, before a run


def settled_state(station, iiwa_q, hand_q, duration: float = SETTLE_TIME) -> np.ndarray:
    """The plant state (positions and velocities) after holding the arm at ``iiwa_q`` and
    the hand at ``hand_q`` for ``duration`` s. At the demo's pose the hand sags ~2 mm and the
    object sinks ~0.2 mm into the table in the first 50 ms — as much as the whole
    arrival margin — so the setup's geometry and every run start from the settled state."""
    from pydrake.systems.analysis import Simulator

    # the station diagram on its own (before it is placed in a run's diagram), inputs fixed
    context = station.diagram.CreateDefaultContext()
    for port, value in (("iiwa_state_desired", np.r_[iiwa_q, np.zeros(7)]),
                        ("hand_state_desired", np.r_[hand_q, np.zeros(16)]), ("hand_torque_ff", np.zeros(16))):
        station.diagram.GetInputPort(port).FixValue(context, value)
    station.set_initial_state(context, iiwa_q=iiwa_q, hand_q=hand_q)
    Simulator(station.diagram, context).AdvanceTo(duration)
    return station.plant.GetPositionsAndVelocities(station.plant_context(context)).copy()


class _HandObjectDistance:
    """Signed distances (m) between the hand's collision geometries and the object, in the
    station's own geometry, with the arm at ``iiwa_q`` and the hand at a given ``hand_q``."""

    def __init__(self, station, iiwa_q, plant_state=None):
        self.station = station
        self.context = station.diagram.CreateDefaultContext()
        plant = station.plant
        self.pc = plant.GetMyContextFromRoot(self.context)
        self.sg = station.scene_graph.GetMyContextFromRoot(self.context)
        if plant_state is not None:  # settled arm and object (settled_state)
            plant.SetPositionsAndVelocities(self.pc, plant_state)
        else:
            plant.SetPositions(self.pc, station.robot.iiwa, iiwa_q)
        inspector = station.scene_graph.model_inspector()
        self.tip = next(g for g in inspector.GetAllGeometryIds() if inspector.GetName(g).endswith("index_tip_collision"))
        self.parts = plant.GetCollisionGeometriesForBody(station.object_body)
        self.hand = {}  # hand collision geometry id -> short name
        for b in plant.GetBodyIndices(station.robot.allegro):
            for g in plant.GetCollisionGeometriesForBody(plant.get_body(b)):
                self.hand[g] = inspector.GetName(g).split("::")[-1]
        self.master = [g for g, n in self.hand.items() if _is_master(n)]

    def _query(self, hand_q):
        self.station.plant.SetPositions(self.pc, self.station.robot.allegro, np.asarray(hand_q, float))
        return self.station.scene_graph.get_query_output_port().Eval(self.sg)

    def distances(self, hand_q, max_distance: float = 0.0) -> dict[str, float]:
        """Hand geometry name -> its smallest signed distance to the object, for the
        geometries closer than ``max_distance`` (m)."""
        parts, out = set(self.parts), {}
        for d in self._query(hand_q).ComputeSignedDistancePairwiseClosestPoints(max_distance):
            if (d.id_A in parts) == (d.id_B in parts):
                continue
            g = d.id_B if d.id_A in parts else d.id_A
            if g in self.hand:
                out[self.hand[g]] = min(out.get(self.hand[g], np.inf), float(d.distance))
        return out

    def touching(self, hand_q) -> list[str]:
        """Names of the hand geometries touching the object at ``hand_q``."""
        return sorted(n for n, d in self.distances(hand_q).items() if d <= 0)

    def master_distance(self, hand_q) -> float:
        """Smallest signed distance of the master's links and tip sphere to the object (m)."""
        query = self._query(hand_q)
        return min(query.ComputeSignedDistancePairClosestPoints(g, p).distance for g in self.master for p in self.parts)

    def __call__(self, hand_q) -> float:
        query = self._query(hand_q)
        return min(query.ComputeSignedDistancePairClosestPoints(self.tip, g).distance for g in self.parts)


def _clear_idle_fingers(kind, hand_q0, distance) -> np.ndarray | None:
    """``hand_q0`` with the fingers that take no part moved clear of the object (the open
    thumb's base overlaps a wide box at the demo's palm pose), or None if no candidate is."""
    return _clear_fingers([n for n in ("middle", "ring", "thumb") if n not in SLAVES[kind]], hand_q0, distance)


def _clear_fingers(idle, hand_q0, distance) -> np.ndarray | None:
    options = {"thumb": [OPEN_HAND[12:], [1.396, 0.0, 0.0, 0.0], [1.0, -0.1, 0.0, 0.0], [0.6, -0.1, 0.0, 0.0],
                         [0.263, -0.1, 0.0, 0.0], [1.396, 0.6, 0.0, 0.0]],
               "middle": [OPEN_HAND[4:8], [0.0, -0.19, 0.0, 0.0]], "ring": [OPEN_HAND[8:12], [0.0, -0.19, 0.0, 0.0]]}
    q = hand_q0.copy()
    for name in idle:
        sl = FINGER_SLICES[name]
        for option in options[name]:
            q[sl] = option
            near = distance.distances(q, START_CLEARANCE)
            if not any(n.startswith(f"{name}_tip") or n in _finger_geometries(name) for n in near):
                break
        else:
            return None
    return q


def _finger_geometries(name: str) -> set[str]:
    k = FINGER_SLICES[name].start
    return {f"link_{j}_collision" for j in range(k, k + 4)}


def _first_touch(distance, hand_qs, fn, steps: int = 12):
    """``(k, q)``: the first configuration of the joint-linear path ``hand_qs`` where
    ``fn(q) <= 0`` (bisected between samples ``k - 1`` and ``k``), or ``(None, None)``."""
    prev = None
    for k, q in enumerate(hand_qs):
        if fn(q) <= 0:
            if prev is None:
                return 0, q
            lo, hi = 0.0, 1.0
            for _ in range(steps):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if fn((1 - mid) * prev + mid * q) <= 0 else (mid, hi)
            return k, (1 - hi) * prev + hi * q
        prev = q
    return None, None


def aim_at_surface(distance, kind, hand_q0, contact, *, iterations: int = 6, tol: float = 2e-4):
    """The master contact where the planned minimum-momentum path first meets the object.

    The contact chosen from surface samples is where the tip *sphere* touches along the
    surface normal; the planned path approaches obliquely and another master geometry
    (the distal link's box, a corner of a box) may meet the object first, millimetres
    before the path ends — where the front-loaded profile is still fast. So: plan, find
    the first configuration on the path where any master geometry touches (Drake signed
    distance, bisected), put the contact a reach ``s = SQUEEZE`` past that point along the
    path, and replan, until the touch lies ``s`` (within ``tol``) before the path's end and
    the final configuration penetrates the object by at least ``MIN_DEPTH`` (``s`` grows where
    the path meets the surface obliquely, up to ``3 SQUEEZE``).

    Returns:
        ``(contact, remaining)``: the contact (m, H) and the planned fingertip path left
        after the first touch (m).
    """
    master = allegro_finger(MASTER)
    sl = FINGER_SLICES[MASTER]
    remaining, reach = np.inf, SQUEEZE
    for _ in range(iterations):
        plan = plan_enclose(kind, hand_q0, contact)
        if not plan.converged:
            raise PlanningError(f"master plan {plan.status.value}: {plan.message}")
        path = plan.trajectory.positions
        k, q_touch = _first_touch(distance, path, distance.master_distance)
        tips = np.array([master.point(q[sl]) for q in path])
        if k is None:  # the path ends short of the surface: reach on along the last direction
            d = tips[-1] - tips[-2]
            contact = tips[-1] + reach * d / np.linalg.norm(d)
            continue
        if k == 0:
            raise PlanningError("the master touches the object at its start")
        tip = master.point(q_touch[sl])
        remaining = float(np.linalg.norm(tips[k] - tip) + np.linalg.norm(np.diff(tips[k:], axis=0), axis=1).sum())
        depth = -distance.master_distance(path[-1])
        if abs(remaining - reach) <= tol and depth >= MIN_DEPTH - tol:
            break
        reach = float(np.clip(reach * max(1.0, MIN_DEPTH / max(depth, 0.1 * MIN_DEPTH)), SQUEEZE, 3 * SQUEEZE))
        d = tips[k] - tips[k - 1]
        contact = tip + reach * d / np.linalg.norm(d)
    return contact, remaining


PINCH_TIP = np.array([0.09, 0.16])  # m: (x, z) in H of the index tip at a head-on pinch contact


def pinch_frame(scenario: Scenario, grasp_object):
    """X_WH for the pinch: the demo's side-grasp orientation (object axis along H's ``y``,
    fingers horizontal), with the palm moved back along the fingers so the object stands in
    front of the fingertips, between the index and the opposed thumb.

    At the demo's pose the object sits against the palm and the thumb can reach it only from
    the side: the coupled thumb (``P = -I``) then limits the index to a shallow arrival.
    Here the object's axis lies at ``x = PINCH_TIP[0]`` and its far face (``+z``) a tip
    radius short of ``z = PINCH_TIP[1]``, where the half-flexed index (``q ~ (0, 0.8, 0.6,
    0.4)``) moves along ``-z``, straight at the surface, and the thumb, opposed, moves
    along ``+z`` onto the near face. Same height and orientation as
    :func:`~.demo.grasp_frame`, so the arm keeps its clearance from the table.
    """
    from pydrake.math import RigidTransform

    from drake_grasp.tasks.demo import grasp_frame

    X = grasp_frame(scenario, grasp_object)
    R_WH = X.rotation()
    z_w = R_WH.col(2)  # H's z (along the fingers) in the world: horizontal
    p_obj = np.asarray(scenario.object.position, float)
    z_grasp = float(X.translation()[2] - p_obj[2])  # the demo's grasp height above the object's base
    pts, _ = grasp_object.sample_surface(4000, seed=0)
    c, s = np.cos(scenario.object.yaw), np.sin(scenario.object.yaw)
    pts_w = pts @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    band = pts_w[np.abs(pts_w[:, 2] - z_grasp) < 0.01]
    far = float(np.max((band if len(band) else pts_w) @ z_w))  # object's far face along H's z (m)
    axis_in_h = np.array([PINCH_TIP[0], 0.0, PINCH_TIP[1] - TIP_RADIUS - far])
    p_WH = p_obj + np.array([0.0, 0.0, z_grasp]) - R_WH.multiply(axis_in_h)
    return RigidTransform(R_WH, p_WH)


def palm_frame(scenario: Scenario, grasp_object, preshape: str):
    """The palm pose of the enclose experiment for ``preshape``: :func:`pinch_frame` for the
    pinch, the demo's side grasp (:func:`~.demo.grasp_frame`) for the others."""
    from drake_grasp.tasks.demo import grasp_frame

    return pinch_frame(scenario, grasp_object) if preshape == "pinch" else grasp_frame(scenario, grasp_object)


def _head_on(master, q, normal) -> float:
    """Cosine between the master tip's opening direction (toward the open hand) at ``q``
    and the outward surface normal: 1 for a head-on arrival."""
    d = master.point_jacobian(q) @ (OPEN_HAND[FINGER_SLICES[MASTER]] - q)
    return float(d @ normal / max(np.linalg.norm(d), 1e-12))


def enclose_setup(station, kin, preshape: str, *, approaches=(0.04, 0.035, 0.03, 0.025)) -> EncloseSetup:
    """Arm configuration, hand start and master contact for ``preshape`` (see module doc).

    A candidate is accepted only if, along the planned minimum-momentum path, no hand
    geometry other than the master's comes within ``SLAVE_CLEARANCE`` of the object (so
    nothing pushes the object before the master arrives), every hand geometry starts at
    least ``START_CLEARANCE`` from it, and no two fingers come within ``COLLISION_MARGIN``.
    Candidates are tried longest approach first, contact angles clearest first.

    Raises:
        PlanningError: no contact angle gives a reachable, collision-free setup.
    """
    from drake_grasp.enclose.collision import FingerCollisionChecker

    kind = preshape_name(preshape)
    scenario, grasp_object = station.scenario, station.grasp_object
    X_WH = palm_frame(scenario, grasp_object, kind)
    iiwa_q = kin.palm_ik(X_WH, [0.0, 1.3, 0.0, -1.6, 0.0, 1.2, 0.0], OPEN_HAND, restarts=16)
    # settle with every finger clear of the object, or the settling would push it
    hand_settle = _clear_fingers(("middle", "ring", "thumb"), OPEN_HAND, _HandObjectDistance(station, iiwa_q))
    hand_settle = OPEN_HAND if hand_settle is None else hand_settle
    distance = _HandObjectDistance(station, iiwa_q, settled_state(station, iiwa_q, hand_settle))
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
            # the pinch's palm pose allows a head-on arrival: take the most head-on first
            candidates.append((_head_on(master, q, sp[1]) if kind == "pinch" else clear, phi, sp, q))
    candidates.sort(key=lambda c: -c[0])  # clearest (pinch: most head-on) first
    failures = []
    checker = FingerCollisionChecker()
    for approach in approaches:
        for _, phi, (p_s, n_s), q_mc in candidates:
            where = f"phi {np.degrees(phi):.0f} deg, approach {1e3 * approach:.0f} mm"
            try:
                for hand_q0, contact in _starts(kind, master, q_mc, p_s, n_s, phi, pts, normals, axis_xz,
                                                approach, distance):
                    reason = _check_candidate(kind, hand_q0, contact, distance, checker)
                    if isinstance(reason, str):
                        failures.append(f"{where}: {reason}")
                        continue
                    # the arm's settled pose depends on the hand's configuration (up to ~8 mrad
                    # at the wrist): check again in the geometry the run will start from
                    settled = _HandObjectDistance(station, iiwa_q, settled_state(station, iiwa_q, hand_q0))
                    reason = _check_candidate(kind, hand_q0, contact, settled, checker)
                    if isinstance(reason, str):
                        failures.append(f"{where} (settled): {reason}")
                        continue
                    contact, remaining = reason
                    return EncloseSetup(kind, iiwa_q, hand_q0, contact, float(phi), X_WH, approach, [], remaining)
            except PlanningError as exc:
                failures.append(f"{where}: {exc}")
    raise PlanningError(f"{kind} on {grasp_object.name}: no reachable index contact with the other links clear"
                        + (" and the slaves clear of the object: " + "; ".join(failures) if failures else ""))


def _check_candidate(kind, hand_q0, contact, distance, checker):
    """``(contact, remaining)`` for a usable start, else the reason (str) it is not."""
    near = distance.distances(hand_q0, START_CLEARANCE)
    if near:
        return f"{', '.join(sorted(near))} start within {1e3 * START_CLEARANCE:.0f} mm of the object"
    contact, remaining = aim_at_surface(distance, kind, hand_q0, contact)
    plan = plan_enclose(kind, hand_q0, contact)
    if not plan.converged:
        return f"plan {plan.status.value}: {plan.message}"
    path = plan.trajectory.positions
    for q in path[::2]:
        near = [n for n in distance.distances(q, SLAVE_CLEARANCE) if not _is_master(n)]
        if near:
            return f"{', '.join(sorted(near))} come within {1e3 * SLAVE_CLEARANCE:.1f} mm of the object"
    clear = checker.path_clearance(path[::4])
    if clear.collides(COLLISION_MARGIN):
        return f"{clear.pair[0]} and {clear.pair[1]} come within {1e3 * COLLISION_MARGIN:.0f} mm"
    return contact, remaining


def _follows(finger, q0, coupling, master, master_knots, tol: float = 1e-7) -> bool:
    """Whether ``finger``, started at ``q0``, can track its coupled target along the master's
    knots (the warm-started IK of :func:`~.master_slave.plan_grasp`): a start that reaches
    the final target by IK may still lie on a branch that the path cannot follow."""
    x0, p0 = finger.point(q0), master.point(master_knots[0], coupling.driver)
    q = q0
    for qm in master_knots[1:]:
        q, err = solve_ik(finger, q, x0 + coupling.P @ (master.point(qm, coupling.driver) - p0), tol=1e-9)
        if err > tol:
            return False
    return True


def _starts(kind, master, q_mc, p_s, n_s, phi, pts, normals, axis_xz, approach, distance):
    """Hand start configurations and the squeezed master contact for one master contact
    angle: one candidate per usable slave target (the thumb tries angles round the object)."""
    # the samples are a mesh's; move the tip along the normal until the simulated
    # geometry says it touches, then push it SQUEEZE in
    touch = p_s + TIP_RADIUS * n_s
    hand = OPEN_HAND.copy()
    for _ in range(4):
        q_mc, _ = solve_ik(master, q_mc, touch, tol=1e-9, max_iter=60)
        hand[FINGER_SLICES[MASTER]] = q_mc
        d = distance(hand)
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
    hand_q0 = _clear_idle_fingers(kind, hand_q0, distance)
    if hand_q0 is None:
        raise PlanningError("no configuration of the idle fingers clears the object")
    # the master's knot path does not depend on the slaves' starts: plan it once
    trial = plan_enclose(kind, hand_q0, contact, profile="linear", samples=2)
    if not trial.grasp.master.converged:
        raise PlanningError(f"master plan {trial.grasp.master.status.value}: {trial.grasp.master.message}")
    q_mf = trial.grasp.knots[0][-1]
    ps = make_preshape(kind, hand_q0)
    options = []
    for name, c in zip(SLAVES[kind], ps.couplings):
        f = allegro_finger(name)
        shift = c.P @ (master.point(q_mf, c.driver) - master.point(q_m0, c.driver))
        seeds = None
        if name == "thumb":  # the opposite side first, then further round the object
            q_seed = np.array([1.2, 0.5, 0.8, 0.8])
            ys = float(contact[1]) + np.array([0.0, -0.01, 0.01])
            if kind == "pinch":  # the pinch's thumb moves as far as the index: more IK branches
                seeds = [q_seed, np.array([1.396, 0.3, 0.3, 0.3]), np.array([1.0, 0.8, 0.5, 0.5])]
            angles = phi + np.pi + np.radians([0, 15, -15, 30, -30, 45, -45, 60, -60, 75, -75, 90, -90])
        else:
            q_seed = q_mc
            ys = [float(f.point(q_seed)[1])]
            angles = [phi]
        found, err = [], np.inf
        # a slave may stop short (a larger standoff): its path moves out along the normal
        for standoff, y, a in itertools.product(SLAVE_STANDOFFS, ys, angles):
            sp = _surface_point(pts, normals, axis_xz, a, y)
            if sp is None:
                continue
            x_f = sp[0] + (TIP_RADIUS + standoff) * sp[1]
            for seed in seeds or [q_seed]:
                q_f, err_f = solve_ik(f, seed, x_f, tol=1e-9, max_iter=60)
                q_0, err = solve_ik(f, q_f, x_f - shift, tol=1e-9, max_iter=100)
                if err_f < 1e-3 and err < 1e-3:  # a start a hair off only moves the slave's contact
                    if seeds and not _follows(f, q_0, c, master, trial.grasp.knots[0]):
                        continue
                    q = hand_q0.copy()
                    q[FINGER_SLICES[name]] = q_0
                    near = distance.distances(q, START_CLEARANCE)
                    if not any(n.startswith(f"{name}_tip") or n in _finger_geometries(name) for n in near):
                        found.append(q_0)
                        break
            if len(found) >= 4:
                break
        if not found:
            raise PlanningError(f"the {name} cannot reach a coupled start clear of the object "
                                f"(last miss {1e3 * err:.1f} mm)")
        options.append((name, found))
    for combo in itertools.product(*[found for _, found in options]):
        q = hand_q0.copy()
        for (name, _), q_s in zip(options, combo):
            q[FINGER_SLICES[name]] = q_s
        yield q, contact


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

    hand_bodies = {plant.get_body(b).index(): plant.get_body(b).name() for b in plant.GetBodyIndices(hand)}
    p_obj0 = plant.EvalBodyPoseInWorld(pc, station.object_body).translation().copy()
    p_H0 = H.CalcPoseInWorld(pc).translation().copy()
    drift = None
    first_touch_time, first_touch_bodies, displacement, tip_at_touch = None, (), None, None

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
        touching = set()
        results = contact_port.Eval(st_ctx)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = info.bodyA_index(), info.bodyB_index()
            if {a, b} == {distal.index(), obj_index}:
                f += info.contact_force() * (1.0 if b == distal.index() else -1.0)
            if obj_index in (a, b) and (b if a == obj_index else a) in hand_bodies:
                touching.add(hand_bodies[b if a == obj_index else a])
        if touching and first_touch_time is None:
            first_touch_time, first_touch_bodies = t, tuple(sorted(touching))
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
                displacement = float(np.linalg.norm(
                    plant.EvalBodyPoseInWorld(pc, station.object_body).translation() - p_obj0))
                tip_at_touch = tip.CalcPose(pc, H).translation().copy()
                drift = float(np.linalg.norm(H.CalcPoseInWorld(pc).translation() - p_H0))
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
    remaining = gap = planned_speed = None
    if touched and plan is not None and plan.converged:
        master = allegro_finger(MASTER)
        traj = plan.trajectory
        t_rel = t_contact - status.start_time
        tips = np.array([master.point(q[sl]) for q in traj.positions])
        seg = np.linalg.norm(np.diff(tips, axis=0), axis=1)
        k = int(np.clip(np.searchsorted(traj.times, t_rel), 1, len(traj.times) - 1))
        w = (t_rel - traj.times[k - 1]) / max(traj.times[k] - traj.times[k - 1], 1e-12)
        remaining = float((1 - min(max(w, 0.0), 1.0)) * seg[k - 1] + seg[k:].sum()) if t_rel < traj.duration else 0.0
        planned_speed = float(seg[k - 1] / max(traj.times[k] - traj.times[k - 1], 1e-12)) if t_rel < traj.duration else 0.0
        gap = float(np.linalg.norm(tip_at_touch - setup.contact))
    return EncloseTrial(
        object=station.grasp_object.name, preshape=setup.preshape, profile=profile, plan_status=status.status,
        touched=touched, t_contact=t_contact, tip_speed=v_touch,
        momentum=m_tip * v_touch if touched else None, impulse=impulse, m_tip=m_tip,
        tracking_error_max=float(errs.max()), tracking_error_rms=float(np.sqrt(np.mean(errs ** 2))),
        slave_constraint_error=float(plan.constraint_error) if plan else float("nan"),
        plan_time_ms=1e3 * plan.plan_time_s if plan else float("nan"),
        plan_fingers=len(plan.fingers) if plan else 0, wall_time_s=wall, replay=replay,
        first_touch_time=first_touch_time, first_touch_bodies=first_touch_bodies,
        object_displacement=displacement, master_remaining_path=remaining, master_gap=gap,
        planned_tip_speed=planned_speed, hand_drift=drift)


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
    """The summary rows as a fixed-width text table (momentum in g m/s, impulse in mN s,
    lengths in mm): ratios to linear, contact time, the first-contact diagnostics and the
    tracking error."""
    head = (f"{'object':9} {'preshape':11} {'profile':13} {'p (g m/s)':>9} {'ratio':>6} {'J (mN s)':>9} {'ratio':>6} "
            f"{'t_c (s)':>7} {'first':>9} {'obj (mm)':>8} {'rem (mm)':>8} {'track (mrad)':>12}")
    lines = [head]

    def f(x, scale, fmt):
        if x is None:
            return fmt.replace("f", "s").replace(".3", "").replace(".2", "").replace(".1", "").format("-")
        return fmt.format(x * scale)

    for r in rows:
        first = ",".join(b.replace("link_", "l") for b in r.get("first_touch_bodies", ())) or "-"
        lines.append(f"{r['object']:9} {r['preshape']:11} {r['profile']:13} {f(r['momentum'], 1e3, '{:9.3f}')} "
                     f"{f(r['momentum_ratio'], 1, '{:6.2f}')} {f(r['impulse'], 1e3, '{:9.3f}')} "
                     f"{f(r['impulse_ratio'], 1, '{:6.2f}')} {f(r['t_contact'], 1, '{:7.3f}')} {first:>9} "
                     f"{f(r.get('object_displacement'), 1e3, '{:8.2f}')} {f(r.get('master_remaining_path'), 1e3, '{:8.2f}')} "
                     f"{1e3 * r['tracking_error_max']:12.1f}")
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
                            plan_time_ms_per_finger=tr.plan_time_ms / max(tr.plan_fingers, 1),
                            first_touch_time=tr.first_touch_time, first_touch_bodies=list(tr.first_touch_bodies),
                            object_displacement=tr.object_displacement,
                            master_remaining_path=tr.master_remaining_path, hand_drift=tr.hand_drift))
    return out

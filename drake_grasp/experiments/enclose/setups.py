"""The enclose setup: arm configuration, hand start and master contact for a preshape
(``docs/enclose.md`` §11), all in the hand frame H and in the *settled* station
(:func:`~drake_grasp.experiments.enclose.geometry.settled_state`):

* **the master (index) contact**: first the fingertip-sphere centre touching the object's
  surface at the angle ``phi`` about the object's axis (in H's x-z plane) whose contact
  configuration leaves the master's other links clearest of the object; then
  :func:`~drake_grasp.experiments.enclose.aim.aim_at_surface` moves it to ``SQUEEZE`` past
  the first point at which the planned path's master geometry meets the object (Drake
  signed distance), so the touch comes at the end of the path;
* **the master start**: the contact configuration opened toward the open hand until the
  fingertip is ``approach`` from its contact;
* **each slave's start**, from the coupling backwards: the slave's own target stops a
  standoff outside the object (middle, ring: the same ``phi``; thumb: round the object
  from ``phi + pi``) when the master arrives, ``x_i0 = x_if - P_i (p_d(q_mf) - p_d(q_m0))``;
  fingers that take no part are moved clear of the object;
* accepted only if nothing but the master comes near the object along the planned path,
  every geometry starts clear of it and no two fingers collide.
"""

from __future__ import annotations

import dataclasses as dc
import itertools

import numpy as np

from drake_grasp.enclose.allegro_kinematics import TIP_RADIUS, allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES, MASTER, SLAVES, make_preshape, plan_enclose, \
    preshape_name
from drake_grasp.enclose.master_slave import solve_ik
from drake_grasp.errors import PlanningError
from drake_grasp.experiments.enclose.aim import aim_at_surface, arrival_cosine, chord_cosine
from drake_grasp.experiments.enclose.frames import FRONT, palm_frames
from drake_grasp.experiments.enclose.geometry import HandObjectDistance, is_master, link_clearance, object_in_hand, \
    settled_state, surface_point
from drake_grasp.experiments.enclose.params import COLLISION_MARGIN, HEAD_ON, OPEN_HAND, SLAVE_CLEARANCE, \
    SLAVE_STANDOFFS, SQUEEZE, START_CLEARANCE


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
    palm_pose: str = "side"  # which of frames.palm_frames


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


def enclose_setup(station, kin, preshape: str, *, approaches=(0.04, 0.035, 0.03, 0.025)) -> EncloseSetup:
    """Arm configuration, hand start and master contact for ``preshape`` (see module doc).

    A candidate is accepted only if, along the planned minimum-momentum path, no hand
    geometry other than the master's comes within ``SLAVE_CLEARANCE`` of the object (so
    nothing pushes the object before the master arrives), every hand geometry starts at
    least ``START_CLEARANCE`` from it, and no two fingers come within ``COLLISION_MARGIN``.
    The palm poses of :func:`~.frames.palm_frames` are tried in order. At the side pose,
    candidates are tried longest approach first, contact angles clearest first; at the
    front pose, contact angles most head-on first, and a first pass over every approach
    accepts only master paths that arrive within ``acos(HEAD_ON)`` of the surface normal
    (:func:`~.aim.arrival_cosine`).

    Raises:
        PlanningError: no palm pose and contact angle gives a reachable, collision-free setup.
    """
    kind = preshape_name(preshape)
    failures = []
    for pose, X_WH in palm_frames(station.scenario, station.grasp_object, kind):
        try:
            return _setup_at(station, kin, kind, pose, X_WH, approaches)
        except PlanningError as exc:
            failures.append(f"{pose} palm pose: {exc}")
    raise PlanningError(f"{kind} on {station.grasp_object.name}: " + " | ".join(failures))


def _setup_at(station, kin, kind, pose, X_WH, approaches) -> EncloseSetup:
    from drake_grasp.enclose.collision import FingerCollisionChecker

    scenario, grasp_object = station.scenario, station.grasp_object
    iiwa_q = kin.palm_ik(X_WH, [0.0, 1.3, 0.0, -1.6, 0.0, 1.2, 0.0], OPEN_HAND, restarts=16)
    # settle with every finger clear of the object, or the settling would push it
    hand_settle = _clear_fingers(("middle", "ring", "thumb"), OPEN_HAND, HandObjectDistance(station, iiwa_q))
    hand_settle = OPEN_HAND if hand_settle is None else hand_settle
    distance = HandObjectDistance(station, iiwa_q, settled_state(station, iiwa_q, hand_settle))
    pts, normals, origin = object_in_hand(scenario, grasp_object, X_WH)
    axis_xz = origin[[0, 2]]
    master = allegro_finger(MASTER)
    seed = np.array([0.0, 0.8, 0.8, 0.8])
    y_m = float(master.point(seed)[1])
    candidates = []
    for phi in np.radians(np.arange(0.0, 125.0, 5.0)):
        sp = surface_point(pts, normals, axis_xz, phi, y_m)
        if sp is None:
            continue
        q, err = solve_ik(master, seed, sp[0] + TIP_RADIUS * sp[1], tol=1e-9, max_iter=60)
        if err > 1e-6:
            continue
        clear = link_clearance(master, q, pts, 4)  # base .. distal joint: everything but link_3
        if clear > 0.003:
            # the front pose allows a head-on arrival: take the most head-on first
            candidates.append((chord_cosine(master, q, sp[1], approaches[0]) if pose == FRONT else clear, phi, sp, q))
    candidates.sort(key=lambda c: -c[0])  # clearest (front pose: most head-on) first
    failures = []
    checker = FingerCollisionChecker()
    passes = (HEAD_ON, None) if pose == FRONT else (None,)
    for min_cos, approach in itertools.product(passes, approaches):
        for _, phi, (p_s, n_s), q_mc in candidates:
            where = f"phi {np.degrees(phi):.0f} deg, approach {1e3 * approach:.0f} mm"
            try:
                for hand_q0, contact in _starts(kind, master, q_mc, p_s, n_s, phi, pts, normals, axis_xz,
                                                approach, distance, min_cos):
                    reason = _check_candidate(kind, hand_q0, contact, distance, checker)
                    if isinstance(reason, str):
                        failures.append(f"{where}: {reason}")
                        continue
                    # the arm's settled pose depends on the hand's configuration (up to ~8 mrad
                    # at the wrist): check again in the geometry the run will start from
                    settled = HandObjectDistance(station, iiwa_q, settled_state(station, iiwa_q, hand_q0))
                    reason = _check_candidate(kind, hand_q0, contact, settled, checker)
                    if isinstance(reason, str):
                        failures.append(f"{where} (settled): {reason}")
                        continue
                    contact, remaining = reason
                    return EncloseSetup(kind, iiwa_q, hand_q0, contact, float(phi), X_WH, approach, [], remaining,
                                        pose)
            except PlanningError as exc:
                failures.append(f"{where}: {exc}")
    raise PlanningError("no reachable index contact with the other links clear"
                        + (" and the slaves clear of the object: " + "; ".join(failures[:6])
                           + (f"; ... ({len(failures)} candidates)" if len(failures) > 6 else "") if failures else ""))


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
        near = [n for n in distance.distances(q, SLAVE_CLEARANCE) if not is_master(n)]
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


def _starts(kind, master, q_mc, p_s, n_s, phi, pts, normals, axis_xz, approach, distance, min_cos=None):
    """Hand start configurations and the squeezed master contact for one master contact
    angle: one candidate per usable slave target (the thumb tries angles round the object).
    With ``min_cos``, a master path that arrives farther from the surface normal than that
    (:func:`arrival_cosine`) is refused before any slave is placed."""
    q_mc, q_m0, contact = _squeezed_master(master, q_mc, p_s, n_s, approach, distance)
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
    if min_cos is not None:
        cos = arrival_cosine(master, trial.grasp.knots[0], contact, n_s)
        if cos < min_cos:
            raise PlanningError(f"the master arrives {np.degrees(np.arccos(np.clip(cos, -1, 1))):.0f} deg "
                                f"from the surface normal (at most {np.degrees(np.arccos(min_cos)):.0f})")
    ps = make_preshape(kind, hand_q0)
    options = []
    for name, c in zip(SLAVES[kind], ps.couplings):
        shift = c.P @ (master.point(q_mf, c.driver) - master.point(q_m0, c.driver))
        found = _slave_starts(kind, name, c, shift, master, q_mc, contact, phi, pts, normals, axis_xz, hand_q0,
                              distance, trial.grasp.knots[0])
        options.append((name, found))
    for combo in itertools.product(*[found for _, found in options]):
        q = hand_q0.copy()
        for (name, _), q_s in zip(options, combo):
            q[FINGER_SLICES[name]] = q_s
        yield q, contact


def _squeezed_master(master, q_mc, p_s, n_s, approach, distance):
    """(q at the squeezed contact, q at the start ``approach`` from it, the squeezed contact
    point) of the master for the surface sample ``p_s`` with normal ``n_s``."""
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
    return q_mc, q_mc + hi_s * (q_open - q_mc), contact


def _slave_starts(kind, name, c, shift, master, q_mc, contact, phi, pts, normals, axis_xz, hand_q0, distance,
                  master_knots) -> list:
    """Up to 4 start configurations of the slave ``name`` (coupling ``c``, shifted by
    ``shift`` over the master's path) clear of the object; PlanningError if there is none."""
    f = allegro_finger(name)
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
        sp = surface_point(pts, normals, axis_xz, a, y)
        if sp is None:
            continue
        x_f = sp[0] + (TIP_RADIUS + standoff) * sp[1]
        for seed in seeds or [q_seed]:
            q_f, err_f = solve_ik(f, seed, x_f, tol=1e-9, max_iter=60)
            q_0, err = solve_ik(f, q_f, x_f - shift, tol=1e-9, max_iter=100)
            if err_f < 1e-3 and err < 1e-3:  # a start a hair off only moves the slave's contact
                if seeds and not _follows(f, q_0, c, master, master_knots):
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
    return found

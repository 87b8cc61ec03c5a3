"""The grasp the pipeline executes, planned before the simulation.

* ``fingertip`` (default): the adaptation module's scripted three-fingertip grasp
  (:mod:`drake_grasp.adaptation.grasp`), the grasp the supervisor and the GMM stability
  model were built and trained on.
* ``hfts``: Alg. 1 of the HFTS paper for the target (``drake_grasp.tasks.synthesize``:
  reachability table, arm map, finger check): of the first ``candidates`` stable,
  collision-free, arm-reachable grasps (runs of Alg. 1), the one whose palm orientation
  is nearest the arm's start orientation (turns beyond ``turn_threshold_deg`` are made by
  a joint-space move, :mod:`drake_grasp.pipeline.turn`), passing over candidates with no
  arm IK at their pre-grasp, grasp or lift pose and those whose grasp or lift pose puts the
  arm within the obstacles' safety distance for every IK solution (a pre-grasp that does gets
  a shorter stand-off, 10 or 8 cm; a second batch of candidates is synthesised when the
  whole first one is passed over). Its palm pose, open configuration (the preshape) and
  closing targets replace the scripted grasp's; its index contact is the enclose planner's
  master contact. The GMM model was not trained on such grasps
  (docs/pipeline.md).

Both give a :class:`GraspChoice`; every pose is checked with the arm IK from the scene's
start configuration (UnreachableTargetError otherwise).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_grasp.enclose.allegro_kinematics import allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES
from drake_grasp.errors import PlanningError, UnknownNameError, UnreachableTargetError

GRASPS = ("fingertip", "hfts")


@dc.dataclass
class GraspChoice:
    """A grasp to execute (hand frame H = ``hand_root``; SI units).

    Attributes:
        kind: ``fingertip`` or ``hfts``.
        X_pre, X_grasp, X_lift: palm poses X_WH (pre-grasp stand-off, grasp, lifted).
        q_open: the preshape held through reach and approach (16, rad).
        q_closed: the supervisor's closing targets (16, rad).
        master_contact: the index tip-sphere centre at contact, squeezed (3, m, H).
        timed: fingers moved joint-linearly to their contact configuration during the
            enclose, ``{name: (4,) rad}``.
        q_nominal: the arm configuration (7, rad) the diff IK's null space is pulled to:
            the scene's start for the scripted grasp (whose palm orientation is near the
            start's), the pre-grasp IK solution for HFTS (its palm may face anywhere; from
            the start's configuration the arm ran into joint 2's limit 158 deg short).
        record: what the planner reported (JSON-able).
    """

    kind: str
    X_pre: object
    X_grasp: object
    X_lift: object
    q_open: np.ndarray
    q_closed: np.ndarray
    master_contact: np.ndarray
    timed: dict
    q_nominal: np.ndarray
    record: dict = dc.field(default_factory=dict)


def _poses(X_grasp, standoff: float, lift_height: float):
    from pydrake.math import RigidTransform

    R = X_grasp.rotation()
    X_pre = RigidTransform(R, X_grasp.translation() - standoff * R.col(0))
    X_lift = RigidTransform(R, X_grasp.translation() + [0.0, 0.0, lift_height])
    return X_pre, X_lift


def _check_ik(kin, poses, q0, hand_q, seed) -> list[np.ndarray]:
    q, out = np.asarray(q0, float), []
    for X in poses:
        q = kin.palm_ik(X, q, hand_q, restarts=8, seed=seed)
        out.append(q)
    return out


def _path_clearance(kin, clearance, poses, q0, hand_q, seed, samples: int = 4) -> float:
    """Smallest arm-to-obstacle distance (m) at IK solutions along ``poses`` (straight lines
    between consecutive poses, ``samples`` per segment), from ``q0``; UnreachableTargetError
    if a pose has no IK solution."""
    from pydrake.math import RigidTransform

    q, worst = np.asarray(q0, float), np.inf
    for X0, X1 in zip(poses[:-1], poses[1:]):
        for u in np.linspace(0.0, 1.0, samples + 1)[(0 if X0 is poses[0] else 1):]:
            X = RigidTransform(X0.rotation(), (1 - u) * X0.translation() + u * X1.translation())
            q = kin.palm_ik(X, q, hand_q, restarts=8, seed=seed)
            worst = min(worst, float(np.min(clearance.distances(q))) if clearance is not None else np.inf)
    return worst


def fingertip_choice(scenario, station, kin, *, seed: int = 0, margin: float = 0.002) -> GraspChoice:
    """The scripted fingertip grasp at the scene's target, approached along the horizontal
    from the arm base to the object.

    ``record["planned_obstacle_clearance_m"]`` is the smallest arm-to-obstacle distance at
    IK solutions along the approach and the lift (seeded from the start; not the
    configurations the diff IK will take, so only a hint): negative where an
    obstacle-blind arm would pass through an obstacle (the cluttered scene's bottle, about -55 mm),
    which the diff IK's dampers then stop.

    When that distance is below the obstacles' safety distance (+ ``margin``), the grasp is
    turned about the target's vertical axis and/or its stand-off shortened
    (:func:`_clear_turn`): at the grasp pose the iiwa's wrist (links 5-7) is fixed by the
    palm pose, so no elbow motion (the diff IK's null space) can move it off an obstacle;
    only a different palm pose can. The first candidate (smallest turn, longest stand-off)
    whose IK paths grasp → pre-grasp and grasp → lift, started at the clearest IK solution
    of the grasp pose, keep ``margin`` beyond the safety distance is taken, and that grasp
    IK becomes the diff IK's null-space target. ``record["turn_deg"]``,
    ``record["standoff_m"]`` and ``record["planned_obstacle_clearance_m"]`` report the
    choice; if no candidate is clear the unturned grasp is kept (and fails at the approach).
    """
    from drake_grasp.adaptation.grasp import HAND_CLOSED, HAND_PRESHAPE, fingertip_grasp_frame
    from drake_grasp.pipeline.enclose import fingertip_contacts
    from drake_grasp.reach.clearance import ArmClearance, obstacles_from_station
    from drake_grasp.reach.scene import object_pose

    q_open = kin.clamp_hand(HAND_PRESHAPE)
    c = scenario.scene.arm_clearance
    clearance = (ArmClearance(obstacles_from_station(station), q_open, model_set=station.scenario.models,
                              influence_distance=0.2, safety_distance=c.safety_distance)
                 if station.extra_bodies else None)
    X_grasp = fingertip_grasp_frame(station.scenario, station.grasp_object)
    X_pre, X_lift = _poses(X_grasp, scenario.scene.standoff, scenario.lift_height)
    d = _path_clearance(kin, clearance, [X_pre, X_grasp, X_lift], scenario.scene.iiwa_q0, q_open, seed)
    q_nominal = np.asarray(scenario.scene.iiwa_q0, float)
    record = {"planned_obstacle_clearance_m": round(d, 4) if np.isfinite(d) else None, "turn_deg": 0.0,
              "standoff_m": scenario.scene.standoff}
    if clearance is not None and d < c.safety_distance + margin:
        record["unturned_obstacle_clearance_m"] = record["planned_obstacle_clearance_m"]
        found = _clear_turn(scenario, kin, clearance, X_grasp, q_open, c.safety_distance + margin, seed)
        if found is not None:
            turn, standoff, X_grasp, q_nominal, d = found
            X_pre, X_lift = _poses(X_grasp, standoff, scenario.lift_height)
            record.update(turn_deg=turn, standoff_m=standoff, planned_obstacle_clearance_m=round(d, 4))
    contacts = fingertip_contacts(station.grasp_object, X_grasp.inverse() @ object_pose(scenario.scene.target),
                                  q_open, HAND_CLOSED)
    record = {"touch": contacts.touch, **record}
    return GraspChoice("fingertip", X_pre, X_grasp, X_lift, q_open, HAND_CLOSED.copy(), contacts.master,
                       {"thumb": contacts.thumb_q}, q_nominal, record)


TURNS_DEG = (0.0, 10.0, -10.0, 20.0, -20.0, 30.0, -30.0)  # about the target's vertical axis
STANDOFF_FRACTIONS = (1.0, 5 / 6, 2 / 3)  # of the scene's stand-off (0.12 m: 12, 10, 8 cm)


def _pose_ik(kin, X, q_seed, hand_q, joint3=None):
    """Arm IK at X near q_seed (joint 3 fixed when given), or None; one solver start."""
    try:
        return kin.palm_ik(X, q_seed, hand_q, fixed=None if joint3 is None else {2: joint3})
    except UnreachableTargetError:
        return None


def _clearest_ik(kin, clearance, X, q0, hand_q, seed, starts: int = 3):
    """Of IK solutions at X over a grid of joint 3 (the iiwa's self-motion, roughly), the one with
    the largest obstacle clearance (ties: nearest ``q0``); (q, clearance) or (None, -inf)."""
    rng = np.random.default_rng(seed)
    seeds = [np.asarray(q0, float)] + [rng.uniform(0.9 * kin.lower[:7], 0.9 * kin.upper[:7]) for _ in range(starts)]
    best, best_score, best_d = None, -np.inf, -np.inf
    for joint3 in np.arange(-2.8, 2.81, 0.2):
        for s in seeds:
            s = s.copy()
            s[2] = joint3
            q = _pose_ik(kin, X, s, hand_q, joint3)
            if q is None:
                continue
            d = float(np.min(clearance.distances(q)))
            score = d - 1e-3 * float(np.linalg.norm(q - q0))
            if score > best_score:
                best, best_score, best_d = q, score, d
    return best, best_d


def _ik_path_clearance(kin, clearance, q_from, X0, X1, hand_q, samples: int = 12) -> float:
    """Smallest obstacle clearance (m) along IK solutions seeded one from the other on the straight
    line X0 → X1 (orientation of X0); -inf if a step fails or jumps (> 0.5 rad in a joint)."""
    from pydrake.math import RigidTransform

    q, worst = np.asarray(q_from, float), np.inf
    for u in np.linspace(0.0, 1.0, samples + 1):
        X = RigidTransform(X0.rotation(), (1 - u) * X0.translation() + u * X1.translation())
        q_next = _pose_ik(kin, X, q, hand_q)
        if q_next is None or np.max(np.abs(q_next - q)) > 0.5:
            return -np.inf
        q = q_next
        worst = min(worst, float(np.min(clearance.distances(q))))
    return worst


def _clear_turn(scenario, kin, clearance, X_grasp, hand_q, required: float, seed: int):
    """The first (turn, stand-off) of TURNS_DEG x STANDOFF_FRACTIONS whose approach and lift keep
    ``required`` m from the obstacles: (turn (deg), stand-off (m), X_grasp, q at the grasp, clearance)
    or None. Turns are about the target's vertical axis through its origin."""
    from pydrake.math import RigidTransform, RotationMatrix

    hand_q = kin.clamp_hand(hand_q)
    axis = np.r_[np.asarray(scenario.scene.target.position, float)[:2], 0.0]
    q0 = np.asarray(scenario.scene.iiwa_q0, float)
    for turn in TURNS_DEG:
        T = RigidTransform(axis) @ RigidTransform(RotationMatrix.MakeZRotation(np.radians(turn)), np.zeros(3)) \
            @ RigidTransform(-axis)
        X_g = T @ X_grasp
        q_g, d_g = _clearest_ik(kin, clearance, X_g, q0, hand_q, seed)
        if q_g is None or d_g < required:
            continue
        _, X_lift = _poses(X_g, scenario.scene.standoff, scenario.lift_height)
        d_lift = _ik_path_clearance(kin, clearance, q_g, X_g, X_lift, hand_q)
        if d_lift < required:
            continue
        for fraction in STANDOFF_FRACTIONS:
            standoff = round(fraction * scenario.scene.standoff, 4)
            X_pre, _ = _poses(X_g, standoff, scenario.lift_height)
            d_app = _ik_path_clearance(kin, clearance, q_g, X_g, X_pre, hand_q)
            if d_app >= required:
                return turn, standoff, X_g, q_g, min(d_g, d_lift, d_app)
    return None


def _squeezed(name, q_contact, q_close, depth: float):
    """The finger's joints ``depth`` (m, tip travel) from contact toward its closing target."""
    f, sl = allegro_finger(name), FINGER_SLICES[name]
    a, b = q_contact[sl], q_close[sl]
    travel = float(np.linalg.norm(f.point(b) - f.point(a)))
    return a + min(1.0, depth / travel) * (b - a) if travel > 1e-9 else a.copy()


def _obstacle_margin_fn(scenario, station, hand_q):
    """q → smallest (robot distance − safety distance) (m) to the obstacles (not the target or the
    table), or None without obstacles or dampers."""
    from drake_grasp.pipeline.turn import scene_margin_fn

    if not station.extra_bodies or not scenario.scene.arm_clearance.enabled:
        return None
    return scene_margin_fn(scenario.scene, station, hand_q, target=False, table=False)


def _obstacle_clearance(margin, kin, poses, q_ref, hand_q) -> float:
    """Over ``poses``, the worst of (the best ``margin`` over the arm's IK solutions at the pose (a
    joint-3 grid of the self-motion)); +inf when ``margin`` is None. The iiwa's wrist is fixed by the
    palm pose, so a pose whose every solution is too close is blocked whatever the diff IK does."""
    from drake_grasp.pipeline.turn import ik_solutions

    if margin is None:
        return np.inf
    worst = np.inf
    for X in poses:
        solutions = ik_solutions(kin, X, q_ref, hand_q)
        worst = min(worst, max((margin(q) for q in solutions), default=-np.inf))
    return worst


def _first_executable(scenario, station, kin, batch, X_WO, seed, unreachable: list, blocked: list):
    """Of ``batch`` ((turn, index, grasp), ...), the first executable candidate: (turn, grasp, X_pre,
    X_grasp, X_lift, q_open, q_pre, stand-off) or None; passed-over ones are appended to
    ``unreachable`` / ``blocked``."""
    from pydrake.math import RigidTransform, RotationMatrix

    chosen = None
    # nearest the start orientation first; a candidate whose pre-grasp, grasp or lift pose has
    # no arm IK is passed over (the planner's arm map checks its own), and so is one whose grasp or
    # lift pose is blocked by an obstacle; a blocked pre-grasp gets a shorter stand-off (12, 10, 8 cm)
    for turn, _, g in sorted(batch, key=lambda c: (c[0], c[1])):
        X_grasp = X_WO @ RigidTransform(RotationMatrix(g.R_OH), g.p_OH)
        q_open = kin.clamp_hand(g.hand_q_open)
        margin = _obstacle_margin_fn(scenario, station, q_open)  # ~0.1 s: the hand's shape is the candidate's
        q_ref = g.arm_q if g.arm_q is not None else scenario.scene.iiwa_q0
        for fraction in STANDOFF_FRACTIONS:
            standoff = round(fraction * scenario.scene.standoff, 4)
            X_pre, X_lift = _poses(X_grasp, standoff, scenario.lift_height)
            try:
                q_pre = _check_ik(kin, (X_pre, X_grasp, X_lift), q_ref, q_open, seed)[0]
            except UnreachableTargetError as e:
                unreachable.append(str(e))
                break
            if fraction == STANDOFF_FRACTIONS[0]:
                clear = _obstacle_clearance(margin, kin, (X_grasp, X_lift), q_pre, q_open)
                if clear < 0.0:
                    blocked.append(round(clear, 4))
                    break
            if _obstacle_clearance(margin, kin, (X_pre,), q_pre, q_open) >= 0.0:
                chosen = (turn, g, X_pre, X_grasp, X_lift, q_open, q_pre, standoff)
                break
        else:
            blocked.append("pre-grasp")
        if chosen is not None:
            return chosen
    return None


def hfts_choice(scenario, station, kin, *, seed: int = 0, candidates: int = 8, max_runs: int = 30,
                squeeze: float = 0.001) -> GraspChoice:
    """An HFTS grasp of the target (module docstring).

    Raises:
        PlanningError: no stable, collision-free, reachable grasp in ``max_runs`` runs.
        UnreachableTargetError: every candidate (of up to two batches) was passed over.
    """
    from pydrake.math import RotationMatrix

    from drake_grasp.reach.scene import object_pose
    from drake_grasp.tasks.synthesize import attach_arm_map, make_planner, synthesize

    planner = make_planner(station.grasp_object, scenario=station.scenario, progress=False, seed=seed)
    arm_check = attach_arm_map(planner, station.scenario, kin, seed=seed)
    rng = np.random.default_rng(seed)
    X_WO = object_pose(scenario.scene.target)
    R_start = kin.palm_pose(np.asarray(scenario.scene.iiwa_q0, float)).rotation()
    found, runs, elapsed, reason = [], 0, 0.0, ""
    unreachable, blocked = [], []
    chosen, evaluated = None, 0
    # batches of ``candidates``: a second batch only when every candidate of the first is passed over
    while chosen is None and runs < max_runs and planner.failure is None and evaluated < 2 * candidates:
        while len(found) < evaluated + candidates and runs < max_runs and planner.failure is None:
            result, n, dt = synthesize(planner, rng, arm_check=arm_check, max_runs=max_runs - runs)
            runs, elapsed, reason = runs + n, elapsed + dt, result.reason
            if result.success and result.grasp is not None:
                R = X_WO.rotation().multiply(RotationMatrix(result.grasp.R_OH))
                found.append((R_start.InvertAndCompose(R).ToAngleAxis().angle(), len(found), result.grasp))
        batch, evaluated = found[evaluated:], len(found)
        if not batch:
            break
        chosen = _first_executable(scenario, station, kin, batch, X_WO, seed, unreachable, blocked)
    if not found:
        raise PlanningError(f"HFTS found no executable grasp of {station.grasp_object.name} in {runs} runs: {reason}")
    if chosen is None:
        raise UnreachableTargetError(
            f"none of the {len(found)} HFTS grasps ({runs} runs) of {station.grasp_object.name} is executable: "
            f"{len(unreachable)} have no arm IK at their pre-grasp, grasp or lift pose"
            + (f" (first: {unreachable[0]})" if unreachable else "")
            + f", {len(blocked)} put the arm within the obstacles' safety distance at the grasp or lift, or at "
              "the pre-grasp for every stand-off")
    turn, g, X_pre, X_grasp, X_lift, q_open, q_pre, standoff = chosen
    # the planner's contact configuration hand_q puts the tip spheres on the surface
    q_contact = np.asarray(g.hand_q, float)
    q_close = np.asarray(g.hand_q_close, float)
    timed = {name: _squeezed(name, q_contact, q_close, squeeze) for name in ("middle", "thumb")}
    q_master = _squeezed("index", q_contact, q_close, squeeze)
    master = allegro_finger("index").point(q_master)
    record = {"runs": runs, "candidates": len(found), "time_s": round(elapsed, 4), "quality": float(g.quality),
              "turn_from_start_deg": round(float(np.degrees(turn)), 1), "passed_over_unreachable": len(unreachable),
              "passed_over_blocked": len(blocked), "standoff_m": standoff}
    return GraspChoice("hfts", X_pre, X_grasp, X_lift, q_open, q_close, master, timed, q_pre, record)


def choose_grasp(scenario, station, kin, *, seed: int = 0) -> GraspChoice:
    """The grasp named by ``scenario.grasp``."""
    if scenario.grasp not in GRASPS:
        raise UnknownNameError("grasp", scenario.grasp, GRASPS)
    return (fingertip_choice if scenario.grasp == "fingertip" else hfts_choice)(scenario, station, kin, seed=seed)

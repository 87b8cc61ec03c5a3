"""The grasp the pipeline executes, planned before the simulation.

* ``fingertip`` (default): the adaptation module's scripted three-fingertip grasp
  (:mod:`drake_grasp.adaptation.grasp`), the grasp the supervisor and the GMM stability
  model were built and trained on.
* ``hfts``: Alg. 1 of the HFTS paper for the target (``drake_grasp.synthesis.planning``:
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
* ``criteria``: the criteria-based planner (Hester et al., docs/criteria.md) on the arm
  (:func:`~drake_grasp.synthesis.criteria_setup.arm_criteria_planner`: palm poses of the arm
  map, the same finger and arm checks), its grasps chosen and executed as HFTS's.

All give a :class:`GraspChoice`; every pose is checked with the arm IK from the scene's
start configuration (UnreachableTargetError otherwise).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_grasp.enclose.allegro_kinematics import allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES
from drake_grasp.errors import PlanningError, UnknownNameError, UnreachableTargetError
from drake_grasp.pipeline.grasp_paths import (STANDOFF_FRACTIONS, check_ik, clear_turn, grasp_poses,
                                              obstacle_clearance, obstacle_margin_fn, path_clearance)

GRASPS = ("fingertip", "hfts", "criteria")


@dc.dataclass
class GraspChoice:
    """A grasp to execute (hand frame H = ``hand_root``; SI units).

    Attributes:
        kind: ``fingertip``, ``hfts`` or ``criteria``.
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
    (:func:`clear_turn`): at the grasp pose the iiwa's wrist (links 5-7) is fixed by the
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
    X_pre, X_lift = grasp_poses(X_grasp, scenario.scene.standoff, scenario.lift_height)
    d = path_clearance(kin, clearance, [X_pre, X_grasp, X_lift], scenario.scene.iiwa_q0, q_open, seed)
    q_nominal = np.asarray(scenario.scene.iiwa_q0, float)
    record = {"planned_obstacle_clearance_m": round(d, 4) if np.isfinite(d) else None, "turn_deg": 0.0,
              "standoff_m": scenario.scene.standoff}
    if clearance is not None and d < c.safety_distance + margin:
        record["unturned_obstacle_clearance_m"] = record["planned_obstacle_clearance_m"]
        found = clear_turn(scenario, kin, clearance, X_grasp, q_open, c.safety_distance + margin, seed)
        if found is not None:
            turn, standoff, X_grasp, q_nominal, d = found
            X_pre, X_lift = grasp_poses(X_grasp, standoff, scenario.lift_height)
            record.update(turn_deg=turn, standoff_m=standoff, planned_obstacle_clearance_m=round(d, 4))
    contacts = fingertip_contacts(station.grasp_object, X_grasp.inverse() @ object_pose(scenario.scene.target),
                                  q_open, HAND_CLOSED)
    record = {"touch": contacts.touch, **record}
    return GraspChoice("fingertip", X_pre, X_grasp, X_lift, q_open, HAND_CLOSED.copy(), contacts.master,
                       {"thumb": contacts.thumb_q}, q_nominal, record)


def _squeezed(name, q_contact, q_close, depth: float):
    """The finger's joints ``depth`` (m, tip travel) from contact toward its closing target."""
    f, sl = allegro_finger(name), FINGER_SLICES[name]
    a, b = q_contact[sl], q_close[sl]
    travel = float(np.linalg.norm(f.point(b) - f.point(a)))
    return a + min(1.0, depth / travel) * (b - a) if travel > 1e-9 else a.copy()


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
        margin = obstacle_margin_fn(scenario, station, q_open)  # ~0.1 s: the hand's shape is the candidate's
        q_ref = g.arm_q if g.arm_q is not None else scenario.scene.iiwa_q0
        for fraction in STANDOFF_FRACTIONS:
            standoff = round(fraction * scenario.scene.standoff, 4)
            X_pre, X_lift = grasp_poses(X_grasp, standoff, scenario.lift_height)
            try:
                q_pre = check_ik(kin, (X_pre, X_grasp, X_lift), q_ref, q_open, seed)[0]
            except UnreachableTargetError as e:
                unreachable.append(str(e))
                break
            if fraction == STANDOFF_FRACTIONS[0]:
                clear = obstacle_clearance(margin, kin, (X_grasp, X_lift), q_pre, q_open)
                if clear < 0.0:
                    blocked.append(round(clear, 4))
                    break
            if obstacle_clearance(margin, kin, (X_pre,), q_pre, q_open) >= 0.0:
                chosen = (turn, g, X_pre, X_grasp, X_lift, q_open, q_pre, standoff)
                break
        else:
            blocked.append("pre-grasp")
        if chosen is not None:
            return chosen
    return None


def hfts_choice(scenario, station, kin, *, seed: int = 0, candidates: int = 8, max_runs: int = 30,
                squeeze: float = 0.001, source: str = "hfts") -> GraspChoice:
    """An HFTS (or, with ``source="criteria"``, a criteria-based) grasp of the target (module docstring).

    Raises:
        PlanningError: no stable, collision-free, reachable grasp in ``max_runs`` runs.
        UnreachableTargetError: every candidate (of up to two batches) was passed over.
    """
    from pydrake.math import RotationMatrix

    from drake_grasp.reach.scene import object_pose
    from drake_grasp.synthesis.planning import attach_arm_map, make_planner, synthesize

    if source == "criteria":
        from drake_grasp.synthesis.criteria_setup import arm_criteria_planner, plan_until_found

        planner, arm_check = arm_criteria_planner(station.grasp_object, station.scenario, kin, seed=seed)
        synthesize = plan_until_found  # same call and (result, runs, seconds) as HFTS's synthesize
    else:
        planner = make_planner(station.grasp_object, scenario=station.scenario, progress=True, seed=seed)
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
        who = "HFTS" if source == "hfts" else "the criteria planner"
        raise PlanningError(f"{who} found no executable grasp of {station.grasp_object.name} in {runs} runs: {reason}")
    if chosen is None:
        raise UnreachableTargetError(
            f"none of the {len(found)} {source} grasps ({runs} runs) of {station.grasp_object.name} is executable: "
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
    if source == "criteria":
        record["eta_g"] = round(float(g.theta), 5)  # the criteria grasp's theta is η_g (Eq. 21)
    return GraspChoice(source, X_pre, X_grasp, X_lift, q_open, q_close, master, timed, q_pre, record)


def choose_grasp(scenario, station, kin, *, seed: int = 0) -> GraspChoice:
    """The grasp named by ``scenario.grasp``."""
    if scenario.grasp not in GRASPS:
        raise UnknownNameError("grasp", scenario.grasp, GRASPS)
    if scenario.grasp == "fingertip":
        return fingertip_choice(scenario, station, kin, seed=seed)
    return hfts_choice(scenario, station, kin, seed=seed, source=scenario.grasp)

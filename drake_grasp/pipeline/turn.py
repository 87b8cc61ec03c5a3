"""The joint-space turn: a collision-checked joint path to the pre-grasp IK, for palm turns
the reach field and diff IK cannot make (a deviation from the reach paper, docs/pipeline.md).

The reach paper's field steers the palm point and slerps the orientation; the diff IK
follows. For palm orientations ~165 deg from the start (HFTS grasps of bottle1, bottle2,
jug, rivella) the diff IK runs into a joint limit on the way and stalls 16-19 cm and
86-96 deg short. So when the pre-grasp's palm is turned more than a threshold from the
start, :func:`plan_joint_move` solves the arm IK of the pre-grasp pose over the iiwa's
self-motion (a grid of joint 3), orders the solutions by the time a straight joint-space
move from the current joints takes (the largest joint travel over its velocity limit:
"nearest the current joints"), and takes the first one whose straight joint path keeps the
safety distances to the obstacles, the target and the table at configurations sampled every
``max_step`` rad, and from which the approach and the lift have continuous IK paths (an
RRT-Connect path when no straight one is clear). The arm follows that path in joint space
(:class:`JointMove`, minimum jerk per segment), then the field takes over for the
remaining translation with the orientation held.

Pure numpy + the kinematics / clearance objects; the move is played by the diff IK
(:class:`~drake_grasp.reach.diff_ik.PalmDiffIK`'s ``joint_move`` option and input).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_grasp.errors import UnreachableTargetError
from drake_grasp.pipeline.joint_path import JointMove, move_duration, path_margin, rrt_connect, shortcut

__all__ = ["JointMove", "move_duration", "path_margin", "rrt_connect", "shortcut", "ik_solutions",
           "ik_path_continuous", "plan_joint_move", "scene_margin_fn", "table_obstacle", "plan_turn"]

JOINT3_GRID = tuple(np.round(np.arange(-2.8, 2.81, 0.4), 2))  # rad, samples of the iiwa's self-motion


def palm_turn_deg(R_from, R_to) -> float:
    """Angle (deg) between two RotationMatrix orientations."""
    return float(np.degrees(R_from.InvertAndCompose(R_to).ToAngleAxis().angle()))


def ik_solutions(kin, X, q_ref, hand_q, *, joint3_grid=JOINT3_GRID, tol: float = 1e-3, random_starts: int = 0,
                 seed: int = 0) -> list[np.ndarray]:
    """Distinct arm IK solutions (7, rad) of palm pose X: one per joint-3 grid value (the solver
    seeded at ``q_ref`` with joint 3 set, and at ``random_starts`` random configurations drawn
    from ``seed``), plus the free solution nearest ``q_ref``."""
    out = []
    rng = np.random.default_rng(seed)
    starts = [np.asarray(q_ref, float)] + [rng.uniform(0.9 * kin.lower[:7], 0.9 * kin.upper[:7])
                                           for _ in range(random_starts)]
    seeds = [(None, starts[0])]
    for j3 in joint3_grid:
        for start in starts:
            s = start.copy()
            s[2] = j3
            seeds.append(({2: float(j3)}, s))
    for fixed, s in seeds:
        try:
            q = kin.palm_ik(X, s, hand_q, fixed=fixed)
        except UnreachableTargetError:
            continue
        if all(np.max(np.abs(q - p)) > tol for p in out):
            out.append(q)
    return out


def ik_path_continuous(kin, q_from, poses, hand_q, samples: int = 8, max_jump: float = 0.5,
                       margin_fn=None) -> bool:
    """Whether IK solutions seeded one from the other along the straight lines between ``poses``
    (orientation of the first) exist without a joint jumping more than ``max_jump`` rad (and, with
    ``margin_fn``, with ``margin_fn(q) >= 0`` at each)."""
    from pydrake.math import RigidTransform

    q = np.asarray(q_from, float)
    R = poses[0].rotation()
    for X0, X1 in zip(poses[:-1], poses[1:]):
        for u in np.linspace(0.0, 1.0, samples + 1)[1:]:
            X = RigidTransform(R, (1 - u) * X0.translation() + u * X1.translation())
            try:
                q_next = kin.palm_ik(X, q, hand_q)
            except UnreachableTargetError:
                return False
            if np.max(np.abs(q_next - q)) > max_jump:
                return False
            if margin_fn is not None and margin_fn(q_next) < 0.0:
                return False
            q = q_next
    return True


def plan_joint_move(kin, margin_fn, q0, X_goal, hand_q, *, v_max, a_max, follow=(), follow_margin_fn=None,
                    seed: int = 0, max_step: float = 0.05, joint3_grid=JOINT3_GRID, max_goals: int = 3,
                    limit_margin: float = 0.05, record_out: dict | None = None) -> JointMove | None:
    """The joint move of the module docstring, or None when no IK solution of ``X_goal`` gets a
    clear path.

    The IK solutions of ``X_goal``, ranked by straight-move time from ``q0``, are screened in
    that order until ``max_goals`` pass (clear at the end, continuous IK along ``follow``,
    clear of the obstacles if any is); of those, the first whose straight joint path is clear
    is taken; if none is, an RRT-Connect path (shortcut) to the nearest one is.

    Args:
        kin: RobotKinematics.
        margin_fn: q (7) → smallest robot distance minus safety distance (m) over obstacles,
            target and table (:func:`scene_margin_fn`); a path is clear where it is >= 0 at
            every sample (every ``max_step`` rad).
        q0: the arm's start configuration (7, rad).
        X_goal: the palm pose to move to (the pre-grasp or a via pose with its orientation).
        follow: palm poses that must have a continuous IK path from the goal (the pre-grasp,
            approach and lift poses), or empty; with ``follow_margin_fn`` (the obstacles only:
            the hand touches the target there) >= 0 along it if any goal allows.
        v_max, a_max: joint velocity (rad/s, per joint) and acceleration (rad/s^2) limits.
        seed: seed of the IK restarts, the RRT's samples and the shortcuts.
        record_out: a dict that gets the solution count and rejections when None is returned.
    """
    q0 = np.asarray(q0, float)
    rng = np.random.default_rng(seed)
    turn = palm_turn_deg(kin.palm_pose(q0, hand_q).rotation(), X_goal.rotation())
    solutions = ik_solutions(kin, X_goal, q0, hand_q, joint3_grid=joint3_grid, random_starts=2, seed=seed)
    ranked = sorted(solutions, key=lambda q: move_duration(q0, q, v_max, a_max))
    goals, unclear, tried = [], [], []
    for q in ranked:
        if len(goals) >= max_goals:
            break
        end = float(margin_fn(q))
        if end < 0.0:
            tried.append({"time_s": round(move_duration(q0, q, v_max, a_max), 2), "rejected": f"end margin {end:.3f} m"})
        elif follow and not ik_path_continuous(kin, q, [X_goal, *follow], hand_q):
            tried.append({"time_s": round(move_duration(q0, q, v_max, a_max), 2),
                          "rejected": "no continuous IK to the pre-grasp, grasp and lift"})
        elif follow and follow_margin_fn is not None and not ik_path_continuous(
                kin, q, [X_goal, *follow], hand_q, margin_fn=follow_margin_fn):
            unclear.append(q)  # kept as a last resort: the diff IK's dampers and null space may get by
        else:
            goals.append(q)
    follow_clear = bool(goals)
    goals = goals or unclear[:max_goals]
    path, how = None, ""
    for q in goals:
        margin = path_margin(margin_fn, q0, q, max_step)
        if margin >= 0.0:
            path, how = [q0, q], "straight"
            break
        tried.append({"time_s": round(move_duration(q0, q, v_max, a_max), 2),
                      "rejected": f"straight path margin {margin:.3f} m"})
    if path is None:
        lo, hi = kin.lower[:7] + limit_margin, kin.upper[:7] - limit_margin
        for q in goals:
            found = rrt_connect(margin_fn, q0, q, lo, hi, rng, check_step=max_step)
            if found is not None:
                path = shortcut(margin_fn, found, rng, tries=120, check_step=max_step)
                how = f"RRT-Connect, {len(path) - 2} via configurations"
                break
    if path is None:
        if record_out is not None:
            record_out.update(ik_solutions=len(ranked), rejected=tried)
        return None
    waypoints = np.array(path)
    durations = np.array([move_duration(a, b, v_max, a_max) for a, b in zip(waypoints[:-1], waypoints[1:])])
    margin = min(path_margin(margin_fn, a, b, max_step) for a, b in zip(waypoints[:-1], waypoints[1:]))
    reason = (f"palm turn {turn:.0f} deg from the start: joint-space move to the IK solution nearest the "
              f"current joints ({how}, {durations.sum():.2f} s, clear by {1e3 * margin:.0f} mm)")
    record = {"turn_deg": round(turn, 1), "duration_s": round(float(durations.sum()), 3),
              "min_margin_m": round(margin, 4), "ik_solutions": len(ranked), "path": how,
              "waypoints": np.round(waypoints, 4).tolist(), "rejected": tried,
              "approach_lift_ik_clear": follow_clear}
    return JointMove(waypoints, durations, margin, turn, reason, record)


TABLE_HOLE = 0.2  # m: the table slabs leave out |x|, |y| < this around the arm's base (links 0-1 stand there)


def table_obstacle(*, reach: float = 1.5, thickness: float = 0.05, safety_distance: float | None = 0.01):
    """The table top z <= 0 as an ObstacleGeometry of four boxes around the arm's base."""
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform

    from drake_grasp.reach.clearance import ObstacleGeometry

    h, r = TABLE_HOLE, reach
    slabs = [((r - h, 2 * r), ((r + h) / 2, 0.0)), ((r - h, 2 * r), (-(r + h) / 2, 0.0)),
             ((2 * h, r - h), (0.0, (r + h) / 2)), ((2 * h, r - h), (0.0, -(r + h) / 2))]
    shapes = tuple((Box(sx, sy, thickness), RigidTransform([cx, cy, -thickness / 2])) for (sx, sy), (cx, cy) in slabs)
    return ObstacleGeometry("table", shapes, safety_distance)


def scene_margin_fn(scene, station, hand_q, *, influence_distance: float = 0.2, extra: float = 0.0,
                    target: bool = True, table: bool = True):
    """q (7) → smallest (robot distance − safety distance − ``extra``) (m) over the scene's obstacles
    (their ``arm_clearance.safety_distance``), the target (``target_safety_distance``) and the table
    (1 cm), with the hand at ``hand_q``: the clearance the diff IK's dampers keep, checked at one
    configuration. ``target`` / ``table`` False leave those out."""
    from drake_grasp.reach.clearance import ArmClearance, obstacles_from_station

    c = scene.arm_clearance
    body = station.object_body
    obstacles = obstacles_from_station(station, [*station.extra_bodies, *([body] if target else [])],
                                       safety_distance={body.name(): c.target_safety_distance})
    clearance = ArmClearance([*obstacles, *([table_obstacle()] if table else [])], hand_q,
                             model_set=station.scenario.models, influence_distance=influence_distance,
                             safety_distance=c.safety_distance)

    def margin(q) -> float:
        return float(np.min(clearance.distances(q) - clearance.safety)) - extra

    margin.clearance = clearance
    return margin


VIA_HEIGHTS = (0.10, 0.05, 0.0)  # m above the pre-grasp: where the move ends, the field descends the rest
MOVE_VELOCITY_SCALE = 0.8  # of the iiwa's joint velocity limits
MOVE_ACCELERATION = 10.0  # rad/s^2, the diff IK's limit
MOVE_EXTRA_MARGIN = 0.005  # m beyond the safety distances along the move (the PD lags the command by ~0.01 rad)


def plan_turn(scenario, station, kin, grasp, *, seed: int = 0):
    """(JointMove or None, record) for the grasp's pre-grasp (module docstring).

    No move when the palm turn from the scene's start to the pre-grasp orientation is at most
    ``scenario.turn_threshold_deg``. Otherwise the move ends at a via pose with the pre-grasp
    orientation ``VIA_HEIGHTS`` above the pre-grasp (the first height with a clear path from
    whose end the IK path down to the pre-grasp, the approach and the lift is continuous and
    clear of the obstacles; failing that, the first with a continuous one); the field then
    descends to the pre-grasp with the orientation held. None with the reason in the record
    when no height works (the field and diff IK then try the turn, as without this module).
    """
    import time

    from pydrake.math import RigidTransform

    cpu = time.process_time()
    q0 = np.asarray(scenario.scene.iiwa_q0, float)
    turn = palm_turn_deg(kin.palm_pose(q0, grasp.q_open).rotation(), grasp.X_pre.rotation())
    record = {"turn_deg": round(turn, 1), "threshold_deg": scenario.turn_threshold_deg, "joint_space": False}
    if turn <= scenario.turn_threshold_deg:
        return None, record
    margin_fn = scene_margin_fn(scenario.scene, station, grasp.q_open, extra=MOVE_EXTRA_MARGIN)
    follow_fn = scene_margin_fn(scenario.scene, station, grasp.q_open, target=False, table=False)
    v_max = MOVE_VELOCITY_SCALE * kin.plant.GetVelocityUpperLimits()[:7]
    follow = (grasp.X_pre, grasp.X_grasp, grasp.X_lift)
    failed, fallback = {}, None
    for h in VIA_HEIGHTS:
        failed[h] = {}
        X_via = RigidTransform(grasp.X_pre.rotation(), grasp.X_pre.translation() + [0.0, 0.0, h])
        move = plan_joint_move(kin, margin_fn, q0, X_via, grasp.q_open, v_max=v_max, a_max=MOVE_ACCELERATION,
                               follow=follow[1:] if h == 0.0 else follow, follow_margin_fn=follow_fn, seed=seed,
                               record_out=failed[h])
        if move is not None and move.record["approach_lift_ik_clear"]:
            fallback = (h, move)
            break
        if move is not None:  # its descent/approach/lift IK passes an obstacle too close
            fallback = fallback or (h, move)
            failed[h] = {"approach_lift_ik_clear": False}
    if fallback is not None:
        h, move = fallback
        record.update(joint_space=True, via_height_m=h, **move.record, plan_cpu_s=round(time.process_time() - cpu, 3))
        if any(failed.values()):
            record["failed"] = {f"{k:g}": v for k, v in failed.items() if v}
        return dc.replace(move, reason=f"{move.reason}; via {100 * h:.0f} cm above the pre-grasp"), record
    record["reason"] = "no IK solution of the pre-grasp (or 5-10 cm above it) has a clear joint path"
    record["failed"] = {f"{h:g}": v for h, v in failed.items()}
    record["plan_cpu_s"] = round(time.process_time() - cpu, 3)
    return None, record

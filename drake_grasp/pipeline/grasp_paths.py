"""Arm IK and obstacle-clearance checks of the palm poses a pipeline grasp passes through
(pre-grasp stand-off, grasp, lift), used by :mod:`drake_grasp.pipeline.grasps` before the
simulation.

* :func:`grasp_poses`, :func:`check_ik`: the pre-grasp and lift poses of a grasp pose, and
  IK solutions along them.
* :func:`path_clearance`, :func:`ik_path_clearance`, :func:`clearest_ik`: the arm's
  smallest distance to the obstacles at IK solutions along straight palm paths.
* :func:`clear_turn`: the scripted grasp turned about the target's axis and/or with a
  shorter stand-off until its approach and lift keep the obstacles' safety distance
  (the iiwa's wrist is fixed by the palm pose, so only another palm pose moves it).
* :func:`obstacle_margin_fn`, :func:`obstacle_clearance`: whether a pose is blocked for
  every IK solution over the arm's self-motion (HFTS candidates).
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import UnreachableTargetError

__all__ = ["STANDOFF_FRACTIONS", "TURNS_DEG", "check_ik", "clear_turn", "clearest_ik", "grasp_poses",
           "ik_path_clearance", "obstacle_clearance", "obstacle_margin_fn", "path_clearance", "pose_ik"]


def grasp_poses(X_grasp, standoff: float, lift_height: float):
    from pydrake.math import RigidTransform

    R = X_grasp.rotation()
    X_pre = RigidTransform(R, X_grasp.translation() - standoff * R.col(0))
    X_lift = RigidTransform(R, X_grasp.translation() + [0.0, 0.0, lift_height])
    return X_pre, X_lift


def check_ik(kin, poses, q0, hand_q, seed) -> list[np.ndarray]:
    q, out = np.asarray(q0, float), []
    for X in poses:
        q = kin.palm_ik(X, q, hand_q, restarts=8, seed=seed)
        out.append(q)
    return out


def path_clearance(kin, clearance, poses, q0, hand_q, seed, samples: int = 4) -> float:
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


TURNS_DEG = (0.0, 10.0, -10.0, 20.0, -20.0, 30.0, -30.0)  # about the target's vertical axis
STANDOFF_FRACTIONS = (1.0, 5 / 6, 2 / 3)  # of the scene's stand-off (0.12 m: 12, 10, 8 cm)


def pose_ik(kin, X, q_seed, hand_q, joint3=None):
    """Arm IK at X near q_seed (joint 3 fixed when given), or None; one solver start."""
    try:
        return kin.palm_ik(X, q_seed, hand_q, fixed=None if joint3 is None else {2: joint3})
    except UnreachableTargetError:
        return None


def clearest_ik(kin, clearance, X, q0, hand_q, seed, starts: int = 3):
    """Of IK solutions at X over a grid of joint 3 (the iiwa's self-motion, roughly), the one with
    the largest obstacle clearance (ties: nearest ``q0``); (q, clearance) or (None, -inf)."""
    rng = np.random.default_rng(seed)
    seeds = [np.asarray(q0, float)] + [rng.uniform(0.9 * kin.lower[:7], 0.9 * kin.upper[:7]) for _ in range(starts)]
    best, best_score, best_d = None, -np.inf, -np.inf
    for joint3 in np.arange(-2.8, 2.81, 0.2):
        for s in seeds:
            s = s.copy()
            s[2] = joint3
            q = pose_ik(kin, X, s, hand_q, joint3)
            if q is None:
                continue
            d = float(np.min(clearance.distances(q)))
            score = d - 1e-3 * float(np.linalg.norm(q - q0))
            if score > best_score:
                best, best_score, best_d = q, score, d
    return best, best_d


def ik_path_clearance(kin, clearance, q_from, X0, X1, hand_q, samples: int = 12) -> float:
    """Smallest obstacle clearance (m) along IK solutions seeded one from the other on the straight
    line X0 → X1 (orientation of X0); -inf if a step fails or jumps (> 0.5 rad in a joint)."""
    from pydrake.math import RigidTransform

    q, worst = np.asarray(q_from, float), np.inf
    for u in np.linspace(0.0, 1.0, samples + 1):
        X = RigidTransform(X0.rotation(), (1 - u) * X0.translation() + u * X1.translation())
        q_next = pose_ik(kin, X, q, hand_q)
        if q_next is None or np.max(np.abs(q_next - q)) > 0.5:
            return -np.inf
        q = q_next
        worst = min(worst, float(np.min(clearance.distances(q))))
    return worst


def clear_turn(scenario, kin, clearance, X_grasp, hand_q, required: float, seed: int):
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
        q_g, d_g = clearest_ik(kin, clearance, X_g, q0, hand_q, seed)
        if q_g is None or d_g < required:
            continue
        _, X_lift = grasp_poses(X_g, scenario.scene.standoff, scenario.lift_height)
        d_lift = ik_path_clearance(kin, clearance, q_g, X_g, X_lift, hand_q)
        if d_lift < required:
            continue
        for fraction in STANDOFF_FRACTIONS:
            standoff = round(fraction * scenario.scene.standoff, 4)
            X_pre, _ = grasp_poses(X_g, standoff, scenario.lift_height)
            d_app = ik_path_clearance(kin, clearance, q_g, X_g, X_pre, hand_q)
            if d_app >= required:
                return turn, standoff, X_g, q_g, min(d_g, d_lift, d_app)
    return None


def obstacle_margin_fn(scenario, station, hand_q):
    """q → smallest (robot distance − safety distance) (m) to the obstacles (not the target or the
    table), or None without obstacles or dampers."""
    from drake_grasp.pipeline.turn import scene_margin_fn

    if not station.extra_bodies or not scenario.scene.arm_clearance.enabled:
        return None
    return scene_margin_fn(scenario.scene, station, hand_q, target=False, table=False)


def obstacle_clearance(margin, kin, poses, q_ref, hand_q) -> float:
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

"""Fingers whose rows of an enclose plan are replaced after planning.

Only the master's path is always kept from :func:`~.hand_plan.plan_enclose`. A finger can
instead be *held* (it keeps its measured configuration) or *timed* (it moves
joint-linearly to a given configuration, timed by the master's path fraction, so that
it arrives with the master at the same vanishing speed ``(1 - t/T)^p``). The planner
still needs a start for a replaced slave whose coupled path must exist: middle and ring
start like the finger before them (:func:`stand_in_start`).

Pure numpy; :class:`~.system.EncloseKnotPlanner` uses it with its ``held_fingers`` and
``timed_fingers`` options.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.enclose.allegro_kinematics import allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES, MASTER
from drake_grasp.errors import InvalidInputError

REPLACEABLE = ("middle", "ring", "thumb")


def check_replaced(held, timed) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    """``held`` (finger names) and ``timed`` (``{finger: configuration (4, rad)}``) checked.

    Raises:
        InvalidInputError: an unknown or master finger, a finger in both, or a
            configuration that is not 4 finite angles.
    """
    held = tuple(held)
    timed = {name: np.asarray(q, float) for name, q in (timed or {}).items()}
    for name in (*held, *timed):
        if name not in REPLACEABLE:
            raise InvalidInputError(f"replaced finger {name!r}: valid: {', '.join(REPLACEABLE)} "
                                    f"(the master, {MASTER}, is always planned)")
    if set(held) & set(timed):
        raise InvalidInputError(f"fingers {sorted(set(held) & set(timed))} are both held and timed")
    for name, q in timed.items():
        if q.shape != (4,) or not np.isfinite(q).all():
            raise InvalidInputError(f"timed finger {name!r}: need 4 finite joint angles (rad), got {q}")
    return held, timed


def stand_in_start(hand_q, replaced) -> np.ndarray:
    """The planner's start: ``hand_q`` (16, rad) with each replaced middle or ring started
    like the finger before it (index → middle → ring), so that its parallel path exists."""
    start = np.asarray(hand_q, float).copy()
    if "middle" in replaced:
        start[FINGER_SLICES["middle"]] = start[FINGER_SLICES["index"]]
    if "ring" in replaced:
        start[FINGER_SLICES["ring"]] = start[FINGER_SLICES["middle"]]
    return start


def master_path_fraction(plan) -> np.ndarray:
    """Per trajectory sample of a :class:`~.hand_plan.HandPlan`, the fraction of the
    master's tip path covered (0 → 1)."""
    finger, sl = allegro_finger(MASTER), FINGER_SLICES[MASTER]
    tips = np.array([finger.point(q[sl]) for q in plan.trajectory.positions])
    length = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(tips, axis=0), axis=1))]
    return length / length[-1] if length[-1] > 0 else np.ones(len(length))


def replace_rows(plan, hand_q, held, timed) -> np.ndarray:
    """The plan's positions (samples, 16) with the held fingers at ``hand_q`` and each timed
    finger on its joint-linear path from ``hand_q`` to its target, timed by
    :func:`master_path_fraction`."""
    hand_q = np.asarray(hand_q, float)
    q = plan.trajectory.positions.copy()
    for name in held:
        q[:, FINGER_SLICES[name]] = hand_q[FINGER_SLICES[name]]
    phi = master_path_fraction(plan)[:, None]
    for name, target in timed.items():
        sl = FINGER_SLICES[name]
        q[:, sl] = hand_q[sl] + phi * (target - hand_q[sl])
    return q

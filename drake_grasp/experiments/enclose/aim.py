"""Where the master aims: the contact at the first touch along its planned path, and the
direction in which the path arrives."""

from __future__ import annotations

import numpy as np

from drake_grasp.enclose.allegro_kinematics import allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES, MASTER, plan_enclose
from drake_grasp.errors import PlanningError
from drake_grasp.experiments.enclose.geometry import first_touch
from drake_grasp.experiments.enclose.params import ARRIVAL_LENGTH, MIN_DEPTH, OPEN_HAND, SQUEEZE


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
        k, q_touch = first_touch(distance, path, distance.master_distance)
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


def chord_cosine(master, q, normal, approach: float) -> float:
    """Cosine between the outward surface normal and the chord from the contact at ``q``
    to the master's start ``approach`` away (opened toward the open hand, as in
    :func:`_starts`): 1 for a head-on arrival. The minimum-momentum path runs close to
    this chord (the exact Newton flow is the straight line in task space); the tangent of
    the opening at ``q`` can point along the surface while the chord does not."""
    q_open = OPEN_HAND[FINGER_SLICES[MASTER]]
    tip = master.point(q)
    lo_s, hi_s = 0.0, 1.0
    for _ in range(30):
        s = 0.5 * (lo_s + hi_s)
        lo_s, hi_s = (s, hi_s) if np.linalg.norm(master.point(q + s * (q_open - q)) - tip) < approach else (lo_s, s)
    d = master.point(q + hi_s * (q_open - q)) - tip
    return float(d @ normal / max(np.linalg.norm(d), 1e-12))


def arrival_cosine(master, knots, contact, normal, length: float = ARRIVAL_LENGTH) -> float:
    """Cosine between the outward surface ``normal`` and the master's arrival: the chord
    from the first knot within ``length`` (m) of the ``contact`` to the contact (1: head-on)."""
    tips = np.array([master.point(q) for q in knots])
    far = np.linalg.norm(tips - contact, axis=1) > length
    k = int(np.flatnonzero(far)[-1]) + 1 if far.any() else 0
    d = tips[k] - contact if k < len(tips) - 1 else tips[0] - contact
    return float(d @ normal / max(np.linalg.norm(d), 1e-12))

"""Realisation of a criteria grasp at its fixed palm pose: the hand configuration and the checks.

The three fingers' IK solutions at contact (from the accessible points) make the hand
configuration; the grasp then passes the same checks as an HFTS candidate
(:meth:`~drake_grasp.synthesis.realise.Realiser.realise_with`): the whole hand against the
object and the table (:class:`~drake_grasp.synthesis.hand_collision.HandCollisionChecker`), the
opened (fingertips ``open_distance`` back along n) and closing (``squeeze_distance`` past the
contact) configurations by :func:`~drake_grasp.synthesis.grasp_pose.refine_fingers`, crossed
fingers at contact and opened (the planner's finger check), the open-hand approach along the
palm normal, and the caller's arm check. Distances are HFTS's :class:`PlannerSettings` defaults.

:func:`grasp_properties`: JTR (§4) and vtr(G_h) (Eq. 20) of any realised three-finger grasp (an
HFTS or random planner's too), from its contacts, normals, hand configuration and palm pose.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.models.allegro import GRASP_FINGERS, JOINT_SLICES
from drake_grasp.models.allegro_fk import fingers_state, hand_q_from_fingers
from drake_grasp.synthesis.criteria_grid import contact_jacobians
from drake_grasp.synthesis.criteria_quality import (grasp_matrix, joint_torque_ratio, unit_force_wrenches,
                                                    vtr_grasp_matrix)
from drake_grasp.synthesis.criteria_transmission import twist_ellipsoid
from drake_grasp.synthesis.grasp_pose import contact_targets, refine_fingers
from drake_grasp.synthesis.hand_collision import hand_boxes
from drake_grasp.synthesis.planner_settings import PlannerSettings
from drake_grasp.synthesis.quality import epsilon
from drake_grasp.synthesis.realise import ARM_REASON, GraspCandidate
from drake_grasp.synthesis.reachability import tangent_adaptability

__all__ = ["grasp_properties", "realise_fixed_palm"]

_HFTS = PlannerSettings()


def realise_fixed_palm(planner, setup, triple, values, arm_check=None):
    """(GraspCandidate, "ok") for accessible positions ``triple`` (3,) at ``setup``'s palm pose, or (None, why)."""
    s = _HFTS
    R_OH, p_OH = setup.palm.R_OH, setup.palm.p_OH
    pts, nrm = planner.contacts(setup, np.asarray(triple)[None])
    pts, nrm = pts[0], nrm[0]
    q12 = np.concatenate([setup.access[f].q[triple[i]] for i, f in enumerate(GRASP_FINGERS)])
    hand_q = hand_q_from_fingers(q12)
    col = planner.checker.check(R_OH, p_OH, hand_q)
    if not col["object_clear"]:
        return None, f"hand collides with the object ({1000 * col['penetration']:.1f} mm)"
    if not col["table_clear"]:
        return None, f"hand below the table (lowest point {1000 * col['lowest']:.0f} mm)"
    to_H = lambda x: (x - p_OH) @ R_OH  # noqa: E731 (object frame -> hand frame)
    targets = contact_targets(pts, nrm)
    inward_H = -nrm @ R_OH
    both = refine_fingers(q12, np.stack([to_H(targets + s.open_distance * nrm), to_H(targets - s.squeeze_distance * nrm)]),
                          np.stack([inward_H, inward_H]))
    q_open, q_close = hand_q_from_fingers(both.q[0]), hand_q_from_fingers(both.q[1])
    if not (np.all(np.isfinite(q_open)) and np.all(np.isfinite(q_close))):
        return None, "the open/close finger refinement diverged (non-finite joints)"
    if planner.finger_check is not None:
        for label, q in (("at contact", hand_q), ("in the opened hand", q_open)):
            depth, pair = planner.finger_check(q)
            if depth > s.max_finger_overlap:
                return None, f"fingers cross {label} ({1000 * depth:.1f} mm, {pair})"
    path = p_OH - np.array([1.0, 0.5, 0.0])[:, None] * s.approach_distance * R_OH[:, 0]
    c = planner.checker.check(R_OH, path, q_open, contact_fingers=(), boxes=hand_boxes(q_open))
    if not (c["object_clear"] and c["table_clear"]):
        return None, "the approach with the open hand collides"
    centres, pads, jac, _ = fingers_state(q12)
    errors = [setup.access[f].position_error[triple[i]] for i, f in enumerate(GRASP_FINGERS)]
    pad_angles = [setup.access[f].pad_angle[triple[i]] for i, f in enumerate(GRASP_FINGERS)]
    eps = float(epsilon(pts, nrm, mu=s.mu, num_edges=s.num_edges, center=planner.center))
    cand = GraspCandidate(contacts=pts, normals=nrm, hand_q=hand_q, hand_q_open=q_open, hand_q_close=q_close,
                          R_OH=R_OH, p_OH=p_OH, quality=eps, residual=float(max(errors)),
                          theta=float(values["eta_g"][0]), adaptability=float(tangent_adaptability(jac, pads).sum()),
                          position_error=float(max(errors)), pad_angle=float(max(pad_angles)))
    if arm_check is not None:
        arm_q = arm_check(cand)
        if arm_q is None:
            return None, f"{ARM_REASON} (iiwa IK failed)"
        cand.arm_q = np.asarray(arm_q, float)
    return cand, "ok"


def grasp_properties(points, normals, hand_q, R_OH, *, center, settings) -> dict:
    """{"JTR", "vtr_Gh"} of a grasp: contacts and outward normals (3, 3) in O (m, finger order
    thumb, index, middle), the 16 hand joint angles at contact (rad), the palm rotation R_OH, the
    object's centre (m) and a :class:`~drake_grasp.synthesis.criteria_planner.CriteriaSettings`."""
    points, normals, hand_q = np.asarray(points, float), np.asarray(normals, float), np.asarray(hand_q, float)
    jac = np.stack([contact_jacobians(f, hand_q[JOINT_SLICES[f]][None], np.asarray(R_OH, float), normals[i][None])[1][0]
                    for i, f in enumerate(GRASP_FINGERS)])
    U, d = twist_ellipsoid(settings.delta)
    task = unit_force_wrenches() if settings.task_wrenches is None else settings.task_wrenches
    jtr = joint_torque_ratio(points, normals, jac, settings.tau_max, task, mu=settings.mu,
                             num_edges=settings.num_edges, center=center)
    Gh = grasp_matrix(points, jac, center=center, length=settings.length_scale)
    return {"JTR": float(jtr), "vtr_Gh": float(vtr_grasp_matrix(Gh, U[:, int(np.argmax(d))]))}

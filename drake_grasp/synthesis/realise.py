"""The realisation step of HFTS: a level-0 contact triple -> a concrete, checked grasp.

After each descent of Alg. 1 (:mod:`drake_grasp.synthesis.hfts_planner`), the level-0
nodes visited are ranked by (θ, A); the best few with Q > 0 and R <= ``max_residual``
are tried in turn (``realize_attempts`` per descent), skipping triples within
``diversity`` of one that already failed (:meth:`Realiser.best_of`). For one triple
(:meth:`Realiser.realise`): the best ``table_alternatives`` table configurations by the
exact reachability lookup (:meth:`~drake_grasp.synthesis.reachability.ReachabilityTable.alternatives`)
are tried in lookup order (:meth:`Realiser.realise_with`):

1. Kabsch palm pose that puts the table configuration's fingertips on the contacts, then
   the per-finger refinement of pose and joints (:mod:`drake_grasp.synthesis.grasp_pose`);
   rejected when it diverges, misses a contact by more than ``max_position_error`` or
   touches off the pad (``max_pad_angle``);
2. hand-vs-object and hand-vs-table check at the grasp pose
   (:mod:`drake_grasp.synthesis.hand_collision`);
3. the opened (``open_distance``) and closed (``squeeze_distance``) hand configurations;
4. with a finger check attached (:meth:`~drake_grasp.synthesis.hfts_planner.HFTSPlanner.set_finger_check`,
   e.g. by :func:`drake_grasp.synthesis.planning.make_planner`): no two fingers
   interpenetrating by more than ``max_finger_overlap`` at contact or in the opened hand;
5. the approach with the opened hand (at 1, 0.5 and 0 times ``approach_distance``) clear
   of object and table;
6. an optional ``arm_check`` supplied by the caller (the iiwa IK:
   :meth:`~drake_grasp.synthesis.arm_reach.ArmReach.check` or
   :func:`drake_grasp.synthesis.planning.arm_checker`); when it fails, the triple's next
   table configurations are tried too (up to 1 + ``arm_alternatives`` arm checks per triple).

Every rejection has a reason (the text before " (" is the key counted in the planner's
``rejections``); the last one is the run's failure reason.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable

import numpy as np

from drake_grasp.models.allegro_fk import hand_q_from_fingers
from drake_grasp.synthesis.grasp_pose import contact_targets, kabsch, refine_fingers, refine_grasp
from drake_grasp.synthesis.hand_collision import hand_boxes

__all__ = ["ARM_REASON", "NO_GRASP_REASON", "GraspCandidate", "Realiser"]

NO_GRASP_REASON = "no force-closure, reachable level-0 grasp found"
ARM_REASON = "the arm cannot reach the palm pose"


@dataclasses.dataclass
class GraspCandidate:
    """A realised grasp: contacts, hand configuration and palm pose in the object frame."""

    contacts: np.ndarray  # (3, 3) m, thumb/index/middle, object frame
    normals: np.ndarray  # (3, 3) outward unit normals
    hand_q: np.ndarray  # (16,) rad, at contact
    hand_q_open: np.ndarray  # (16,) rad, fingertips retreated along n (approach)
    hand_q_close: np.ndarray  # (16,) rad, targets past contact (squeeze)
    R_OH: np.ndarray  # (3, 3)
    p_OH: np.ndarray  # (3,) m
    quality: float
    residual: float
    theta: float
    adaptability: float
    position_error: float  # m, worst fingertip after refinement
    pad_angle: float  # rad, worst pad misalignment
    arm_q: np.ndarray | None = None


class Realiser:
    """The realisation of one run: tries candidates, remembers the triples tried and failed.

    Args:
        table: the reachability table (configurations, fingertip centres, adaptability).
        checker: a :class:`~drake_grasp.synthesis.hand_collision.HandCollisionChecker` of the object.
        settings: the planner's :class:`~drake_grasp.synthesis.hfts_planner.PlannerSettings`.
        finger_check: ``overlap(hand_q) -> (depth m, label)`` or None (no finger check).
        arm_check: ``arm_check(candidate) -> arm joint angles | None`` or None (no arm check).
        rejections: the dict counting rejections by reason key (updated in place).

    After :meth:`best_of`, ``reason`` is the last rejection's reason (or
    :data:`NO_GRASP_REASON`) and ``any_clear`` says whether a candidate passed every
    check before the arm check.
    """

    def __init__(self, table, checker, settings, *,
                 finger_check: Callable[[np.ndarray], tuple[float, str]] | None = None,
                 arm_check: Callable[[GraspCandidate], np.ndarray | None] | None = None,
                 rejections: dict[str, int] | None = None):
        self.table, self.checker, self.settings = table, checker, settings
        self.finger_check, self.arm_check = finger_check, arm_check
        self.rejections = {} if rejections is None else rejections
        self.tried: set = set()
        self.failed: list[np.ndarray] = []
        self.reason = NO_GRASP_REASON
        self.any_clear = False

    def _reject(self, reason: str, key: str, pts: np.ndarray) -> None:
        self.reason = reason
        self.rejections[key] = self.rejections.get(key, 0) + 1
        self.failed.append(pts)

    def best_of(self, ranked: Iterable[tuple[object, np.ndarray]],
                contacts: Callable[[object], tuple[np.ndarray, np.ndarray]]) -> GraspCandidate | None:
        """The first realisable grasp of ``ranked`` (node, value row) pairs, best first, or None.

        ``contacts(node)`` gives the node's (points, normals); value rows are the planner's
        (θ, w θ, A, table index, Q, R). At most ``realize_attempts`` nodes are tried.
        """
        s = self.settings
        attempts = 0
        for node, val in ranked:
            if attempts >= s.realize_attempts:
                break
            if node in self.tried or not (val[4] > 0 and val[5] <= s.max_residual):
                continue
            pts, nrm = contacts(node)
            if any(np.abs(pts - f).max() < s.diversity for f in self.failed):
                continue  # next to a triple that failed: it would most likely fail the same way
            self.tried.add(node)
            attempts += 1
            cand, why = self.realise(pts, nrm, float(val[4]))
            if cand is None:
                self._reject(why, why.split(" (")[0], pts)
                continue
            self.any_clear = True
            return cand
        return None

    def realise(self, pts: np.ndarray, nrm: np.ndarray, quality: float) -> tuple[GraspCandidate | None, str]:
        """Try the triple's table configurations in lookup order; the first that passes every
        check, the arm check included, wins (with ``arm_q`` set).

        At most ``table_alternatives`` configurations may fail realisation; one that is
        realised but fails the arm check does not count against that: up to 1 +
        ``arm_alternatives`` arm checks per triple (another configuration puts the palm
        elsewhere; 0: the first arm failure ends the triple).
        """
        s = self.settings
        indices, residuals = self.table.alternatives(pts, nrm, s.table_alternatives + s.arm_alternatives)
        why = "no table configuration within max_residual"
        misses = arm_misses = 0
        for idx, res in zip(indices, residuals):
            if res > s.max_residual:
                break
            cand, why = self.realise_with(pts, nrm, int(idx), float(res), quality)
            if cand is None:
                misses += 1
                if misses >= s.table_alternatives:
                    break
                continue
            self.any_clear = True
            if self.arm_check is None:
                return cand, why
            arm_q = self.arm_check(cand)
            if arm_q is not None:
                cand.arm_q = np.asarray(arm_q, float)
                return cand, why
            why = f"{ARM_REASON} (iiwa IK failed)"
            arm_misses += 1
            if arm_misses > s.arm_alternatives:
                break
        return None, why

    def realise_with(self, pts: np.ndarray, nrm: np.ndarray, idx: int, residual: float,
                     quality: float) -> tuple[GraspCandidate | None, str]:
        """The grasp of contacts ``pts`` (normals ``nrm``) from table configuration ``idx``, or (None, why)."""
        s = self.settings
        targets_O = contact_targets(pts, nrm)
        R_OH, p_OH = kabsch(self.table.centres[idx], targets_O)
        fit = refine_grasp(self.table.q[idx], R_OH, p_OH, targets_O, -nrm)
        R_OH, p_OH = fit.R_OH, fit.p_OH
        to_H = lambda x: (x - p_OH) @ R_OH  # noqa: E731 (object frame -> hand frame)
        inward_H = -nrm @ R_OH
        if not (np.all(np.isfinite(fit.q)) and np.all(np.isfinite(fit.R_OH)) and np.all(np.isfinite(fit.p_OH))):
            return None, "the palm pose refinement diverged (non-finite pose)"  # never hand a NaN on
        if not fit.position_error.max() <= s.max_position_error:
            return None, f"fingertips cannot reach the contacts (error {1000 * fit.position_error.max():.1f} mm)"
        if not fit.pad_angle.max() <= s.max_pad_angle:
            return None, f"a contact would be made off the fingertip pad ({np.degrees(fit.pad_angle.max()):.0f} deg)"
        hand_q = hand_q_from_fingers(fit.q)
        col = self.checker.check(R_OH, p_OH, hand_q)
        if not col["object_clear"]:
            return None, f"hand collides with the object ({1000 * col['penetration']:.1f} mm)"
        if not col["table_clear"]:
            return None, f"hand below the table (lowest point {1000 * col['lowest']:.0f} mm)"
        both = refine_fingers(fit.q, np.stack([to_H(targets_O + s.open_distance * nrm),
                                               to_H(targets_O - s.squeeze_distance * nrm)]),
                              np.stack([inward_H, inward_H]))  # opened, closed in one batch
        q_open, q_closed = hand_q_from_fingers(both.q[0]), both.q[1]
        if not (np.all(np.isfinite(q_open)) and np.all(np.isfinite(q_closed))):
            return None, "the open/close finger refinement diverged (non-finite joints)"
        if self.finger_check is not None:  # crossed fingers: at contact and in the opened hand
            for label, q in (("at contact", hand_q), ("in the opened hand", q_open)):
                depth, pair = self.finger_check(q)
                if depth > s.max_finger_overlap:
                    return None, f"fingers cross {label} ({1000 * depth:.1f} mm, {pair})"
        approach = R_OH[:, 0]  # palm normal x_H in O
        path = p_OH - np.array([1.0, 0.5, 0.0])[:, None] * s.approach_distance * approach  # one pass for all three
        c = self.checker.check(R_OH, path, q_open, contact_fingers=(), boxes=hand_boxes(q_open))
        if not (c["object_clear"] and c["table_clear"]):
            return None, "the approach with the open hand collides"
        return GraspCandidate(
            contacts=pts, normals=nrm, hand_q=hand_q, hand_q_open=q_open, hand_q_close=hand_q_from_fingers(q_closed),
            R_OH=R_OH, p_OH=p_OH, quality=quality, residual=residual, theta=quality - s.alpha * residual,
            adaptability=float(self.table.adaptability[idx]), position_error=float(fit.position_error.max()),
            pad_angle=float(fit.pad_angle.max())), "ok"

"""Alg. 1 of HFTS: surrogate-based stochastic hill climbing in Λ_Φ, then a realisable hand pose.

Per run (``plan(rng)``):

1. Start at a random node of the level below the root (the root level has one node,
   so Alg. 1's line 3 "random from (Λ_Φ)_{l-1}" is taken one level down: the 20
   partitions).
2. On every level, ``max_iter`` iterations of stochastic hill climbing: propose
   ``proposals`` random same-level neighbours (Eq. 8), evaluate them in one batched call
   (Ferrari–Canny Q and reachability lookup T), take the best by w θ and switch to it
   with the probability of Eq. 16,
   Pr(g, g') = 1 / (1 + exp((w_g θ(g) − w_g' θ(g')) / ζ)),
   θ = Q − α R (Eq. 15, α in 1/m, R in m), w the node penalty (Eq. 7). Adaptability
   (Eq. 14) is the second priority: the lookup returns the most adaptable of the
   near-equal matches, and it breaks ties between proposals. The batch of proposals
   is our change to the paper's one-neighbour step: one numpy call for eight
   neighbours costs about twice one call for one. ``stop_theta`` is stopCondition
   (θ(g) >= stop_theta ends the level early).
3. Move to a random child (line 5) and repeat down to level 0 (single fingertip units).
4. Realise: the level-0 nodes visited are ranked by (θ, A); the best few with Q > 0 and
   R <= ``max_residual`` are tried in turn: Kabsch palm pose, per-finger refinement
   (:mod:`drake_grasp.synthesis.grasp_pose`), hand-vs-object and hand-vs-table checks at
   the grasp pose and along the approach with the hand open
   (:mod:`drake_grasp.synthesis.hand_collision`), then an optional ``arm_check`` (the
   iiwa IK, supplied by the caller so that this module stays numpy-only).

Two hard constraints enter θ directly (θ = −1 when violated): contacts closer than
2 r + 2 mm (two fingertips on one spot), and a hand that the table forbids — the Kabsch
palm pose of the looked-up configuration puts a corner of the palm, mount or wrist box
below ``table_clearance`` or turns the palm normal up by more than 30° (an approach from
below the object), or, when ``approach_direction`` is set, turns the palm normal more
than ``max_approach_angle`` away from it (the arm cannot reach around the object). All are
cheap, batched numpy tests.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis.allegro_fk import TIP_RADIUS, hand_q_from_fingers
from drake_grasp.synthesis.fingertip_space import fingertip_space
from drake_grasp.synthesis.grasp_pose import contact_targets, kabsch, refine_fingers, refine_grasp
from drake_grasp.synthesis.hand_collision import _CORNERS, HandCollisionChecker, hand_boxes
from drake_grasp.synthesis.hfts_graph import HFTSGraph, HFTSNode
from drake_grasp.synthesis.hierarchy import build_hierarchy
from drake_grasp.synthesis.reachability import ReachabilityTable

__all__ = ["GraspCandidate", "HFTSPlanner", "PlannerSettings", "SynthesisResult"]


@dataclasses.dataclass
class PlannerSettings:
    """Parameters of Alg. 1 and of the realisation step (SI units)."""

    alpha: float = 5.0  # 1/m, weight of R in θ (Eq. 15)
    zeta: float = 0.005  # randomness of Eq. 16 (units of θ)
    max_iter: int = 8  # iterations per level (maxIter)
    proposals: int = 8  # neighbours evaluated per iteration
    stop_theta: float | None = None  # stopCondition: θ >= this ends a level; None: never
    mu: float = 0.5  # friction for Q (planning; the simulation uses its own)
    num_edges: int = 8
    max_residual: float = 0.02  # m, largest R worth realising
    max_position_error: float = 0.0015  # m, fingertip centre error after refinement
    max_pad_angle: float = 0.8  # rad, pad vs −n after refinement
    realize_attempts: int = 4  # level-0 contact triples tried
    table_alternatives: int = 2  # table configurations tried per triple
    approach_distance: float = 0.08  # m, pre-grasp stand-off along the palm normal x_H
    open_distance: float = 0.025  # m, fingertips retreat along n in the opened hand
    squeeze_distance: float = 0.015  # m, close targets this far past contact, along −n
    table_clearance: float = 0.01  # m, palm/mount/wrist boxes above the table at the grasp pose
    max_approach_up: float = 0.5  # largest z component of the palm normal x_H (sin 30°)
    # Preferred approach (unit vector in O, e.g. from the arm base towards the object) and the
    # largest angle (rad) between it and the palm normal; None: any direction.
    approach_direction: tuple | None = None
    max_approach_angle: float = 1.4

    def validate(self) -> PlannerSettings:
        for name in ("alpha", "zeta", "max_residual", "max_position_error", "approach_distance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInputError(f"planner setting {name} must be finite and > 0; got {value}")
        for name in ("max_iter", "proposals", "realize_attempts"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InvalidInputError(f"planner setting {name} must be an integer >= 1; got {value}")
        return self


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


@dataclasses.dataclass
class SynthesisResult:
    """Outcome of one run of Alg. 1 (``grasp`` is None on failure; ``reason`` says why)."""

    success: bool
    reason: str
    grasp: GraspCandidate | None
    time_s: float
    iterations: int
    evaluations: int
    best_theta: float
    collision_free: bool

    def to_json(self) -> dict:
        g = self.grasp
        out = {"success": self.success, "reason": self.reason, "time_s": round(self.time_s, 5),
               "iterations": self.iterations, "evaluations": self.evaluations,
               "collision_free": self.collision_free}
        if g is None:
            return out | {"contacts": None, "normals": None, "joint_angles": None, "palm_pose": None,
                          "Q": None, "R": None, "theta": None, "adaptability": None}
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = g.R_OH, g.p_OH
        return out | {
            "contacts": np.round(g.contacts, 5).tolist(), "normals": np.round(g.normals, 4).tolist(),
            "joint_angles": np.round(g.hand_q, 4).tolist(), "palm_pose": np.round(X, 5).tolist(),
            "arm_q": None if g.arm_q is None else np.round(g.arm_q, 4).tolist(),
            "Q": round(g.quality, 5), "R": round(g.residual, 5), "theta": round(g.theta, 5),
            "adaptability": round(g.adaptability, 5), "position_error_m": round(g.position_error, 5),
            "pad_angle_rad": round(g.pad_angle, 3),
        }


class HFTSPlanner:
    """HFTS grasp synthesis for one object (fingertip space, hierarchy and graph built once).

    Args:
        grasp_object: a :class:`~drake_grasp.objects.GraspObject` (object frame: bottom-face
            centre, z up; it stands on the table plane z = 0).
        table: the reachability table (:func:`~drake_grasp.synthesis.reachability.load_or_build_table`).
        settings: Alg. 1 parameters.
        num_samples: surface samples of the fingertip space.
        max_leaf_units: T_p of the hierarchy.
        kappa: curvature threshold κ (1/m).
        seed: seed of the surface sampling and the clustering (int).
    """

    def __init__(self, grasp_object, table: ReachabilityTable, *, settings: PlannerSettings | None = None,
                 num_samples: int = 3000, max_leaf_units: int = 10, kappa: float = 40.0, seed: int = 0):
        self.object = grasp_object
        self.table = table
        self.settings = (settings or PlannerSettings()).validate()
        start = time.perf_counter()
        self.space = fingertip_space(grasp_object.mesh, num_samples=num_samples, kappa=kappa, seed=seed)
        self.failure: str | None = None
        self.hierarchy = self.graph = None
        if self.space.num_units < 3:
            self.failure = (
                f"no fingertip-sized flat region: {self.space.num_units} of {num_samples} surface points "
                f"have curvature <= {kappa:g} 1/m (a {1000 * TIP_RADIUS:.0f} mm fingertip needs a surface "
                f"radius >= {1000 / kappa:.0f} mm); need at least 3")
        else:
            self.hierarchy = build_hierarchy(self.space.points, self.space.normals, self.space.penalty,
                                             max_leaf_units=max_leaf_units, seed=seed)
            self.graph = HFTSGraph(self.hierarchy, mu=self.settings.mu, num_edges=self.settings.num_edges,
                                   center=np.asarray(grasp_object.com, float))
        self.checker = HandCollisionChecker(self.space.cloud_points, grasp_object.parts)
        boxes = hand_boxes(np.zeros(16))  # palm, mount, wrist do not move with the fingers
        self._base_corners = (boxes.centres[:3, None, :] + _CORNERS[None] * boxes.half[:3, None, :]).reshape(-1, 3)
        self.setup_seconds = time.perf_counter() - start
        self._cache: dict[HFTSNode, tuple[float, float, float, int, float, float]] = {}

    # ------------------------------------------------------------------ objective

    def evaluate(self, nodes: list[HFTSNode]) -> np.ndarray:
        """(B, 6) rows (θ, w θ, A, table index, Q, R) for nodes, cached per node."""
        todo = [nd for nd in dict.fromkeys(nodes) if nd not in self._cache]
        if todo:
            q = np.atleast_1d(self.graph.quality(todo))
            pn = [self.graph.contacts(nd) for nd in todo]
            pts = np.stack([p for p, _ in pn])
            nrm = np.stack([n for _, n in pn])
            idx, res = self.table.lookup(pts, nrm)
            idx, res = np.atleast_1d(idx), np.atleast_1d(res)
            theta = q - self.settings.alpha * res
            gap = np.min([np.linalg.norm(pts[:, i] - pts[:, j], axis=1) for i, j in ((0, 1), (0, 2), (1, 2))], 0)
            theta = np.where(gap < 2 * TIP_RADIUS + 0.002, -1.0, theta)
            theta = np.where(self._table_allows(idx, pts, nrm), theta, -1.0)
            for k, nd in enumerate(todo):
                w = self.graph.penalty(nd)
                self._cache[nd] = (float(theta[k]), float(w * theta[k]), float(self.table.adaptability[idx[k]]),
                                   int(idx[k]), float(q[k]), float(res[k]))
        return np.array([self._cache[nd] for nd in nodes])

    def _table_allows(self, idx: np.ndarray, pts: np.ndarray, nrm: np.ndarray) -> np.ndarray:
        """(B,) whether the Kabsch palm pose keeps palm/mount/wrist above the table, palm not up."""
        R, p = kabsch(self.table.centres[idx], contact_targets(pts, nrm))
        heights = np.einsum("bij,kj->bki", R, self._base_corners)[..., 2] + p[:, None, 2]
        s = self.settings
        ok = (heights.min(axis=1) >= s.table_clearance) & (R[:, 2, 0] <= s.max_approach_up)
        if s.approach_direction is not None:
            a = np.asarray(s.approach_direction, float)
            ok &= R[:, :, 0] @ (a / np.linalg.norm(a)) >= np.cos(s.max_approach_angle)
        return ok

    # ------------------------------------------------------------------ Alg. 1

    def plan(self, rng: np.random.Generator | int = 0, *,
             arm_check: Callable[[GraspCandidate], np.ndarray | None] | None = None) -> SynthesisResult:
        """One run of Alg. 1 plus realisation; never raises for an infeasible object.

        Args:
            rng: a ``numpy.random.Generator`` or an int seed (same seed, same grasp).
            arm_check: optional callback; returns arm joint angles for a candidate or None
                when the arm cannot reach it (e.g. iiwa IK with the object on the table).
        """
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        start = time.perf_counter()
        if self.failure is not None:
            return SynthesisResult(False, self.failure, None, time.perf_counter() - start, 0, 0, float("nan"), False)
        bottom, iterations, evaluations = self._search(rng)
        s = self.settings
        ranked = sorted(bottom.items(), key=lambda kv: (kv[1][0], kv[1][2]), reverse=True)
        best_theta = float(ranked[0][1][0])
        reason = "no force-closure, reachable level-0 grasp found"
        attempts = 0
        any_clear = False
        for node, val in ranked:
            if attempts >= s.realize_attempts:
                break
            if not (val[4] > 0 and val[5] <= s.max_residual):
                continue
            attempts += 1
            cand, why = self._realise(node, val)
            if cand is None:
                reason = why
                continue
            any_clear = True
            if arm_check is not None:
                arm_q = arm_check(cand)
                if arm_q is None:
                    reason = "the arm cannot reach the palm pose (iiwa IK failed)"
                    continue
                cand.arm_q = np.asarray(arm_q, float)
            return SynthesisResult(True, "ok", cand, time.perf_counter() - start, iterations, evaluations,
                                   best_theta, True)
        return SynthesisResult(False, reason, None, time.perf_counter() - start, iterations, evaluations,
                               best_theta, any_clear)

    def _search(self, rng: np.random.Generator) -> tuple[dict, int, int]:
        """Alg. 1 lines 1–18: the level-0 nodes visited with their values, iterations, evaluations."""
        s = self.settings
        graph = self.graph
        first = max(graph.num_levels - 2, 0)
        g = graph.random_node(first, rng)
        iterations = evaluations = 0
        bottom: dict[HFTSNode, np.ndarray] = {}
        for level in range(first, -1, -1):
            if level != first:
                g = graph.random_child(g, rng)
            vg = self.evaluate([g])[0]
            evaluations += 1
            if level == 0:
                bottom[g] = vg
            for _ in range(s.max_iter):
                iterations += 1
                props = [graph.random_neighbour(g, rng) for _ in range(s.proposals)]
                props = [p for p in props if p is not None]
                if not props:
                    break
                vals = self.evaluate(props)
                evaluations += len(props)
                if level == 0:
                    bottom.update(zip(props, vals))
                best = int(np.lexsort((vals[:, 2], vals[:, 1]))[-1])
                z = (vg[1] - vals[best, 1]) / s.zeta
                if 1.0 / (1.0 + math.exp(min(z, 700.0))) >= rng.random():
                    g, vg = props[best], vals[best]
                if s.stop_theta is not None and vg[0] >= s.stop_theta:
                    break
        return bottom, iterations, evaluations

    # ------------------------------------------------------------------ realisation

    def _realise(self, node: HFTSNode, val: np.ndarray) -> tuple[GraspCandidate | None, str]:
        """Try the node's best table configurations in lookup order; the first that works wins."""
        pts, nrm = self.graph.contacts(node)
        indices, residuals = self.table.alternatives(pts, nrm, self.settings.table_alternatives)
        why = "no table configuration within max_residual"
        for idx, res in zip(indices, residuals):
            if res > self.settings.max_residual:
                break
            cand, why = self._realise_with(pts, nrm, int(idx), float(res), float(val[4]), self.graph.penalty(node))
            if cand is not None:
                return cand, why
        return None, why

    def _realise_with(self, pts, nrm, idx: int, residual: float, quality: float, weight: float):
        s = self.settings
        targets_O = contact_targets(pts, nrm)
        R_OH, p_OH = kabsch(self.table.centres[idx], targets_O)
        fit = refine_grasp(self.table.q[idx], R_OH, p_OH, targets_O, -nrm)
        R_OH, p_OH = fit.R_OH, fit.p_OH
        to_H = lambda x: (x - p_OH) @ R_OH  # noqa: E731 (object frame -> hand frame)
        inward_H = -nrm @ R_OH
        if fit.position_error.max() > s.max_position_error:
            return None, f"fingertips cannot reach the contacts (error {1000 * fit.position_error.max():.1f} mm)"
        if fit.pad_angle.max() > s.max_pad_angle:
            return None, f"a contact would be made off the fingertip pad ({np.degrees(fit.pad_angle.max()):.0f} deg)"
        hand_q = hand_q_from_fingers(fit.q)
        col = self.checker.check(R_OH, p_OH, hand_q)
        if not col["object_clear"]:
            return None, f"hand collides with the object ({1000 * col['penetration']:.1f} mm)"
        if not col["table_clear"]:
            return None, f"hand below the table (lowest point {1000 * col['lowest']:.0f} mm)"
        opened = refine_fingers(fit.q, to_H(targets_O + s.open_distance * nrm), inward_H)
        closed = refine_fingers(fit.q, to_H(targets_O - s.squeeze_distance * nrm), inward_H)
        q_open = hand_q_from_fingers(opened.q)
        approach = R_OH[:, 0]  # palm normal x_H in O
        for frac in (1.0, 0.5, 0.0):
            c = self.checker.check(R_OH, p_OH - frac * s.approach_distance * approach, q_open, contact_fingers=())
            if not (c["object_clear"] and c["table_clear"]):
                return None, "the approach with the open hand collides"
        return GraspCandidate(
            contacts=pts, normals=nrm, hand_q=hand_q, hand_q_open=q_open, hand_q_close=hand_q_from_fingers(closed.q),
            R_OH=R_OH, p_OH=p_OH, quality=quality, residual=residual, theta=quality - s.alpha * residual,
            adaptability=float(self.table.adaptability[idx]), position_error=float(fit.position_error.max()),
            pad_angle=float(fit.pad_angle.max())), "ok"

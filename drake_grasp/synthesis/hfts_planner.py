"""Alg. 1 of HFTS: surrogate-based stochastic hill climbing in Λ_Φ, then a realisable hand pose.

Per run (:meth:`HFTSPlanner.plan`), up to 1 + ``restarts`` descents, each:

1. Start at a node of the level below the root (Alg. 1's line 3, one level down: the root
   level has one node). All ~20³ triples of that level are evaluated once per object
   (:meth:`HFTSPlanner.start_nodes`); the start is drawn from the feasible ones, or from
   the ``start_window`` best unused ones when fewer than ``min_starts`` are feasible.
2. On every level, ``max_iter`` iterations of stochastic hill climbing: ``proposals``
   random same-level neighbours (Eq. 8) evaluated in one batch (our change to the paper's
   one-neighbour step), the best by w θ taken with the probability of Eq. 16,
   Pr(g, g') = 1 / (1 + exp((w_g θ(g) − w_g' θ(g')) / ζ)), θ = Q − α R (Eq. 15, α in 1/m,
   R in m), w the node penalty (Eq. 7); adaptability (Eq. 14) breaks ties. ``stop_theta``
   is stopCondition; the level-0 climb also ends at ``enough_candidates`` feasible nodes
   and goes on up to ``bottom_max_iter`` while it has none. A level whose nodes nearly all
   have a single child (``chain_level_fraction``) is descended without a climb.
3. Descend (line 5): the best of the children (all, or ``child_samples`` random ones),
   evaluated in one batch (the paper takes one random child). A descent whose climb ends
   infeasible, or not force closure on a level <= ``abandon_unstable_below``, is
   abandoned (``abandon``) and the run restarts from another start node.
4. Realise (:mod:`drake_grasp.synthesis.realise`): the visited level-0 nodes ranked by
   (θ, A); the first with Q > 0 and R <= ``max_residual`` that passes the palm pose,
   finger refinement, hand collision, finger check (:meth:`HFTSPlanner.set_finger_check`)
   and the caller's ``arm_check`` ends the run.

Node values (:meth:`HFTSPlanner.evaluate`) pass the batched screens of
:class:`~drake_grasp.synthesis.screens.HandScreen` before the Ferrari–Canny Q is computed;
below force closure θ uses the signed epsilon so the climb has a slope towards closure.
Settings: :class:`~drake_grasp.synthesis.planner_settings.PlannerSettings` (re-exported
here, as is :class:`~drake_grasp.synthesis.realise.GraspCandidate`).
"""


from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable

import numpy as np

from drake_grasp.models.allegro import TIP_RADIUS
from drake_grasp.synthesis.fingertip_space import fingertip_space
from drake_grasp.synthesis.hand_collision import HandCollisionChecker
from drake_grasp.synthesis.hfts_graph import HFTSGraph, HFTSNode
from drake_grasp.synthesis.hierarchy import build_hierarchy
from drake_grasp.synthesis.occupancy import DepthGrid
from drake_grasp.synthesis.planner_settings import PlannerSettings
from drake_grasp.synthesis.reachability import ReachabilityTable
from drake_grasp.synthesis.realise import GraspCandidate, Realiser
from drake_grasp.synthesis.screens import HandScreen

__all__ = ["GraspCandidate", "HFTSPlanner", "PlannerSettings", "SynthesisResult"]  # the first and third re-exported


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
    descents: int = 0  # descents of Alg. 1 made (1 + the restarts used)

    def to_json(self) -> dict:
        g = self.grasp
        out = {"success": self.success, "reason": self.reason, "time_s": round(self.time_s, 5),
               "iterations": self.iterations, "evaluations": self.evaluations, "descents": self.descents,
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
                                   center=np.asarray(grasp_object.com, float), tilt=self.settings.quality_tilt)
        self.checker = HandCollisionChecker(self.space.cloud_points, grasp_object.parts)
        self.depth = DepthGrid(grasp_object.parts)
        self._screen = HandScreen(table, self.depth, self.settings, self.checker.table_clearance)
        self.setup_seconds = time.perf_counter() - start
        self._cache: dict[HFTSNode, tuple[float, float, float, int, float, float]] = {}
        self._starts: list[HFTSNode] | None = None
        self._starts_ranked = False  # the starts are the min_starts best, not all feasible (start_nodes)
        self._used_starts: set[HFTSNode] = set()  # this run's start nodes (plan() resets it)
        self._offline_values: dict = {}
        self._offline_quality: dict = {}
        self.arm_reach = None
        self.finger_check: Callable[[np.ndarray], tuple[float, str]] | None = None
        # Realisation and arm-check rejections so far, by reason (candidates, not runs).
        self.rejections: dict[str, int] = {}

    def set_finger_check(self, overlap: Callable[[np.ndarray], tuple[float, str]] | None) -> None:
        """Reject candidates whose fingers interpenetrate (None: no check).

        ``overlap(hand_q)`` gives (deepest finger-versus-finger penetration in m, a label),
        e.g. :meth:`drake_grasp.synthesis.planning.FingerClearance.overlap` on the station's
        collision geometry; a candidate is rejected in realisation (reason "fingers cross")
        when it exceeds ``max_finger_overlap`` at contact or in the opened hand.
        """
        self.finger_check = overlap

    # ------------------------------------------------------------------ objective

    def evaluate(self, nodes: list[HFTSNode]) -> np.ndarray:
        """(B, 6) rows (θ, w θ, A, table index, Q, R) for nodes, cached per node (across runs).

        Cheap batched screens run first and prune a node before its Ferrari–Canny Q is
        computed (θ = −1 − violation, Q = 0): the pair gap, R > ``max_residual``, the table/approach
        constraints, the pad angle at the Kabsch pose and the depth-grid collision probe
        (:meth:`screen`). Q is evaluated for the survivors only, in one batched call.
        """
        cache = self._cache
        todo = [nd for nd in dict.fromkeys(nodes) if nd not in cache]
        if todo:
            h = self.hierarchy
            comp = np.array([nd.nodes for nd in todo])
            level_set = sorted({nd.level for nd in todo})
            if len(level_set) == 1:  # the usual case: one gather, one screen call
                level = level_set[0]
                pts, nrm = h.positions[level][comp], h.normals[level][comp]
                w = h.penalties[level][comp].min(axis=1)  # Eq. 7
                idx, res = self.table.lookup(pts, nrm, eps=self.settings.lookup_eps, k=self.settings.lookup_k)
                ok, violation = self.screen(pts, nrm, idx, res, fine=level <= self.settings.screen_levels)
            else:
                levels = np.array([nd.level for nd in todo])
                pts, nrm = np.empty((len(todo), 3, 3)), np.empty((len(todo), 3, 3))
                w = np.empty(len(todo))
                for level in level_set:  # one gather per level
                    at = levels == level
                    pts[at], nrm[at] = h.positions[level][comp[at]], h.normals[level][comp[at]]
                    w[at] = h.penalties[level][comp[at]].min(axis=1)  # Eq. 7
                idx, res = self.table.lookup(pts, nrm, eps=self.settings.lookup_eps, k=self.settings.lookup_k)
                ok, violation = np.zeros(len(todo), bool), np.zeros(len(todo))
                for level in level_set:
                    at = levels == level
                    ok[at], violation[at] = self.screen(pts[at], nrm[at], idx[at], res[at],
                                                        fine=level <= self.settings.screen_levels)
            margin = np.zeros(len(todo))
            if np.any(ok):
                margin[ok] = np.atleast_1d(self.graph.margin_of([nd for nd, k in zip(todo, ok) if k],
                                                                pts[ok], nrm[ok]))
            q = np.maximum(margin, 0.0)
            # Eq. 15 with the signed epsilon: a grasp short of force closure scores below
            # −αR by its margin, so the climb has a slope towards closure (not a plateau).
            theta = np.where(ok, margin - self.settings.alpha * res, -1.0 - violation)
            rows = np.stack([theta, w * theta, self.table.adaptability[idx], idx, q, res], axis=1)
            cache.update(zip(todo, rows))
        return np.array([cache[nd] for nd in nodes])

    def screen(self, pts: np.ndarray, nrm: np.ndarray, idx: np.ndarray, res: np.ndarray, *,
               fine: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(ok, violation) of :class:`~drake_grasp.synthesis.screens.HandScreen` for B contact triples."""
        return self._screen(pts, nrm, idx, res, fine=fine)

    def set_arm_reach(self, reach) -> None:
        """Screen palm orientations with an :class:`~drake_grasp.synthesis.arm_reach.ArmReach` (None: off).

        Node values depend on it, so the node cache and the start nodes are recomputed.
        """
        self._screen.arm = reach
        self.arm_reach = reach
        self._cache.clear()
        self._starts = None

    @property
    def screened(self) -> dict[str, int]:
        """Rejections per screen so far (counts of nodes, first failing screen)."""
        return self._screen.counts

    # ------------------------------------------------------------------ Alg. 1

    def plan(self, rng: np.random.Generator | int = 0, *,
             arm_check: Callable[[GraspCandidate], np.ndarray | None] | None = None) -> SynthesisResult:
        """One run of Alg. 1 plus realisation; never raises for an infeasible object.

        A run is up to 1 + ``restarts`` descents (each from a new random top-level node);
        after each, the best screened level-0 nodes are realised, and the run ends at the
        first realisable grasp.

        Args:
            rng: a ``numpy.random.Generator`` or an int seed (same seed, same grasp).
            arm_check: optional callback; returns arm joint angles for a candidate or None
                when the arm cannot reach it (e.g. iiwa IK with the object on the table).
        """
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        if self.graph is not None and not self.settings.keep_node_values:
            self.start_nodes()  # offline (per object), not part of the run's time
            self._cache = dict(self._offline_values)
            self.graph._quality = dict(self._offline_quality)
        start = time.perf_counter()
        if self.failure is not None:
            return SynthesisResult(False, self.failure, None, time.perf_counter() - start, 0, 0, float("nan"), False)
        s = self.settings
        iterations = evaluations = 0
        best_theta = -math.inf
        realiser = self.realiser(arm_check)
        self._used_starts = set()  # start nodes of this run's descents (drawn without replacement)
        for descent in range(1, 2 + s.restarts):
            bottom, its, evs = self._search(rng)
            iterations, evaluations = iterations + its, evaluations + evs
            ranked = sorted(bottom.items(), key=lambda kv: (kv[1][0], kv[1][2]), reverse=True)
            if ranked:
                best_theta = max(best_theta, float(ranked[0][1][0]))
            cand = realiser.best_of(ranked, self.graph.contacts)
            if cand is not None:
                return SynthesisResult(True, "ok", cand, time.perf_counter() - start, iterations, evaluations,
                                       best_theta, True, descent)
        return SynthesisResult(False, realiser.reason, None, time.perf_counter() - start, iterations, evaluations,
                               best_theta, realiser.any_clear, 1 + s.restarts)

    def start_nodes(self) -> list[HFTSNode]:
        """The feasible nodes of the first searched level (θ > 0), computed once per object.

        The level below the root has only ~20 hierarchy nodes, so all of its ~20³ triples
        are evaluated in one batch (screens, R, Q) the first time and kept; every run
        then starts from a uniformly random one of the feasible triples instead of any
        triple (most triples have the thumb and fingers on one side, or need the palm
        below the table). With fewer than ``min_starts`` feasible, the ``min_starts``
        best: those passing the screens first, each group by w θ (then A); descents draw
        from the ``start_window`` best unused ones (:meth:`_draw_start`). The children of
        the (first ``min_starts``) starts are evaluated here too, when a descent would
        evaluate all of them (the same values as in a run). Empty only when the level has
        fewer than 3 nodes.
        """
        if self._starts is None:
            first = max(self.graph.num_levels - 2, 0)
            size = self.hierarchy.level_size(first)
            combos = [c for c in itertools.permutations(range(size), 3)] if size >= 3 else []
            nodes = [HFTSNode(first, c) for c in combos]
            vals = self.evaluate(nodes) if nodes else np.zeros((0, 6))
            # best first: feasible (θ > 0), then passing the screens (θ > −1), each by (w θ, A)
            best = np.lexsort((vals[:, 2], vals[:, 1], vals[:, 0] > -1.0, vals[:, 0] > 0))[::-1]
            feasible = [nodes[k] for k in best if vals[k, 0] > 0]
            # Few feasible triples (every object here at T_p = 10 and 40): also the best of
            # the rest, so that restarts do not all begin at the same node.
            self._starts = feasible if len(feasible) >= self.settings.min_starts else [
                nodes[k] for k in best[:self.settings.min_starts]]
            self._starts_ranked = len(feasible) < self.settings.min_starts
            # The children of the (first min_starts) starts too, when a descent evaluates all of
            # them (<= child_samples): the values a run's first descent step would compute, one
            # batch per start as in the run; the runs' results are unchanged, only cheaper.
            kids = []
            for nd in self._starts[:self.settings.min_starts] if first > 0 else []:
                if math.prod(len(self.hierarchy.children(first, j)) for j in nd.nodes) <= self.settings.child_samples:
                    batch = list(self.graph.children(nd))  # = child_batch(nd, ...): all of them, in order
                    self.evaluate(batch)
                    kids += batch
            self._offline_values = {nd: self._cache[nd] for nd in nodes + kids}
            quality = self.graph._quality
            self._offline_quality = {nd: quality[nd] for nd in nodes + kids if nd in quality}
        return self._starts

    def _search(self, rng: np.random.Generator) -> tuple[dict, int, int]:
        """Alg. 1 lines 1–18: the level-0 nodes visited with their values, iterations, evaluations."""
        s = self.settings
        graph = self.graph
        first = max(graph.num_levels - 2, 0)
        g = self._draw_start(rng)
        if g is None:
            g = graph.random_node(first, rng)
        iterations = evaluations = 0
        bottom: dict[HFTSNode, np.ndarray] = {}
        level, descend = first, False
        while True:
            if descend:
                kids = graph.child_batch(g, s.child_samples, rng)
                vals = self.evaluate(kids)
                evaluations += len(kids)
                if level == 0:
                    bottom.update(zip(kids, vals))  # evaluated level-0 nodes are candidates too
                order = np.lexsort((vals[:, 2], vals[:, 1]))[::-1]
                g = kids[int(order[0])]
            vg = self.evaluate([g])[0]
            evaluations += 1
            if level == 0:
                bottom[g] = vg
            budget = s.max_iter * (s.fine_iter_factor if level <= s.screen_levels else 1)
            if level > 0 and self._single_child_fraction(level) >= s.chain_level_fraction:
                budget = 0  # the level repeats the one below (one child per node): climb there instead
            for it in range(max(budget, s.bottom_max_iter if level == 0 else 0)):
                if it >= budget and any(v[4] > 0 and v[5] <= s.max_residual for v in bottom.values()):
                    break  # level 0 past maxIter: only until a realisable candidate is seen
                iterations += 1
                props = graph.random_neighbours(g, s.proposals, rng)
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
                if level == 0 and s.enough_candidates and sum(v[4] > 0 for v in bottom.values()) >= s.enough_candidates:
                    break
            if level == 0:
                failed = not any(v[4] > 0 and v[5] <= s.max_residual for v in bottom.values())
            else:
                failed = s.abandon and level <= s.screen_levels and (
                    vg[0] <= -1.0 or (level <= s.abandon_unstable_below and vg[4] <= 0))
            if level == 0 or failed:
                break  # failed: hill climbing ended on a screened-out node; the caller restarts
            level, descend = level - 1, True
        return bottom, iterations, evaluations

    def _draw_start(self, rng: np.random.Generator) -> HFTSNode | None:
        """The start node of a descent: uniform among the unused starts of this run, or (when
        the starts are the ``min_starts`` best, not all feasible) among the ``start_window``
        best unused ones; all used: begin again. None when there are no start nodes."""
        starts = self.start_nodes()
        if not starts:
            return None
        used = self._used_starts
        fresh = [nd for nd in starts if nd not in used] if used else list(starts)
        if not fresh:
            used.clear()
            fresh = list(starts)
        window = self.settings.start_window
        if self._starts_ranked and window > 0:
            fresh = fresh[:int(window)]
        g = fresh[int(rng.integers(len(fresh)))]
        if self.settings.start_without_replacement:
            used.add(g)
        return g

    def _single_child_fraction(self, level: int) -> float:
        """Fraction of the hierarchy nodes of ``level`` with exactly one child (cached)."""
        cache = self.__dict__.setdefault("_single_child", {})
        if level not in cache:
            h = self.hierarchy
            cache[level] = float(np.mean([len(h.children(level, j)) == 1 for j in range(h.level_size(level))]))
        return cache[level]

    # ------------------------------------------------------------------ realisation

    def realiser(self, arm_check: Callable[[GraspCandidate], np.ndarray | None] | None = None) -> Realiser:
        """A :class:`~drake_grasp.synthesis.realise.Realiser` for one run (counts into ``rejections``)."""
        return Realiser(self.table, self.checker, self.settings, finger_check=self.finger_check,
                        arm_check=arm_check, rejections=self.rejections)

"""Alg. 1 of HFTS: surrogate-based stochastic hill climbing in Λ_Φ, then a realisable hand pose.

Per run (``plan(rng)``), up to 1 + ``restarts`` descents, each:

1. Start at a random node of the level below the root (the root level has one node, so
   Alg. 1's line 3 "random from (Λ_Φ)_{l-1}" is taken one level down: the 20
   partitions). All ~20³ triples of that level are evaluated once per object
   (:meth:`HFTSPlanner.start_nodes`, offline like the hierarchy itself, with the
   children of the best ``min_starts``) and the start is drawn uniformly from those with
   θ > 0, or, when fewer are feasible (every object here), from the ``start_window``
   best of the ``min_starts`` best (screen-passing first, then by w θ) not yet used in
   this run: a run does not begin two descents at one start (``start_without_replacement``).
2. On every level, ``max_iter`` iterations of stochastic hill climbing: propose
   ``proposals`` random same-level neighbours (Eq. 8, drawn in one batch), evaluate them
   in one batched call, take the best by w θ and switch to it with the probability of
   Eq. 16, Pr(g, g') = 1 / (1 + exp((w_g θ(g) − w_g' θ(g')) / ζ)),
   θ = Q − α R (Eq. 15, α in 1/m, R in m), w the node penalty (Eq. 7). Adaptability
   (Eq. 14) is the second priority: the lookup returns the most adaptable of the
   near-equal matches, and it breaks ties between proposals. The batch of proposals
   is our change to the paper's one-neighbour step (a numpy call costs nearly the same
   for 1 or 32 grasps). ``stop_theta`` / ``stop_residual`` are stopCondition; the
   level-0 climb also ends once ``enough_candidates`` feasible nodes have been seen, and
   goes on past ``max_iter`` (up to ``bottom_max_iter``) while it has none. A level on which
   nearly every hierarchy node has a single child (``chain_level_fraction``; level 1 of our
   trees, whose nodes are mostly single units) is descended without a climb: it repeats
   the level below, where the climb runs.
3. Descend (line 5): the children (all of them when there are at most
   ``child_samples``, else that many random ones) are evaluated in one batch and the
   best is taken (the paper takes one random child). A descent whose climb ends on an
   infeasible node is abandoned (``abandon``), and so is one whose node on a level <=
   ``abandon_unstable_below`` (2) is not force closure: the run restarts from another start node
   (optionally after ``backtracks`` resumptions at the best unused feasible child; off by
   default, it did not pay).
4. Realise (:mod:`drake_grasp.synthesis.realise`): the level-0 nodes visited are ranked by
   (θ, A) and the best few with Q > 0 and R <= ``max_residual`` are turned into a grasp
   (palm pose, finger refinement, hand collision, the finger check attached with
   :meth:`HFTSPlanner.set_finger_check`, the caller's ``arm_check``); the first that
   passes every check ends the run.

Settings: :class:`~drake_grasp.synthesis.planner_settings.PlannerSettings` (re-exported
here, as is :class:`~drake_grasp.synthesis.realise.GraspCandidate`).

**Screens before quality** (:class:`~drake_grasp.synthesis.screens.HandScreen`, batched,
at the Kabsch palm pose of the looked-up table configuration, on every level): pair
gap, table and approach cone, arm reachability of the palm orientation (with an
:class:`~drake_grasp.synthesis.arm_reach.ArmReach` attached by :meth:`set_arm_reach`), R,
pad angle and a depth-grid collision probe. A node that fails gets θ = −1 − (summed
excess of its violations) and its Ferrari–Canny Q is never computed; only the survivors
go through the batched epsilon. These are the failure causes of realisation moved inside
the hill climbing, where they cost microseconds instead of milliseconds. (Screening the
coarse levels less strictly, as before, made the start nodes "feasible" whose children
all failed the finer screens: most descents were abandoned one level down.)

**θ below force closure**: for a node that passes the screens but is not force closure,
θ uses the signed epsilon (:func:`~drake_grasp.synthesis.quality.epsilon` with
``signed=True``: minus the offset of the most violated facet) instead of 0, so the climb
has a slope towards closure; with Q = 0 there, Eq. 15 is a plateau at −αR on which the
climb wandered (most failed descents ended on such nodes). The Q reported is the
paper's (0 when not force closure).

**Q of triples with two parallel normals** (two fingers on one face of a box, or on
opposite faces): the tangent wrenches are linearly dependent there and the vectorised
facet enumeration does not apply; Q is the epsilon of the normals tilted by
``quality_tilt`` (1e-4 rad; within ~2e-5 of the exact value) instead of qhull's, which
cost 1.7 ms per triple (:func:`~drake_grasp.synthesis.quality.epsilon`, ``tilt``).

**Node values** (screens, R, Q) are cached per run. With ``keep_node_values`` (off by
default) they are also kept across runs; off, a run starts from the offline start-level
values only, so the time of a run does not depend on the runs before it.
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
        alternatives: dict[int, list[HFTSNode]] = {}  # per level: the feasible children not taken yet
        backtracks = 0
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
                alternatives[level] = [kids[k] for k in order[1:] if vals[k, 0] > -1.0 and kids[k] != g]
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
                if s.stop_residual is not None and vg[4] > 0 and vg[5] <= s.stop_residual:
                    break  # the paper's stopCondition (Fig. 13): stable and R < 6 mm
                if level == 0 and s.enough_candidates and sum(v[4] > 0 for v in bottom.values()) >= s.enough_candidates:
                    break
            if level == 0:
                failed = not any(v[4] > 0 and v[5] <= s.max_residual for v in bottom.values())
            else:
                failed = s.abandon and level <= s.screen_levels and (
                    vg[0] <= -1.0 or (level <= s.abandon_unstable_below and vg[4] <= 0))
            if failed and backtracks < s.backtracks:
                # Back to the nearest level (this one or coarser) with a feasible child left.
                up = next((lv for lv in range(level, first) if alternatives.get(lv)), None)
                if up is not None:
                    backtracks += 1
                    level, descend = up, False
                    g = alternatives[up].pop(0)
                    continue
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

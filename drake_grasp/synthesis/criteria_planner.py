"""The criteria-based planner (Hester et al.): preliminary grasp (§3.4), direct search (§3.5).

Per palm pose X_OH (assumption 4: an input; :mod:`~drake_grasp.synthesis.criteria_palm` offers the
poses around an object, or those the arm reaches), prepared once and cached:
each finger's accessible grid points (:mod:`~drake_grasp.synthesis.criteria_grid`) with their
finger criteria η_ftr,i, η_vtr,i (:mod:`~drake_grasp.synthesis.criteria_transmission`), the
pairwise finger compatibility and each point's grid neighbours.

* **Preliminary grasp**: per finger the accessible point of largest η_f,i = γ η_ftr,i + (1 − γ) η_vtr,i;
  where those fingers collide, the compatible triple of largest Σ_i w_i η_f,i.
  For repeated trials (``best=False``) the start is drawn (seeded) among the compatible triples of
  each finger's ``start_top`` best (more if none is compatible), so trials explore different local maxima.
* **Direct search** (steepest ascent on the grid): the neighbourhood of a grasp is every grasp that
  moves one finger to an accessible grid point within ``neighbour_factor`` grid spacings of its
  current point (the greedy grid leaves 1–2 spacings between points; 2.5 reaches the ring around it) and stays pair-compatible. All
  neighbours are evaluated in one batch and the best taken if it improves the score; the search
  stops at a local maximum (no neighbour improves) or after ``max_iterations``. The score is η_g
  (Eq. 21) for force-closure grasps; a grasp without force closure ranks below every force-closure
  one, by its signed ε (the slope towards closure HFTS uses), since Eq. 21 does not separate them.
* **Realisation**: the local maximum is assembled into a hand configuration, checked like HFTS's
  (hand vs object and table, crossed fingers, the open-hand approach) and by ``arm_check``; a
  grasp within ``distinct_radius`` of one returned before (every contact) is skipped, so repeated
  trials give distinct grasps. A failed one is excluded and the search restarts.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from scipy.spatial import cKDTree

from drake_grasp.errors import InvalidInputError
from drake_grasp.models.allegro import GRASP_FINGERS, HAND_EFFORT
from drake_grasp.synthesis.criteria_grid import accessible_points, pair_clear, surface_grid
from drake_grasp.synthesis.criteria_palm import PalmPose, default_palm_poses
from drake_grasp.synthesis.criteria_quality import (check_task_wrenches, grasp_matrix, grasp_objective,
                                                    grasp_quality, joint_torque_ratio, selection_criterion,
                                                    unit_force_wrenches, vtr_grasp_matrix)
from drake_grasp.synthesis.criteria_realise import realise_fixed_palm
from drake_grasp.synthesis.criteria_transmission import (DEFAULT_DELTA, finger_criteria, hand_criterion,
                                                         twist_ellipsoid)
from drake_grasp.synthesis.fingertip_space import fingertip_space
from drake_grasp.synthesis.hand_collision import HandCollisionChecker
from drake_grasp.synthesis.hfts_planner import SynthesisResult
from drake_grasp.synthesis.quality import epsilon, tangent_frames

__all__ = ["CriteriaPlanner", "CriteriaResult", "CriteriaSettings", "PalmSetup"]


@dataclasses.dataclass
class CriteriaSettings:
    """Parameters of the criteria planner (SI units)."""

    gamma: float = 0.5  # task selection: < 0.5 motion tasks, > 0.5 force tasks
    delta: tuple = DEFAULT_DELTA  # twist ellipsoid importance ratios (Eq. 1)
    weights: tuple | None = None  # finger weights w_i of Eqs. 12, 16 (default 1/3 each)
    task_wrenches: np.ndarray | None = None  # (k, 6) N, N·m; None: unit forces (the paper's)
    mu: float = 0.5  # friction of GQ and the pyramid edges
    num_edges: int = 4  # the paper's linearised pyramid
    length_scale: float = 0.1  # m, L of the unitless criteria (about an Allegro finger's length)
    grid_spacing: float = 0.006  # m, the grid (half the 12 mm tip radius: a contact patch)
    neighbour_factor: float = 2.5  # neighbourhood radius in grid spacings (greedy thinning leaves 1–2 spacings between points)
    max_iterations: int = 100
    start_top: int = 4  # repeated trials: each finger starts at one of its start_top best points
    best: bool = False  # True: the deterministic preliminary grasp, the best palm pose
    distinct_radius: float = 0.01  # m, grasps with every contact this close count as the same
    restarts: int = 6  # searches per palm pose after a failed realisation
    max_position_error: float = 0.0015
    max_pad_angle: float = 0.8
    tau_max: float = HAND_EFFORT  # N·m, joint torque limit of JTR
    # Divide η_ftr and η_vtr in η_g by their largest values at the palm pose (Σ_i w_i max η_·,i), so
    # that γ weighs terms of one scale; False: Eq. 21 as printed (docs/criteria.md: the velocity term
    # is then ~10³ times the force term whatever γ < 0.999, in the paper's units as in ours).
    normalise: bool = True

    def validate(self) -> CriteriaSettings:
        twist_ellipsoid(self.delta)
        selection_criterion(0.0, 0.0, self.gamma)
        if self.task_wrenches is not None:
            self.task_wrenches = check_task_wrenches(self.task_wrenches)
        for name in ("length_scale", "grid_spacing", "neighbour_factor", "distinct_radius", "tau_max"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InvalidInputError(f"criteria setting {name} must be finite and > 0; got {v}")
        for name in ("max_iterations", "start_top"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise InvalidInputError(f"criteria setting {name} must be an integer >= 1; got {getattr(self, name)}")
        return self


@dataclasses.dataclass
class PalmSetup:
    """One palm pose prepared: accessible points per finger, their criteria, pair masks, neighbours."""

    palm: PalmPose
    access: dict
    eta_ftr: list  # per finger (k_f,)
    eta_vtr: list
    pairs: dict  # (a, b) finger slots -> (k_a, k_b) bool
    neighbours: list  # per finger: list of arrays of neighbour positions
    seconds: float
    reference: tuple = (1.0, 1.0)  # (η_ftr, η_vtr) scales of the normalised η_g

    @property
    def sizes(self) -> tuple[int, ...]:
        return tuple(len(self.access[f]) for f in GRASP_FINGERS)


@dataclasses.dataclass
class CriteriaResult(SynthesisResult):
    """A :class:`SynthesisResult` with the criteria of the grasp (None without one)."""

    criteria: dict | None = None

    def to_json(self) -> dict:
        out = super().to_json()
        keys = ("eta_ftr", "eta_vtr", "GQ", "JTR", "vtr_Gh", "eta_g")
        c = self.criteria or {}
        return out | {k: (None if c.get(k) is None else round(float(c[k]), 6)) for k in keys} | {
            "palm_pose_index": c.get("palm_pose_index"), "search_iterations": c.get("search_iterations")}


class CriteriaPlanner:
    """Criteria-based grasp synthesis for one object (module doc).

    Args:
        grasp_object: a :class:`~drake_grasp.objects.GraspObject`.
        table: the reachability table (finger IK starts; palm offset of the default poses).
        settings: :class:`CriteriaSettings`.
        palm_poses: the palm poses X_OH to plan at (default :func:`default_palm_poses`).
        num_samples, seed: the surface sampling.
    """

    def __init__(self, grasp_object, table, *, settings: CriteriaSettings | None = None, palm_poses=None,
                 num_samples: int = 4000, seed: int = 0):
        self.object, self.table = grasp_object, table
        self.settings = (settings or CriteriaSettings()).validate()
        start = time.perf_counter()
        self.space = fingertip_space(grasp_object.mesh, num_samples=num_samples, seed=seed)
        self.grid = surface_grid(grasp_object.mesh, spacing=self.settings.grid_spacing, space=self.space, seed=seed)
        self.checker = HandCollisionChecker(self.space.cloud_points, grasp_object.parts)
        self.center = np.asarray(grasp_object.com, float)
        self.torque_scale = 1.0 / float(np.linalg.norm(grasp_object.mesh.vertices - self.center, axis=1).max())
        self.failure = None if len(self.grid) >= 3 else (
            f"no fingertip-sized flat region: {len(self.grid)} grid points (need at least 3)")
        self.palm_poses = list(palm_poses) if palm_poses is not None else default_palm_poses(
            grasp_object, table, self.checker)
        if not self.palm_poses and self.failure is None:
            self.failure = "no palm pose around the object is clear of it and of the table"
        self._setups: dict[int, PalmSetup] = {}
        self.returned: list[np.ndarray] = []  # contacts (3, 3) of the grasps returned so far
        self.evaluations = 0
        self.finger_check = None
        self.setup_seconds = time.perf_counter() - start

    def use_palm_poses(self, palm_poses) -> None:
        """Plan at these palm poses from now on (e.g. :func:`~drake_grasp.synthesis.criteria_palm.arm_palm_poses`)."""
        self.palm_poses = list(palm_poses)
        self._setups.clear()
        if not self.palm_poses and self.failure is None:
            self.failure = "no palm pose is both reachable by the arm and clear of the object and the table"

    def set_finger_check(self, overlap) -> None:
        """``overlap(hand_q) -> (depth m, label)``: crossed fingers are rejected (as HFTS's)."""
        self.finger_check = overlap

    # ---------------------------------------------------------------- preparation

    def setup(self, k: int) -> PalmSetup:
        """Palm pose ``k`` prepared (cached)."""
        if k in self._setups:
            return self._setups[k]
        t0, s, palm = time.perf_counter(), self.settings, self.palm_poses[k]
        access = accessible_points(self.grid, self.table, palm.R_OH, palm.p_OH, self.checker,
                                   max_position_error=s.max_position_error, max_pad_angle=s.max_pad_angle)
        ftr, vtr, neighbours = [], [], []
        for f in GRASP_FINGERS:
            a = access[f]
            p, n = self.grid.points[a.index], self.grid.normals[a.index]
            if len(a):
                t1, t2 = tangent_frames(p[:, None], -n[:, None])
                e_f, e_v, _, _ = finger_criteria(a.jacobian, p, n, t1[:, 0], t2[:, 0], center=self.center,
                                                 length=s.length_scale, mu=s.mu, delta=s.delta)
                tree = cKDTree(p)
                near = tree.query_ball_point(p, s.neighbour_factor * s.grid_spacing + 1e-9)
                neighbours.append([np.array([j for j in row if j != i], int) for i, row in enumerate(near)])
            else:
                e_f = e_v = np.zeros(0)
                neighbours.append([])
            ftr.append(e_f)
            vtr.append(e_v)
        pairs = {(i, j): pair_clear(access[GRASP_FINGERS[i]], access[GRASP_FINGERS[j]], self.grid)
                 for i in range(3) for j in range(i + 1, 3)}
        ref = (1.0, 1.0)
        if s.normalise and all(len(v) for v in ftr):
            ref = tuple(float(hand_criterion(np.array([v.max() for v in e]), s.weights)) for e in (ftr, vtr))
        setup = PalmSetup(palm, access, ftr, vtr, pairs, neighbours, time.perf_counter() - t0, ref)
        self._setups[k] = setup
        return setup

    # ----------------------------------------------------------------- evaluation

    def contacts(self, setup: PalmSetup, triples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B, 3, 3) contact points and outward normals of triples of accessible positions (B, 3)."""
        idx = np.stack([setup.access[f].index[triples[:, i]] for i, f in enumerate(GRASP_FINGERS)], axis=1)
        return self.grid.points[idx], self.grid.normals[idx]

    def feasible(self, setup: PalmSetup, triples: np.ndarray) -> np.ndarray:
        """(B,) pairwise compatibility of the three fingers' configurations."""
        ok = np.ones(len(triples), bool)
        for (i, j), mask in setup.pairs.items():
            ok &= mask[triples[:, i], triples[:, j]]
        return ok

    def evaluate(self, setup: PalmSetup, triples: np.ndarray) -> dict:
        """Hand criteria, GQ, signed ε and η_g of triples (B, 3) (assumed feasible)."""
        s = self.settings
        triples = np.asarray(triples, int).reshape(-1, 3)
        self.evaluations += len(triples)
        ftr = np.stack([setup.eta_ftr[i][triples[:, i]] for i in range(3)], axis=1)
        vtr = np.stack([setup.eta_vtr[i][triples[:, i]] for i in range(3)], axis=1)
        eta_ftr, eta_vtr = hand_criterion(ftr, s.weights), hand_criterion(vtr, s.weights)
        p, n = self.contacts(setup, triples)
        signed = np.atleast_1d(epsilon(p, n, mu=s.mu, num_edges=s.num_edges, center=self.center,
                                       torque_scale=self.torque_scale, signed=True))
        gq = np.zeros(len(triples))
        fc = signed > 0
        if np.any(fc):
            gq[fc] = grasp_quality(p[fc], n[fc], s.task_wrenches, mu=s.mu, num_edges=s.num_edges,
                                   center=self.center, torque_scale=self.torque_scale)
        eta_g = grasp_objective(eta_ftr / setup.reference[0], eta_vtr / setup.reference[1], gq, s.gamma)
        return {"eta_ftr": eta_ftr, "eta_vtr": eta_vtr, "GQ": gq, "signed_eps": signed, "eta_g": eta_g,
                "force_closure": gq > 0}

    @staticmethod
    def score(values: dict) -> np.ndarray:
        """The search's order: force-closure grasps by η_g above all others, those by signed ε."""
        return np.where(values["force_closure"], 1.0 + values["eta_g"], np.minimum(values["signed_eps"], 0.0) - 1.0)

    # ------------------------------------------------------------------- search

    def preliminary(self, setup: PalmSetup, rng: np.random.Generator | None = None) -> np.ndarray | None:
        """The preliminary grasp (3,) of §3.4, always pairwise compatible; None if no triple is.

        Each finger's best η_f,i; where those fingers are incompatible, the compatible triple of
        largest Σ_i w_i η_f,i. With ``rng``: a compatible triple drawn uniformly among those whose
        fingers are each among their k best, k the smallest of ``start_top``, 2 ``start_top``, 4
        ``start_top``, … that holds one."""
        if min(setup.sizes) == 0:
            return None
        s = self.settings
        eta = [selection_criterion(setup.eta_ftr[i], setup.eta_vtr[i], s.gamma) for i in range(3)]
        if rng is not None:
            rank = [np.argsort(-e, kind="stable") for e in eta]
            k = s.start_top
            while True:
                grids = np.meshgrid(*[r[:k] for r in rank], indexing="ij")
                triples = np.stack([g.ravel() for g in grids], axis=1)
                triples = triples[self.feasible(setup, triples)]
                if len(triples):
                    return triples[rng.integers(len(triples))]
                if k >= max(setup.sizes):
                    return None
                k *= 2
        triples = self._all_triples(setup)
        if not len(triples):
            return None
        total = hand_criterion(np.stack([eta[i][triples[:, i]] for i in range(3)], axis=1), s.weights)
        return triples[int(np.argmax(total))]

    def _all_triples(self, setup: PalmSetup) -> np.ndarray:
        """(B, 3) every pairwise-compatible triple of the palm pose."""
        grids = np.meshgrid(*[np.arange(k) for k in setup.sizes], indexing="ij")
        triples = np.stack([g.ravel() for g in grids], axis=1)
        return triples[self.feasible(setup, triples)]

    def neighbourhood(self, setup: PalmSetup, triple: np.ndarray, excluded=()) -> np.ndarray:
        """(B, 3) the feasible single-finger moves of ``triple`` (module doc)."""
        moves = []
        for i in range(3):
            for j in setup.neighbours[i][triple[i]]:
                t = triple.copy()
                t[i] = j
                moves.append(t)
        if not moves:
            return np.zeros((0, 3), int)
        moves = np.array(moves)
        moves = moves[self.feasible(setup, moves)]
        if len(excluded):
            moves = moves[[tuple(m) not in excluded for m in moves]]
        return moves

    def direct_search(self, setup: PalmSetup, start: np.ndarray, excluded=()) -> tuple[np.ndarray, dict, int]:
        """Steepest ascent from ``start`` to a local maximum: (triple, its values, iterations)."""
        current = np.asarray(start, int)
        values = self.evaluate(setup, current[None])
        best = self.score(values)[0]
        for it in range(1, self.settings.max_iterations + 1):
            moves = self.neighbourhood(setup, current, excluded)
            if not len(moves):
                return current, values, it
            v = self.evaluate(setup, moves)
            sc = self.score(v)
            k = int(np.argmax(sc))
            if not sc[k] > best + 1e-12 * max(1.0, abs(best)):
                return current, values, it
            current, best = moves[k], sc[k]
            values = {key: val[k:k + 1] for key, val in v.items()}
        return current, values, self.settings.max_iterations

    def exhaustive(self, setup: PalmSetup, chunk: int = 4096) -> tuple[np.ndarray, dict]:
        """Every feasible triple of the palm pose and its values (the cylinder study's reference)."""
        triples = self._all_triples(setup)
        parts = [self.evaluate(setup, triples[s:s + chunk]) for s in range(0, len(triples), chunk)]
        values = {k: np.concatenate([p[k] for p in parts]) if parts else np.zeros(0) for k in
                  ("eta_ftr", "eta_vtr", "GQ", "signed_eps", "eta_g", "force_closure")}
        return triples, values

    def properties(self, setup: PalmSetup, triple: np.ndarray) -> dict:
        """JTR (§4) and vtr(G_h) (Eq. 20) of one grasp."""
        s = self.settings
        p, n = self.contacts(setup, np.asarray(triple)[None])
        jac = np.stack([setup.access[f].jacobian[triple[i]] for i, f in enumerate(GRASP_FINGERS)])
        U, d = twist_ellipsoid(s.delta)
        task = unit_force_wrenches() if s.task_wrenches is None else s.task_wrenches
        jtr = joint_torque_ratio(p[0], n[0], jac, s.tau_max, task, mu=s.mu, num_edges=s.num_edges, center=self.center)
        Gh = grasp_matrix(p[0], jac, center=self.center, length=s.length_scale)
        return {"JTR": jtr, "vtr_Gh": vtr_grasp_matrix(Gh, U[:, int(np.argmax(d))])}

    # ------------------------------------------------------------------- planning

    def _is_repeat(self, contacts: np.ndarray) -> bool:
        r = self.settings.distinct_radius
        return any(np.all(np.linalg.norm(contacts - c, axis=1) <= r) for c in self.returned)

    def plan(self, rng: np.random.Generator, *, arm_check=None) -> CriteriaResult:
        """One trial: palm poses in a seeded order (all, best first, with ``best``), search, realise."""
        t0 = time.perf_counter()
        s = self.settings
        if self.failure is not None:
            return CriteriaResult(False, self.failure, None, 0.0, 0, 0, 0.0, False)
        e0, iterations, descents = self.evaluations, 0, 0
        order = range(len(self.palm_poses)) if s.best else rng.permutation(len(self.palm_poses))
        reason = "no force-closure grasp at any palm pose"
        best = None
        for k in order:
            setup = self.setup(int(k))
            excluded: set = set()
            for attempt in range(s.restarts + 1):
                start = self.preliminary(setup, None if (s.best and attempt == 0) else rng)
                if start is None:
                    reason = ("a finger reaches no grid point at the palm pose" if min(setup.sizes) == 0
                              else "no pairwise-compatible triple of accessible points at the palm pose")
                    break
                triple, values, its = self.direct_search(setup, start, excluded)
                iterations, descents = iterations + its, descents + 1
                excluded.add(tuple(triple))
                if not values["force_closure"][0]:
                    reason = "the direct search ended at a grasp without force closure"
                    continue
                p, n = self.contacts(setup, triple[None])
                if self._is_repeat(p[0]):
                    reason = "every local maximum found repeats an earlier trial's grasp"
                    continue
                cand, why = realise_fixed_palm(self, setup, triple, values, arm_check)
                if cand is None:
                    reason = why
                    continue
                found = (float(values["eta_g"][0]), int(k), triple, values, cand)
                if best is None or found[0] > best[0]:
                    best = found
                break
            if best is not None and not s.best:
                break
        elapsed = time.perf_counter() - t0
        if best is None:
            return CriteriaResult(False, reason, None, elapsed, iterations, self.evaluations - e0, 0.0, False,
                                  descents)
        eta_g, k, triple, values, cand = best
        self.returned.append(cand.contacts)
        crit = {key: float(values[key][0]) for key in ("eta_ftr", "eta_vtr", "GQ", "eta_g")}
        crit |= self.properties(self.setup(k), triple) | {"palm_pose_index": k, "search_iterations": iterations}
        return CriteriaResult(True, "ok", cand, time.perf_counter() - t0, iterations, self.evaluations - e0,
                              eta_g, True, descents, criteria=crit)

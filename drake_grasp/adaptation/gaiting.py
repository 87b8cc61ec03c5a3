"""Finger gaiting by breadth-first search in the HFTS (HFTS §V, Eqs. 19–20, Alg. 2).

For the fingertip f_o to relocate (index or middle; never the thumb, which alone opposes
the other two) the search starts from the current contacts λ_g and returns a new
location p̂ minimising the penalty-weighted objective of Eq. 19,

    θ*(λ) / w_λ = (‖L(λ) − L*‖ + β R(λ)) / w_λ,

with L(λ) the rest lengths (:func:`~drake_grasp.adaptation.virtual_frame.rest_lengths`)
of the fingertip centres of λ, L* the target from the stability model, R the
reachability residual of f_o's fingertip and w_λ the node penalty (Eq. 7).

**Current contacts.** Each fingertip centre is matched to the level-0 unit u whose
fingertip centre p_u + r n_u is nearest (r = 12 mm).

**Pruning (Eq. 20).** Only f_o's component may differ from λ_g. The other two stay at
their level-0 units; the search state is therefore f_o's component alone, moving along
the hierarchy's sibling (E^S) and parent/child (E^P) edges — the part of Λ_Φ's
neighbourhood that Eq. 20 does not prune, generated directly instead of generated and
discarded. A branch also ends where R > R(λ_g) + ε_R (Alg. 2 line 6) and, our addition,
where f_o's fingertip would come within 2r + 5 mm of another fingertip (spheres cannot
overlap).

**Reachability R.** Until the synthesis phase's reachability table is available here,
R is the distance (m) from the fingertip centre to the finger's sampled workspace
(:class:`FingertipWorkspace`: forward kinematics over a joint grid, voxelised at 4 mm,
with a Euclidean distance transform), 0 inside it.

**Output.** p̂ is the fingertip centre of the chosen node; a node above level 0 is
represented by its unit nearest to the node mean, so p̂ is always on the surface
offset by r (the paper: "since p̂ is computed in the HFTS, the desired position is on
the object surface"). Each fingertip of ``fingers`` is planned (default both, index and
middle, as the paper); the lower weighted objective wins.

**Load-aware options** (session 10; off by default; the weight experiment uses them since
session 11 with ``capacity_below``: docs/adaptation.md, "Session 11"), from
:mod:`~drake_grasp.adaptation.load_capacity`; both need the object's COM (``com``) and the
upward direction in O (:meth:`GaitSearch.plan`'s ``up_O``; the planner system passes it):

* ``min_margin`` (m): a fingertip is relocated only if the two others hold the object as a
  hanging pendulum with at least this margin (:func:`pendulum_margin`); otherwise that
  finger is not planned.
* ``objective="capacity"``: instead of Eq. 19, the new location maximises the grasp's
  gravity-load capacity (:func:`gravity_capacity`, μ = ``capacity_mu``, point contacts).
  The candidates are the level-0 units inside Alg. 2's bounds (R ≤ R(λ_g) + ε_R, clear of
  the other fingertips) and within ``max_move`` of the fingertip, thinned to about
  ``max_evaluations`` per finger (every k-th, k = ⌊n / max_evaluations⌋); an LP each
  (1–2.5 ms), so a plan costs ~0.1–0.25 s with ``max_move`` = 30 mm (``benchmarks/adaptation.py``:
  median 156 ms against Alg. 2's 1.66 ms; the weight runs of session 10: 176 ms CPU) and
  ~0.3–0.6 s without a limit. A plan improves when its capacity beats the current
  grasp's by ``capacity_gain`` (N per N); its ``objective`` is −capacity. The cones have
  ``capacity_edges`` edges (8, as measured); their phase follows the contacts, so with 8
  edges a candidate's capacity is ~0.1 N/N (median; up to ~0.3) below the 64-edge value, the
  size of ``capacity_gain`` (a review's measurement on spray): part of a plan's "gain" can be
  the linearisation.
* ``capacity_below`` (N per N, session 11; inf: off): with the capacity objective, a grasp whose
  capacity is already at least this is not relocated (no plan improves). Relocations of strong
  grasps lost weight: the jug's grasps (1.25–1.51 N/N on 40 seeds) hold 1.6 kg with force
  adaptation alone, and a relocated jug grasp fell at 0.85–1.5 kg in 9 of 10 runs
  (docs/adaptation.md, "Session 11").
* ``squeeze_cone`` (degrees, session 11; inf: off, also in the weight experiment): with the capacity
  objective, a candidate is considered only if at all three contacts the impedance law's squeeze
  (toward the centroid of the three tip centres) is within this angle of the inward normal.
  Measured at 45° / 50° on the 39 gaited validation jobs: it did not stop the relocated objects
  from falling (11 of 39, as without it) and held less (−170 / +160 g against +2980 g in all).
  That test was confounded: those gaits ended "placed" 9–21 mm short of p̂ (session 12), so the
  filter judged locations the tips never reached. With the tips placed within 6 mm of p̂
  (``SupervisorConfig.gait_place_radius``) it still did not help (session 12: −4.6 g per gated job
  against force on seeds 80–96, session 11's settings +6.1).

**Which fingertips** (``fingers``, session 12; default both, as the paper): the weight experiment
relocates only the middle fingertip. With the capacity objective and the pendulum check the planner
chose the index in 7 of 108 gaits on seeds 20–109, and all 7 dropped the object below 300 g
(session 10, before the pendulum check: 38 of 41); planned for the middle instead, the two on seeds
80–109 held 839 and 639 g (force alone 864 and 609). docs/adaptation.md, "Session 12".
"""

from __future__ import annotations

import dataclasses
import functools
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem
from scipy.spatial import cKDTree

from drake_grasp.adaptation.load_capacity import gravity_capacity, pendulum_margin
from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis.hierarchy import Hierarchy

__all__ = ["FingertipWorkspace", "GaitPlan", "GaitSearch", "GaitingPlanner", "fingertip_workspace", "gait_search_for",
           "gaiting_planner_for", "relocatable_fingers"]

TIP_RADIUS = 0.012
RELOCATABLE = (1, 2)  # index, middle (thumb = 0 stays)

GAIT_OBJECTIVES = ("eq19", "capacity")
FINGER_JOINTS = {0: slice(12, 16), 1: slice(0, 4), 2: slice(4, 8)}


def relocatable_fingers(fingers) -> tuple:
    """``fingers`` as a sorted tuple of distinct fingertips the planner may relocate: a non-empty
    collection of the integers 1 (index) and 2 (middle), never the thumb (0). Raises
    InvalidInputError for anything else (a string, a float, a bool, another fingertip)."""
    message = (f"gaiting fingers must be a non-empty list of the fingertips 1 (index) and 2 (middle), never the "
               f"thumb (0); got {fingers!r}")
    if isinstance(fingers, (str, bytes)) or not hasattr(fingers, "__iter__"):
        raise InvalidInputError(message)
    items = list(fingers)
    if not items or any(isinstance(f, (bool, np.bool_)) or not isinstance(f, (int, np.integer)) or int(f) not in
                        RELOCATABLE for f in items):
        raise InvalidInputError(message)
    return tuple(sorted({int(f) for f in items}))


def _clear_of(candidates, fixed) -> np.ndarray:
    """Whether each candidate tip centre (m, 3) stays 2r + 5 mm from every fixed one (spheres cannot overlap)."""
    return np.min(np.linalg.norm(candidates[:, None] - fixed[None], axis=2), axis=1) > 2 * TIP_RADIUS + 0.005


class FingertipWorkspace:
    """Sampled fingertip-centre workspaces (hand frame H) and their distance fields.

    Args:
        points: per fingertip (thumb, index, middle) the sampled tip centres (n, 3), m.
        voxel: grid spacing (m).
    """

    def __init__(self, points: dict[int, np.ndarray], voxel: float = 0.004):
        from scipy.ndimage import binary_dilation, distance_transform_edt

        self.voxel = float(voxel)
        self._fields = {}
        for f, pts in points.items():
            lo = pts.min(axis=0) - 0.03
            shape = np.ceil((pts.max(axis=0) + 0.03 - lo) / voxel).astype(int) + 1
            occ = np.zeros(shape, bool)
            idx = np.floor((pts - lo) / voxel).astype(int)
            occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
            occ = binary_dilation(occ, iterations=1)  # close the gaps between grid samples
            self._fields[f] = (lo, distance_transform_edt(~occ) * voxel)

    def residual(self, finger: int, p: np.ndarray) -> np.ndarray:
        """R (n,), m: distance from tip centres p (n, 3) in H to ``finger``'s workspace."""
        lo, field = self._fields[finger]
        p = np.atleast_2d(p)
        idx = np.floor((p - lo) / self.voxel).astype(int)
        inside = np.all((idx >= 0) & (idx < np.array(field.shape)), axis=1)
        out = np.empty(len(p))
        c = np.clip(idx, 0, np.array(field.shape) - 1)
        out[:] = field[c[:, 0], c[:, 1], c[:, 2]]
        # Outside the grid: distance to the grid box plus the field at its edge.
        out[~inside] += np.linalg.norm(p[~inside] - (lo + c[~inside] * self.voxel), axis=1)
        return out


@functools.lru_cache(maxsize=2)
def fingertip_workspace(model_set: str = "local", samples_per_joint: int = 7) -> FingertipWorkspace:
    """The workspace of thumb, index and middle from a joint grid (cached per process)."""
    import itertools

    from drake_grasp.station.kinematics import RobotKinematics

    kin = RobotKinematics(model_set)
    lo, hi = kin.hand_limits()
    points = {f: [] for f in FINGER_JOINTS}
    grids = {f: [np.linspace(lo[j], hi[j], samples_per_joint) for j in range(s.start, s.stop)]
             for f, s in FINGER_JOINTS.items()}
    combos = {f: list(itertools.product(*g)) for f, g in grids.items()}
    q = np.zeros(16)
    for k in range(len(combos[1])):
        for f, s in FINGER_JOINTS.items():
            q[s] = combos[f][k]
        tips = kin.fingertips_in_hand(q)  # index, middle, ring, thumb
        points[0].append(tips[3])
        points[1].append(tips[0])
        points[2].append(tips[1])
    return FingertipWorkspace({f: np.array(v) for f, v in points.items()})


@dataclasses.dataclass(frozen=True)
class GaitPlan:
    """A plan: ``finger`` (1 index, 2 middle), ``node`` (level, index), ``p_hat`` (3, m,
    hand frame), the weighted objective, the start objective, nodes explored, wall time
    (s) and the process's CPU time for it (s; on a loaded machine the wall time also
    counts the waits for a core)."""

    finger: int
    node: tuple[int, int]
    p_hat: np.ndarray
    objective: float
    start_objective: float
    nodes_explored: int
    plan_time: float
    cpu_time: float = float("nan")

    @property
    def improves(self) -> bool:
        return self.objective < self.start_objective


class GaitSearch:
    """Alg. 2 over one object's hierarchy (pure numpy; see the module docstring).

    Args:
        hierarchy: G_Φ of the object's fingertip space (object frame O).
        unit_points, unit_normals: the level-0 units (n, 3) the hierarchy was built on.
        workspace: a :class:`FingertipWorkspace`.
        beta: β of Eq. 19 (1: R and L are both metres).
        eps_r: ε_R, m.
        max_nodes: a cap on explored nodes per finger (400: the paper explores 140–280, Fig. 21).
        objective, com, min_margin, max_move, capacity_mu, capacity_gain, capacity_below, squeeze_cone,
            max_evaluations, capacity_edges: the load-aware options of the module docstring (``com`` (3,), m, in O);
            ``max_move``, ``capacity_*`` and ``max_evaluations`` act only with ``objective="capacity"``.
        fingers: the fingertips :meth:`plan` may relocate, a subset of (1, 2) (default both, as the paper;
            the weight experiment relocates only the middle since session 12: docs/adaptation.md).
    """

    def __init__(self, hierarchy: Hierarchy, unit_points, unit_normals, workspace: FingertipWorkspace, *,
                 beta: float = 1.0, eps_r: float = 0.01, max_nodes: int = 400, objective: str = "eq19",
                 com=None, min_margin: float = -np.inf, max_move: float = np.inf, capacity_mu: float = 1.0,
                 capacity_gain: float = 0.2, max_evaluations: int = 120, capacity_edges: int = 8,
                 capacity_below: float = np.inf, squeeze_cone: float = np.inf, fingers=RELOCATABLE):
        def number(name, v):
            try:
                return float(v)
            except (TypeError, ValueError):
                raise InvalidInputError(f"gaiting {name} must be a number, got {v!r}") from None
        beta, eps_r, capacity_mu, capacity_gain, min_margin, max_move, capacity_below = (
            number(n, v) for n, v in (("beta", beta), ("eps_r", eps_r), ("capacity_mu", capacity_mu),
                                      ("capacity_gain", capacity_gain), ("min_margin", min_margin),
                                      ("max_move", max_move), ("capacity_below", capacity_below)))
        squeeze_cone = number("squeeze_cone", squeeze_cone)
        if not (squeeze_cone > 0) or (np.isfinite(squeeze_cone) and squeeze_cone > 90):
            raise InvalidInputError(f"gaiting squeeze_cone must be in (0, 90] degrees (inf: off), got {squeeze_cone}")
        if np.isfinite(squeeze_cone) and objective != "capacity":
            raise InvalidInputError(f"gaiting squeeze_cone acts only with objective='capacity', got {objective!r}")
        if not (capacity_below > 0):  # inf (off) is valid
            raise InvalidInputError(f"gaiting capacity_below must be > 0 (N per N; inf: off), got {capacity_below}")
        if np.isfinite(capacity_below) and objective != "capacity":
            raise InvalidInputError("gaiting capacity_below acts only with objective='capacity' (Eq. 19 knows no "
                                    f"capacity), got objective {objective!r}")
        for name, v in (("beta", beta), ("eps_r", eps_r), ("capacity_mu", capacity_mu),
                        ("capacity_gain", capacity_gain)):
            if not (np.isfinite(v) and v >= 0):
                raise InvalidInputError(f"gaiting {name} must be >= 0, got {v}")
        if objective not in GAIT_OBJECTIVES:
            raise InvalidInputError(f"gaiting objective must be one of {GAIT_OBJECTIVES}, got {objective!r}")
        if not (max_move > 0) or np.isnan(min_margin) or min_margin == np.inf:
            raise InvalidInputError(f"gaiting max_move must be > 0 (m; inf: no limit) and min_margin a finite number "
                                    f"(m; -inf: off); got {max_move}, {min_margin}")
        for name, v, lo in (("max_evaluations", max_evaluations, 1), ("capacity_edges", capacity_edges, 3)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                raise InvalidInputError(f"gaiting {name} must be an integer >= {lo}, got {v!r}")
        self.fingers = relocatable_fingers(fingers)
        self.load_aware = objective == "capacity" or np.isfinite(min_margin)
        com = np.asarray(com if com is not None else np.full(3, np.nan), float)
        if self.load_aware and (com.shape != (3,) or not np.all(np.isfinite(com))):
            raise InvalidInputError(f"the capacity objective and min_margin need the object's com (3,), got {com}")
        self.h, self.workspace = hierarchy, workspace
        self.beta, self.eps_r, self.max_nodes = float(beta), float(eps_r), int(max_nodes)
        self.objective, self.com, self.min_margin, self.max_move = objective, com, float(min_margin), float(max_move)
        self.capacity_mu, self.capacity_gain, self.capacity_below = (float(capacity_mu), float(capacity_gain),
                                                                     float(capacity_below))
        self.squeeze_cone = float(squeeze_cone)
        self.max_evaluations, self.capacity_edges = int(max_evaluations), int(capacity_edges)
        units = np.asarray(unit_points, float)
        normals = np.asarray(unit_normals, float)
        self._units, self._normals = units, normals
        self._unit_tips = units + TIP_RADIUS * normals
        self._unit_tree = cKDTree(self._unit_tips)
        sizes = [hierarchy.level_size(i) for i in range(hierarchy.num_levels)]
        self._offset = np.r_[0, np.cumsum(sizes)]
        n_all = int(self._offset[-1])
        self._level = np.repeat(np.arange(len(sizes)), sizes)
        self._penalty = np.concatenate(hierarchy.penalties)
        # Representative unit of every node: its unit nearest to the node mean.
        rep = np.empty(n_all, int)
        for level in range(hierarchy.num_levels):
            labels = hierarchy.labels[level]
            mean = hierarchy.positions[level][labels]
            d = np.linalg.norm(units - mean, axis=1)
            order = np.lexsort((d, labels))
            first = order[np.r_[True, labels[order][1:] != labels[order][:-1]]]
            rep[self._offset[level] + labels[first]] = first
        self._tips = self._unit_tips[rep]  # (n_all, 3) fingertip centre per node, O
        self._rep = rep
        neighbours = []
        for level in range(hierarchy.num_levels):
            for j in range(sizes[level]):
                nb = [self._offset[level] + hierarchy.siblings(level, j)]
                if level < hierarchy.top:
                    nb.append([self._offset[level + 1] + hierarchy.parent(level, j)])
                if level > 0:
                    nb.append(self._offset[level - 1] + hierarchy.children(level, j))
                neighbours.append(np.concatenate(nb).astype(int))
        self._neighbours = neighbours

    def current_units(self, tips_O: np.ndarray) -> np.ndarray:
        """Level-0 unit per fingertip (3,) for tip centres in O."""
        return self._unit_tree.query(np.asarray(tips_O, float))[1]

    def margin(self, finger: int, units, up_O) -> float:
        """Pendulum margin (m) of the two contacts left when ``finger`` lifts (``units``: the
        current level-0 unit per fingertip)."""
        a, b = [int(units[i]) for i in range(3) if i != finger]
        if a == b or np.allclose(self._units[a], self._units[b]):  # both tips on one unit: no pinch to judge
            return -np.inf
        return pendulum_margin(self._units[a], self._units[b], self.com, up_O)

    def plan_finger(self, finger: int, tips_H: np.ndarray, X_HO: RigidTransform, L_star, up_O=None) -> GaitPlan:
        """Alg. 2 for one fingertip (1 index, 2 middle); tips_H (3, 3) thumb, index, middle;
        ``up_O`` the upward direction in O (needed by the load-aware options)."""
        if finger not in RELOCATABLE:
            raise InvalidInputError(f"only index (1) or middle (2) may be relocated, got {finger}")
        start_time, start_cpu = time.perf_counter(), time.process_time()
        tips_H = np.asarray(tips_H, float)
        L_star = np.asarray(L_star, float)
        X_OH = X_HO.inverse()
        tips_O = (X_OH.rotation().matrix() @ tips_H.T).T + X_OH.translation()
        units = self.current_units(tips_O)
        R_HO, p_HO = X_HO.rotation().matrix(), X_HO.translation()
        others = [i for i in range(3) if i != finger]
        if self.load_aware:
            up_O = np.asarray(up_O if up_O is not None else np.full(3, np.nan), float)
            if up_O.shape != (3,) or not np.all(np.isfinite(up_O)):
                raise InvalidInputError(f"the load-aware gait options need up_O (3,), got {up_O}")
            if self.margin(finger, units, up_O) < self.min_margin:  # the other two would let it turn over
                return GaitPlan(finger=finger, node=(0, int(self.h.labels[0][units[finger]])), p_hat=tips_H[finger],
                                objective=np.inf, start_objective=np.inf, nodes_explored=0,
                                plan_time=time.perf_counter() - start_time,
                                cpu_time=time.process_time() - start_cpu)
            if self.objective == "capacity":
                return self._plan_capacity(finger, tips_H, X_HO, units, up_O, start_time, start_cpu)
        nodes0 = self.h.labels[0][units]  # level-0 node of each current unit
        w_fixed = float(np.min(self.h.penalties[0][nodes0[others]]))
        fixed_H = tips_H[others]

        def evaluate(nodes):
            cand = self._tips[nodes] @ R_HO.T + p_HO  # (m, 3) in H
            R = self.workspace.residual(finger, cand)
            tips = np.repeat(tips_H[None], len(nodes), axis=0)
            tips[:, finger] = cand
            L = np.linalg.norm(tips - tips.mean(axis=1, keepdims=True), axis=2)
            w = np.minimum(self._penalty[nodes], w_fixed)
            theta = (np.linalg.norm(L - L_star, axis=1) + self.beta * R) / w
            clear = _clear_of(cand, fixed_H)
            return theta, R, clear, cand

        start = int(nodes0[finger])  # level 0 starts at global id 0
        theta0, R0, _, cand0 = evaluate(np.array([start]))
        best, best_theta, best_p = start, float(theta0[0]), cand0[0]
        visited = np.zeros(len(self._tips), bool)
        visited[start] = True
        frontier = self._neighbours[start]
        explored = 0
        while len(frontier) and explored < self.max_nodes:
            frontier = np.unique(frontier[~visited[frontier]])
            if not len(frontier):
                break
            frontier = frontier[: self.max_nodes - explored]
            visited[frontier] = True
            explored += len(frontier)
            theta, R, clear, cand = evaluate(frontier)
            keep = (R <= R0[0] + self.eps_r) & clear
            if np.any(keep):
                k = np.flatnonzero(keep)[np.argmin(theta[keep])]
                if theta[k] < best_theta:
                    best, best_theta, best_p = int(frontier[k]), float(theta[k]), cand[k]
            nxt = [self._neighbours[n] for n in frontier[keep]]
            frontier = np.concatenate(nxt) if nxt else np.empty(0, int)
        level = int(self._level[best])
        return GaitPlan(finger=finger, node=(level, int(best - self._offset[level])), p_hat=np.asarray(best_p),
                        objective=best_theta, start_objective=float(theta0[0]), nodes_explored=explored,
                        plan_time=time.perf_counter() - start_time, cpu_time=time.process_time() - start_cpu)

    def _plan_capacity(self, finger, tips_H, X_HO, units, up_O, start_time, start_cpu) -> GaitPlan:
        """The ``capacity`` objective (module docstring)."""
        R_HO, p_HO = X_HO.rotation().matrix(), X_HO.translation()
        others = [i for i in range(3) if i != finger]
        current = gravity_capacity(self._units[units], self._normals[units], up_O, self.com, mu=self.capacity_mu,
                                   num_edges=self.capacity_edges)
        node0 = (0, int(self.h.labels[0][units[finger]]))

        def stay() -> GaitPlan:  # no relocation improves: the fingertip stays
            return GaitPlan(finger=finger, node=node0, p_hat=tips_H[finger], objective=-current,
                            start_objective=-current - self.capacity_gain, nodes_explored=0,
                            plan_time=time.perf_counter() - start_time, cpu_time=time.process_time() - start_cpu)
        if current >= self.capacity_below:  # strong enough already: no candidate is screened
            return stay()
        cand_H = self._unit_tips @ R_HO.T + p_HO
        R = self.workspace.residual(finger, cand_H)
        R0 = float(self.workspace.residual(finger, tips_H[finger][None])[0])
        clear = _clear_of(cand_H, tips_H[others])
        near = np.linalg.norm(cand_H - tips_H[finger], axis=1) <= self.max_move
        ok = np.flatnonzero((R <= R0 + self.eps_r) & clear & near)
        if np.isfinite(self.squeeze_cone):
            ok = ok[self._squeeze_angle(finger, units, ok) <= self.squeeze_cone]
        ok = ok[:: max(1, len(ok) // self.max_evaluations)]  # every k-th: about max_evaluations (at most 2x)
        if not len(ok):  # nowhere to go
            return stay()
        pts = np.repeat(self._units[units][None], len(ok), axis=0)
        nrm = np.repeat(self._normals[units][None], len(ok), axis=0)
        pts[:, finger], nrm[:, finger] = self._units[ok], self._normals[ok]
        cap = gravity_capacity(pts, nrm, up_O, self.com, mu=self.capacity_mu, num_edges=self.capacity_edges)
        k = int(np.argmax(cap))
        return GaitPlan(finger=finger, node=(0, int(self.h.labels[0][ok[k]])), p_hat=np.asarray(cand_H[ok[k]]),
                        objective=-float(cap[k]), start_objective=-current - self.capacity_gain,
                        nodes_explored=len(ok), plan_time=time.perf_counter() - start_time,
                        cpu_time=time.process_time() - start_cpu)

    def _squeeze_angle(self, finger: int, units, candidates) -> np.ndarray:
        """(m,) degrees: for each candidate unit of ``finger``, the largest angle over the three
        contacts between the impedance law's squeeze (toward the centroid of the three tip centres)
        and the inward surface normal (``squeeze_cone``)."""
        tips = np.repeat(self._unit_tips[units][None], len(candidates), axis=0)  # (m, 3, 3), O
        normals = np.repeat(self._normals[units][None], len(candidates), axis=0)
        tips[:, finger], normals[:, finger] = self._unit_tips[candidates], self._normals[candidates]
        d = tips.mean(axis=1, keepdims=True) - tips
        cos = -np.sum(normals * d, axis=2) / np.maximum(np.linalg.norm(d, axis=2), 1e-12)
        return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max(axis=1)

    def plan(self, tips_H, X_HO, L_star, up_O=None) -> GaitPlan:
        """Plans each fingertip of ``fingers`` (default index and middle) and keeps the lower weighted
        objective (HFTS §V)."""
        t0, c0 = time.perf_counter(), time.process_time()
        plans = [self.plan_finger(f, tips_H, X_HO, L_star, up_O) for f in self.fingers]
        best = min(plans, key=lambda p: p.objective)
        return dataclasses.replace(best, nodes_explored=sum(p.nodes_explored for p in plans),
                                   plan_time=time.perf_counter() - t0, cpu_time=time.process_time() - c0)


class GaitingPlanner(LeafSystem):
    """Plans a gait whenever the supervisor's request id changes (checked every ``period`` s).

    Ports:
        input ``gait_request`` (4): request id, L* (3, m).
        input ``fingertip_positions`` (9, m): thumb, index, middle tip centres in H.
        input ``body_poses`` (list of RigidTransform): the station's X_WB (object and hand).
        output ``gait_plan`` (8): request id answered, fingertip (1 index, 2 middle, -1 no
            improvement), p̂ (3, m, H), weighted objective, plan time (ms), nodes explored.
    """

    def __init__(self, search: GaitSearch, *, object_body_index, hand_body_index, period: float = 0.01):
        super().__init__()
        self.search = search
        self._obj, self._hand = int(object_body_index), int(hand_body_index)
        self._request = self.DeclareVectorInputPort("gait_request", 4)
        self._tips = self.DeclareVectorInputPort("fingertip_positions", 9)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._state = self.DeclareDiscreteState(np.r_[0.0, -1.0, np.zeros(6)])
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        self.DeclareVectorOutputPort("gait_plan", BasicVector(8), lambda c, o: o.SetFromVector(
            c.get_discrete_state(self._state).value()), {self.discrete_state_ticket(self._state)})
        self.plans: list[GaitPlan] = []  # every plan made, for statistics (Fig. 21)

    def _update(self, context, discrete_state):
        request = self._request.Eval(context)
        current = discrete_state.get_vector(self._state).value()
        if int(request[0]) == int(current[0]) or int(request[0]) <= 0:
            return
        poses = self._poses.Eval(context)
        X_HO = poses[self._hand].inverse() @ poses[self._obj]
        tips = self._tips.Eval(context).reshape(3, 3)
        up_O = poses[self._obj].rotation().matrix().T @ np.array([0.0, 0.0, 1.0])
        plan = self.search.plan(tips, X_HO, request[1:4], up_O)
        self.plans.append(plan)
        finger = plan.finger if plan.improves else -1
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            np.r_[request[0], finger, plan.p_hat, plan.objective, 1000 * plan.plan_time, plan.nodes_explored])


_SEARCH_CACHE: dict = {}


def gait_search_for(grasp_object, *, model_set: str = "local", num_samples: int = 3000, seed: int = 0,
                    **search_args) -> GaitSearch:
    """The :class:`GaitSearch` of an object (fingertip space, hierarchy), cached per process."""
    from drake_grasp.synthesis import build_hierarchy, fingertip_space

    if "fingers" in search_args:  # one cache entry for [2], (2,), {2}
        search_args = {**search_args, "fingers": relocatable_fingers(search_args["fingers"])}
    key = (grasp_object.name, model_set, num_samples, seed, tuple(sorted(search_args.items())))
    if key not in _SEARCH_CACHE:
        fs = fingertip_space(grasp_object.mesh, num_samples=num_samples, seed=seed)
        h = build_hierarchy(fs.points, fs.normals, fs.penalty, seed=seed)
        _SEARCH_CACHE[key] = GaitSearch(h, fs.points, fs.normals, fingertip_workspace(model_set),
                                        com=grasp_object.com, **search_args)
    return _SEARCH_CACHE[key]


def gaiting_planner_for(station, **kwargs) -> GaitingPlanner:
    """A :class:`GaitingPlanner` for the station's object (see :func:`gait_search_for`)."""
    search = gait_search_for(station.grasp_object, model_set=station.scenario.models, **kwargs)
    hand = station.plant.GetBodyByName("hand_root", station.robot.allegro)
    return GaitingPlanner(search, object_body_index=station.object_body.index(), hand_body_index=hand.index())

"""Finger gaiting by breadth-first search in the HFTS (HFTS §V, Eqs. 19–20, Alg. 2).

For the fingertip f_o to relocate (index or middle; never the thumb, which alone opposes
the other two) the search starts from the current contacts λ_g and returns a new
location p̂ minimising the penalty-weighted objective of Eq. 19,

    θ*(λ) / w_λ = (‖L(λ) − L*‖ + β R(λ)) / w_λ,

with L(λ) the rest lengths (:func:`~drake_grasp.adaptation.virtual_frame.rest_lengths`)
of the fingertip centres of λ, L* the target from the stability model, R the
reachability residual of f_o's fingertip and w_λ the node penalty (Eq. 7).

Each fingertip centre is matched to the level-0 unit whose fingertip centre p_u + r n_u is
nearest (r = 12 mm). **Pruning (Eq. 20):** only f_o's component may differ from λ_g, so the
search state is f_o's component alone, moving along the hierarchy's sibling (E^S) and
parent/child (E^P) edges. A branch ends where R > R(λ_g) + ε_R (Alg. 2 line 6) and, our
addition, where f_o's tip would come within 2r + 5 mm of another tip. R (m) is the distance
to the finger's sampled workspace (:mod:`~drake_grasp.adaptation.workspace`).
p̂ is the fingertip centre of the chosen node's unit nearest to the node mean (on the
surface offset by r). Each fingertip of ``fingers`` is planned; the lower objective wins.

**Load-aware options** (:class:`GaitSearchConfig`; off by default; they need the object's
COM and the upward direction in O, which the planner system passes): ``min_margin`` (m)
plans a fingertip only if the two others hold the object as a hanging pendulum with that
margin (:func:`~drake_grasp.adaptation.load_capacity.pendulum_margin`);
``objective="capacity"`` maximises the grasp's gravity-load capacity
(:func:`~drake_grasp.adaptation.load_capacity.gravity_capacity`, an LP per candidate) over
the level-0 units inside Alg. 2's bounds within ``max_move``, thinned to about
``max_evaluations``; a plan improves when it beats the current capacity by
``capacity_gain`` (N per N; with 8 cone edges a candidate's capacity is ~0.1 N/N below the
64-edge value); ``capacity_below`` leaves grasps that already carry that much alone.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem
from scipy.spatial import cKDTree

from drake_grasp.adaptation.gait_search_config import RELOCATABLE, GaitSearchConfig, relocatable_fingers
from drake_grasp.adaptation.load_capacity import gravity_capacity, pendulum_margin
from drake_grasp.adaptation.workspace import FingertipWorkspace, fingertip_workspace
from drake_grasp.errors import InvalidInputError
from drake_grasp.models.allegro import TIP_RADIUS
from drake_grasp.synthesis.hierarchy import Hierarchy

__all__ = ["FingertipWorkspace", "GaitPlan", "GaitSearch", "GaitSearchConfig", "GaitingPlanner", "fingertip_workspace",
           "gait_search_for", "gaiting_planner_for", "relocatable_fingers"]


def _clear_of(candidates, fixed) -> np.ndarray:
    """Whether each candidate tip centre (m, 3) stays 2r + 5 mm from every fixed one (spheres cannot overlap)."""
    return np.min(np.linalg.norm(candidates[:, None] - fixed[None], axis=2), axis=1) > 2 * TIP_RADIUS + 0.005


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
        com: the object's centre of mass (3,), m, in O (needed by the load-aware options).
        config: the search's options (default :class:`GaitSearchConfig`'s).
        **options: :class:`GaitSearchConfig` fields, on top of ``config``.
    """

    def __init__(self, hierarchy: Hierarchy, unit_points, unit_normals, workspace: FingertipWorkspace, *,
                 com=None, config: GaitSearchConfig | None = None, **options):
        base = dataclasses.asdict(config) if config is not None else {}
        names = {f.name for f in dataclasses.fields(GaitSearchConfig)}
        unknown = sorted(set(options) - names)
        if unknown:
            raise InvalidInputError(f"unknown gait planner option(s) {unknown}; valid: {sorted(names)}")
        self.config = cfg = GaitSearchConfig(**{**base, **options}).validate()
        self.fingers = cfg.fingers
        self.load_aware = cfg.objective == "capacity" or np.isfinite(cfg.min_margin)
        com = np.asarray(com if com is not None else np.full(3, np.nan), float)
        if self.load_aware and (com.shape != (3,) or not np.all(np.isfinite(com))):
            raise InvalidInputError(f"the capacity objective and min_margin need the object's com (3,), got {com}")
        self.h, self.workspace = hierarchy, workspace
        self.beta, self.eps_r, self.max_nodes = cfg.beta, cfg.eps_r, int(cfg.max_nodes)
        self.objective, self.com, self.min_margin, self.max_move = cfg.objective, com, cfg.min_margin, cfg.max_move
        self.capacity_mu, self.capacity_gain, self.capacity_below = cfg.capacity_mu, cfg.capacity_gain, cfg.capacity_below
        self.max_evaluations, self.capacity_edges = int(cfg.max_evaluations), int(cfg.capacity_edges)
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
                    config: GaitSearchConfig | None = None, **options) -> GaitSearch:
    """The :class:`GaitSearch` of an object (fingertip space, hierarchy) with ``config`` and
    ``options`` (:class:`GaitSearchConfig` fields on top), cached per process."""
    from drake_grasp.synthesis import build_hierarchy, fingertip_space

    names = {f.name for f in dataclasses.fields(GaitSearchConfig)}
    unknown = sorted(set(options) - names)
    if unknown:
        raise InvalidInputError(f"unknown gait planner option(s) {unknown}; valid: {sorted(names)}")
    cfg = GaitSearchConfig(**{**(dataclasses.asdict(config) if config is not None else {}), **options}).validate()
    key = (grasp_object.name, model_set, num_samples, seed, tuple(sorted(dataclasses.asdict(cfg).items())))
    if key not in _SEARCH_CACHE:
        fs = fingertip_space(grasp_object.mesh, num_samples=num_samples, seed=seed)
        h = build_hierarchy(fs.points, fs.normals, fs.penalty, seed=seed)
        _SEARCH_CACHE[key] = GaitSearch(h, fs.points, fs.normals, fingertip_workspace(model_set),
                                        com=grasp_object.com, config=cfg)
    return _SEARCH_CACHE[key]


def gaiting_planner_for(station, **kwargs) -> GaitingPlanner:
    """A :class:`GaitingPlanner` for the station's object (see :func:`gait_search_for`)."""
    search = gait_search_for(station.grasp_object, model_set=station.scenario.models, **kwargs)
    hand = station.plant.GetBodyByName("hand_root", station.robot.allegro)
    return GaitingPlanner(search, object_body_index=station.object_body.index(), hand_body_index=hand.index())

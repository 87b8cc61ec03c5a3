"""The Hierarchical Fingertip Space Λ_Φ for three fingertips, explored lazily (HFTS Eqs. 6–9).

A node λ = (level, (j_thumb, j_index, j_middle)) picks one node of the surrogate
hierarchy G_Φ per fingertip at the same level. All three fingertips share one
hierarchy (one object surface), so Λ_Φ = G_Φ × G_Φ × G_Φ (Eq. 6). The Allegro ring
finger takes no contact in synthesis (the paper's grasps are three-fingertip grasps); it
stays clear of the object during enclose.

The product graph is never built (it has ~n³ nodes per level). Edges are generated on
demand (Eq. 8):

* parent/child: every component moves one level, to its parent / one of its children;
* same level: every component is identical or a sibling (E^S of Eq. 3) of the
  original, and at least one differs.

Node quality Q(λ) is the Ferrari–Canny epsilon of the three nodes' mean positions and
normals (:func:`drake_grasp.synthesis.quality.epsilon`), with one torque scale for the
whole object; the node penalty is Eq. 7, w* = min of the three node penalties. The
reachability residual R and Alg. 1 are not part of this module.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from typing import NamedTuple

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis.hierarchy import Hierarchy
from drake_grasp.synthesis.quality import epsilon

__all__ = ["FINGERS", "HFTSGraph", "HFTSNode"]

FINGERS = ("thumb", "index", "middle")


class HFTSNode(NamedTuple):
    """λ_{i,j}: a hierarchy level i and one hierarchy node per fingertip (thumb, index, middle).

    A named tuple (hashable, ordered by (level, nodes)): it keys the per-run node caches, and
    tuple hashing is done in C (a frozen dataclass's ``__hash__`` was ~4 % of a run's CPU).
    """

    level: int
    nodes: tuple[int, int, int]


class HFTSGraph:
    """Lazy product graph Λ_Φ over three fingertips with node quality and penalty.

    Args:
        hierarchy: the surrogate hierarchy G_Φ of the object's fingertip space.
        mu: friction coefficient for Q.
        num_edges: friction-cone edges for Q.
        center: torque reference (3,), m; default the mean of all fingertip units.
            Pass the object's centre of mass (``GraspObject.com``) when known.
        torque_scale: λ (1/m) for Q; default 1 / (largest unit distance from ``center``),
            one value for every node so qualities are comparable.
        tilt: rad; > 0: triples with two parallel normals (singular tangent wrenches, half
            of all triples on a box) get the epsilon of normals tilted by this much instead
            of qhull's (:func:`~drake_grasp.synthesis.quality.epsilon`); 0: exact.
    """

    def __init__(self, hierarchy: Hierarchy, *, mu: float = 0.5, num_edges: int = 8,
                 center: Sequence[float] | None = None, torque_scale: float | None = None,
                 tilt: float = 0.0):
        self.hierarchy = hierarchy
        self.tilt = float(tilt)  # rad, ``epsilon(..., tilt=...)`` for triples with parallel normals
        units = hierarchy.positions[0]
        self.center = units.mean(axis=0) if center is None else np.asarray(center, dtype=float)
        if self.center.shape != (3,) or not np.all(np.isfinite(self.center)):
            raise InvalidInputError(f"center must be a finite (3,) point in m; got {center}")
        if torque_scale is None:
            reach = np.linalg.norm(units - self.center, axis=1).max()
            torque_scale = 1.0 / reach if reach > 0 else 1.0
        self.mu, self.num_edges, self.torque_scale = float(mu), int(num_edges), float(torque_scale)
        epsilon(np.zeros((3, 3)) + np.eye(3), np.eye(3), mu=self.mu, num_edges=self.num_edges,
                torque_scale=self.torque_scale)  # validates mu, num_edges, torque_scale
        self._quality: dict[HFTSNode, float] = {}
        self._option_cache: dict[tuple[int, int], np.ndarray] = {}

    # ------------------------------------------------------------------ structure

    @property
    def num_levels(self) -> int:
        return self.hierarchy.num_levels

    def level_size(self, level: int) -> int:
        """|(V_Λ)_i| = |(V_Φ)_i|³ (Eq. 9), never materialised."""
        return self.hierarchy.level_size(level) ** 3

    def random_node(self, level: int, rng: np.random.Generator) -> HFTSNode:
        """A uniformly random node of (Λ_Φ)_level with three distinct hierarchy nodes if possible."""
        size = self.hierarchy.level_size(level)
        nodes = rng.choice(size, size=3, replace=size < 3)
        return HFTSNode(level, tuple(int(j) for j in nodes))

    def parent(self, node: HFTSNode) -> HFTSNode:
        if node.level == self.hierarchy.top:
            raise InvalidInputError("the top-level node has no parent")
        return HFTSNode(node.level + 1, tuple(self.hierarchy.parent(node.level, j) for j in node.nodes))

    def children(self, node: HFTSNode) -> Iterator[HFTSNode]:
        """All children (product of the components' children), generated lazily."""
        lists = [self.hierarchy.children(node.level, j) for j in node.nodes]
        for combo in itertools.product(*lists):
            yield HFTSNode(node.level - 1, tuple(int(j) for j in combo))

    def random_child(self, node: HFTSNode, rng: np.random.Generator) -> HFTSNode:
        if node.level == 0:
            raise InvalidInputError("a level-0 node has no children")
        return HFTSNode(node.level - 1, tuple(
            int(rng.choice(self.hierarchy.children(node.level, j))) for j in node.nodes))

    def neighbours(self, node: HFTSNode) -> Iterator[HFTSNode]:
        """Same-level neighbours (E^S_Λ of Eq. 8), generated lazily."""
        options = [np.concatenate([[j], self.hierarchy.siblings(node.level, j)]) for j in node.nodes]
        for combo in itertools.product(*options):
            combo = tuple(int(j) for j in combo)
            if combo != node.nodes:
                yield HFTSNode(node.level, combo)

    def random_neighbour(self, node: HFTSNode, rng: np.random.Generator) -> HFTSNode | None:
        """A uniformly random same-level neighbour, or None if the node has none."""
        options = [np.concatenate([[j], self.hierarchy.siblings(node.level, j)]) for j in node.nodes]
        if all(len(o) == 1 for o in options):
            return None
        while True:  # rejection of the node itself: probability < 1/2 per draw
            combo = tuple(int(rng.choice(o)) for o in options)
            if combo != node.nodes:
                return HFTSNode(node.level, combo)

    def _options(self, level: int, j: int) -> np.ndarray:
        """[j, siblings of j...] at one level, cached (the same-level moves of one component)."""
        key = (level, j)
        out = self._option_cache.get(key)
        if out is None:
            out = self._option_cache[key] = np.concatenate([[j], self.hierarchy.siblings(level, j)]).astype(int)
        return out

    def random_neighbours(self, node: HFTSNode, count: int, rng: np.random.Generator) -> list[HFTSNode]:
        """``count`` uniformly random same-level neighbours (with repetition), drawn in one batch.

        The same distribution as ``count`` calls of :meth:`random_neighbour`; empty when the
        node has none.
        """
        options = [self._options(node.level, j) for j in node.nodes]
        if all(len(o) == 1 for o in options) or count < 1:
            return []
        combos = np.empty((count, 3), int)
        todo = np.arange(count)
        while len(todo):  # rejection of the node itself, as in random_neighbour
            draw = np.stack([o[rng.integers(len(o), size=len(todo))] for o in options], axis=1)
            combos[todo] = draw
            todo = todo[np.all(draw == np.array(node.nodes), axis=1)]
        return [HFTSNode(node.level, (a, b, c)) for a, b, c in combos.tolist()]

    def child_batch(self, node: HFTSNode, count: int, rng: np.random.Generator) -> list[HFTSNode]:
        """All children when there are at most ``count``, else ``count`` random ones (with repetition)."""
        if node.level == 0:
            raise InvalidInputError("a level-0 node has no children")
        lists = [self.hierarchy.children(node.level, j) for j in node.nodes]
        if int(np.prod([len(c) for c in lists])) <= count:
            return list(self.children(node))
        combos = np.stack([c[rng.integers(len(c), size=count)] for c in lists], axis=1)
        return [HFTSNode(node.level - 1, (a, b, c)) for a, b, c in combos.tolist()]

    # ------------------------------------------------------------------ values

    def contacts(self, node: HFTSNode) -> tuple[np.ndarray, np.ndarray]:
        """Mean positions (3, 3) in m and mean outward normals (3, 3) of the node's components."""
        idx = list(node.nodes)
        return self.hierarchy.positions[node.level][idx], self.hierarchy.normals[node.level][idx]

    def penalty(self, node: HFTSNode) -> float:
        """Eq. 7: w* = min over fingertips of the node penalties (Eq. 5)."""
        return float(self.hierarchy.penalties[node.level][list(node.nodes)].min())

    def quality(self, nodes: HFTSNode | Sequence[HFTSNode]) -> float | np.ndarray:
        """Q(λ): epsilon of the mean contacts, cached; one node -> float, a list -> (B,)."""
        out = np.maximum(self.margin(nodes), 0.0)
        return float(out) if isinstance(nodes, HFTSNode) else out

    def margin_of(self, nodes: Sequence[HFTSNode], points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """:meth:`margin` of nodes whose contacts (B, 3, 3) and normals the caller already has (cached)."""
        todo = [k for k, nd in enumerate(nodes) if nd not in self._quality]
        if todo:
            q = epsilon(points[todo], normals[todo], mu=self.mu, num_edges=self.num_edges,
                        torque_scale=self.torque_scale, center=self.center, signed=True, tilt=self.tilt)
            self._quality.update(zip([nodes[k] for k in todo], q.tolist()))
        return np.array([self._quality[nd] for nd in nodes])

    def margin(self, nodes: HFTSNode | Sequence[HFTSNode]) -> float | np.ndarray:
        """Signed epsilon (``epsilon(..., signed=True)``): Q where force closure, else <= 0, cached."""
        single = isinstance(nodes, HFTSNode)
        nodes = [nodes] if single else list(nodes)
        todo = [nd for nd in dict.fromkeys(nodes) if nd not in self._quality]
        if todo:
            pn = [self.contacts(nd) for nd in todo]
            q = epsilon(np.stack([p for p, _ in pn]), np.stack([n for _, n in pn]), mu=self.mu,
                        num_edges=self.num_edges, torque_scale=self.torque_scale, center=self.center,
                        signed=True, tilt=self.tilt)
            self._quality.update(zip(todo, q.tolist()))
        out = np.array([self._quality[nd] for nd in nodes])
        return float(out[0]) if single else out

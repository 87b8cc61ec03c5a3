"""The surrogate hierarchy G_Φ of one fingertip space (HFTS §III-A, Eqs. 3–5).

Levels follow the paper: level 0 holds single fingertip units, level l-1 the root.
Every level is a partition of all units, so a level is stored as one label per unit
(``labels[i][u]`` is the node of unit u at level i), with each node's parent in the
level above.

Building (top-down):

* the root splits into 20 partitions (``top_partitions``), every node below into 4
  (``branching``), by k-means (scikit-learn ``KMeans``, ``random_state`` from the seed)
  on the feature ``(p, normal_scale · n)``: position in m and the unit normal scaled by
  ``normal_scale`` m (default 0.03 m, so normals 1 rad apart weigh like points 3 cm
  apart). The paper's Gaussian-process normal filter is not implemented: mesh normals
  carry no sensor noise.
* a node with at most T_p units (``max_leaf_units``) is split into all its units;
* a single-unit node is copied to the next level down while other nodes still split,
  so the tree is balanced: every leaf is a single unit at level 0 and every level
  covers all units (a valid surrogate at each level). Copies count as nodes of their
  level in :attr:`Hierarchy.num_nodes`.

Edges (Eq. 3): parent–child edges E^P, and sibling edges E^S between nodes of one
level whose hop distance along E^P is at most h. In a tree two nodes of one level are
2k hops apart when their nearest common ancestor is k levels up, so with h = 4 the
siblings of a node are the other nodes with the same grandparent (same parent: 2 hops;
same grandparent: 4 hops). Node means (position, normalised normal) and the node
penalty, the mean of its units' penalties (Eq. 5), are stored per level.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
from sklearn.cluster import KMeans

from drake_grasp.errors import InvalidInputError

__all__ = ["Hierarchy", "build_hierarchy"]


@dataclasses.dataclass(frozen=True)
class Hierarchy:
    """A balanced partition tree of fingertip units (level 0 = units, level l-1 = root).

    Attributes:
        labels: per level, the node index of every unit, (n_units,) ints.
        parents: per level, the parent index (in the level above) of every node; -1 at the root.
        positions: per level, mean unit position of every node (n_i, 3), m (Eq. 5's p).
        normals: per level, normalised mean unit normal of every node (n_i, 3).
        penalties: per level, mean unit penalty of every node (n_i,) (Eq. 5).
        sizes: per level, number of units in every node (n_i,).
        hop_limit: h of Eq. 3.
    """

    labels: tuple[np.ndarray, ...]
    parents: tuple[np.ndarray, ...]
    positions: tuple[np.ndarray, ...]
    normals: tuple[np.ndarray, ...]
    penalties: tuple[np.ndarray, ...]
    sizes: tuple[np.ndarray, ...]
    hop_limit: int
    _children: tuple[tuple[np.ndarray, ...], ...] = dataclasses.field(repr=False)
    _groups: tuple[np.ndarray, ...] = dataclasses.field(repr=False)

    @property
    def num_levels(self) -> int:
        """Levels including the root (the paper's #Levels)."""
        return len(self.labels)

    @property
    def num_units(self) -> int:
        return len(self.labels[0])

    @property
    def num_nodes(self) -> int:
        """Nodes over all levels, copies of single units included (the paper's #Nodes)."""
        return int(sum(len(s) for s in self.sizes))

    @property
    def top(self) -> int:
        return self.num_levels - 1

    def level_size(self, level: int) -> int:
        return len(self.sizes[self._level(level)])

    def units(self, level: int, node: int) -> np.ndarray:
        """Indices of the fingertip units in a node."""
        return np.flatnonzero(self.labels[self._level(level)] == node)

    def children(self, level: int, node: int) -> np.ndarray:
        """Child nodes (at ``level - 1``); empty at level 0."""
        level = self._level(level)
        return self._children[level][node] if level > 0 else np.empty(0, dtype=int)

    def parent(self, level: int, node: int) -> int:
        return int(self.parents[self._level(level)][node])

    def siblings(self, level: int, node: int) -> np.ndarray:
        """Nodes of the same level within ``hop_limit`` hops along parent–child edges (E^S)."""
        level = self._level(level)
        group = self._groups[level]
        out = np.flatnonzero(group == group[node])
        return out[out != node]

    def hops(self, level: int, a: int, b: int) -> int:
        """Hop distance along E^P between two nodes of one level."""
        level = self._level(level)
        up = 0
        while a != b:
            a, b = self.parents[level + up][a], self.parents[level + up][b]
            up += 1
        return 2 * up

    def stats(self) -> dict:
        """The paper's Fig. 14 columns: #Units, #Levels, #Nodes (and nodes per level)."""
        return {"units": self.num_units, "levels": self.num_levels, "nodes": self.num_nodes,
                "nodes_per_level": [len(s) for s in self.sizes]}

    def _level(self, level: int) -> int:
        if not 0 <= level < self.num_levels:
            raise InvalidInputError(f"level must be in [0, {self.num_levels - 1}]; got {level}")
        return level


def _kmeans(features: np.ndarray, k: int, seed: int) -> np.ndarray:
    with warnings.catch_warnings():  # duplicate points: fewer distinct clusters is fine
        warnings.simplefilter("ignore")
        labels = KMeans(n_clusters=k, n_init=1, random_state=seed).fit(features).labels_
    return np.unique(labels, return_inverse=True)[1]  # drop empty clusters


def build_hierarchy(
    points: np.ndarray,
    normals: np.ndarray,
    penalties: np.ndarray | None = None,
    *,
    max_leaf_units: int = 10,
    top_partitions: int = 20,
    branching: int = 4,
    hop_limit: int = 4,
    normal_scale: float = 0.03,
    seed: int = 0,
) -> Hierarchy:
    """Partition fingertip units recursively into a balanced tree (HFTS Eqs. 3–5).

    Args:
        points: unit positions (n, 3), m; e.g. ``FingertipSpace.points``.
        normals: unit outward normals (n, 3).
        penalties: Eq. 2 weights (n,); default all 1.
        max_leaf_units: T_p; a node with at most this many units splits into its units.
        top_partitions: partitions of the root (20 in the paper).
        branching: partitions of every other node (4 in the paper).
        hop_limit: h of Eq. 3 (4 in the paper).
        normal_scale: length (m) that one unit of normal difference weighs in clustering.
        seed: ``random_state`` base of the k-means calls (an int).

    Raises:
        InvalidInputError: shapes, NaN, no units, or a parameter out of range.
    """
    points, normals, penalties = _checked(points, normals, penalties, max_leaf_units=max_leaf_units,
                                          top_partitions=top_partitions, branching=branching,
                                          hop_limit=hop_limit, normal_scale=normal_scale, seed=seed)
    features = np.hstack([points, normal_scale * normals])
    top_down = _split_top_down(features, max_leaf_units, top_partitions, branching, seed)
    bottom_up = top_down[::-1]
    labels = tuple(lab for lab, _ in bottom_up)
    # parents[i] maps level-i nodes to level i+1; the parent arrays were stored with the child level.
    parents = tuple(par for _, par in top_down[1:][::-1]) + (np.array([-1]),)
    sizes, positions, mean_normals, mean_penalties, children = _node_means(labels, parents, points, normals,
                                                                           penalties)
    groups = _sibling_groups(parents, sizes, hop_limit)
    return Hierarchy(labels=labels, parents=parents, positions=tuple(positions),
                     normals=tuple(mean_normals), penalties=tuple(mean_penalties),
                     sizes=tuple(sizes), hop_limit=int(hop_limit),
                     _children=tuple(children), _groups=tuple(groups))


def _checked(points, normals, penalties, *, max_leaf_units, top_partitions, branching, hop_limit, normal_scale,
             seed) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inputs of :func:`build_hierarchy` as float arrays (penalties default 1), checked."""
    points = np.asarray(points, dtype=float)
    normals = np.asarray(normals, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or normals.shape != points.shape:
        raise InvalidInputError(f"points and normals must both be (n, 3); got {points.shape}, {normals.shape}")
    if len(points) == 0:
        raise InvalidInputError("no fingertip units to partition (n = 0)")
    penalties = np.ones(len(points)) if penalties is None else np.asarray(penalties, dtype=float)
    if penalties.shape != (len(points),):
        raise InvalidInputError(f"penalties must be ({len(points)},); got {penalties.shape}")
    if not all(np.all(np.isfinite(x)) for x in (points, normals, penalties)):
        raise InvalidInputError("points, normals and penalties must be finite")
    for name, value, low in (("max_leaf_units", max_leaf_units, 1), ("top_partitions", top_partitions, 2),
                             ("branching", branching, 2), ("hop_limit", hop_limit, 2)):
        if int(value) != value or value < low:
            raise InvalidInputError(f"{name} must be an integer >= {low}; got {value}")
    if not (np.isfinite(normal_scale) and normal_scale >= 0):
        raise InvalidInputError(f"normal_scale must be >= 0 (m); got {normal_scale}")
    if not isinstance(seed, (int, np.integer)):
        raise InvalidInputError(f"seed must be an int (KMeans random_state); got {type(seed).__name__}")
    return points, normals, penalties


def _split_top_down(features: np.ndarray, max_leaf_units: int, top_partitions: int, branching: int,
                    seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The levels from the root down, each (labels over units, parent of each node in the level
    above), until every node is one unit (module docstring for the splitting rules)."""
    n = len(features)
    top_down = [(np.zeros(n, dtype=int), np.array([-1]))]
    calls = 0
    while len(top_down[-1][1]) < n:  # stop when every node is one unit
        labels = top_down[-1][0]
        new_labels = np.empty(n, dtype=int)
        new_parents = []
        k_first = top_partitions if len(top_down) == 1 else branching
        for node in range(labels.max() + 1):
            members = np.flatnonzero(labels == node)
            if len(members) == 1:
                sub = np.zeros(1, dtype=int)  # copy down
            elif len(members) <= max_leaf_units or len(members) <= k_first:
                sub = np.arange(len(members))  # split into all its units
            else:
                sub = _kmeans(features[members], k_first, seed + calls)
                calls += 1
            new_labels[members] = len(new_parents) + sub
            new_parents.extend([node] * (sub.max() + 1))
        top_down.append((new_labels, np.asarray(new_parents, dtype=int)))
    return top_down


def _node_means(labels, parents, points, normals, penalties):
    """Per level (bottom up): node sizes, mean positions, normalised mean normals, mean
    penalties (Eq. 5) and each node's children (empty at level 0)."""
    sizes, positions, mean_normals, mean_penalties, children = [], [], [], [], []
    for level, lab in enumerate(labels):
        count = np.bincount(lab).astype(float)
        sizes.append(count.astype(int))
        positions.append(np.stack([np.bincount(lab, points[:, d]) for d in range(3)], 1) / count[:, None])
        s = np.stack([np.bincount(lab, normals[:, d]) for d in range(3)], 1)
        length = np.linalg.norm(s, axis=1, keepdims=True)
        mean_normals.append(s / np.where(length > 1e-12, length, 1.0))
        mean_penalties.append(np.bincount(lab, penalties) / count)
        if level == 0:
            children.append(())
        else:
            below = parents[level - 1]
            order = np.argsort(below, kind="stable")
            split = np.searchsorted(below[order], np.arange(len(count) + 1))
            children.append(tuple(order[split[j]:split[j + 1]] for j in range(len(count))))
    return sizes, positions, mean_normals, mean_penalties, children


def _sibling_groups(parents, sizes, hop_limit: int) -> list[np.ndarray]:
    """Per level, every node's ancestor ``hop_limit // 2`` levels up (or the root): nodes with the
    same one are siblings (E^S, Eq. 3)."""
    groups = []
    up = hop_limit // 2
    num_levels = len(sizes)
    for level in range(num_levels):
        anc = np.arange(len(sizes[level]))
        for k in range(min(up, num_levels - 1 - level)):
            anc = parents[level + k][anc]
        groups.append(anc)
    return groups

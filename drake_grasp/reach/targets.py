"""What the reach field attracts to and repels from, built from the recognised scene.

Pure numpy (no Drake). :class:`ReachTargets` is the value on the controller's
``reach_targets`` port; :func:`targets_from_beliefs` makes one from belief functions:
the target's class entropy weights the attractor, the obstacles are grouped into one
repeller set per recognised class, and each set's entropy is the mean class entropy of
its members (reach paper §2.2.2: one obstacle function per obstacle class).
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Sequence

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach.evidence import BeliefFunction, disambiguate
from drake_grasp.reach.prototypes import CLASSES

#: Heights of an obstacle's repellers as fractions of its height, on its vertical axis.
REPELLER_HEIGHTS = (0.3, 0.6, 0.9)


@dc.dataclass(frozen=True, eq=False)
class ReachTargets:
    """What the reach field attracts to and repels from (SI, world frame W).

    Attributes:
        pregrasp_position: p_WC of the palm point at the pre-grasp pose (3, m): the
            field's attractor.
        pregrasp_rotation: R_WH, the hand's orientation at the pre-grasp pose (3x3).
        obstacle_sets: one (n_j, 3) array of repeller positions (m) per obstacle class.
        obstacle_entropies: class entropy of each set (>= 0).
        target_entropy: class entropy of the target's class (>= 0).
        obstacle_labels: class name of each set (for logs only).
        target_label: class name of the target (for logs only).

    Raises:
        InvalidInputError: NaN or inf anywhere, a matrix that is not a rotation, or not
            one entropy per obstacle set.
    """

    pregrasp_position: np.ndarray
    pregrasp_rotation: np.ndarray
    obstacle_sets: tuple = ()
    obstacle_entropies: tuple = ()
    target_entropy: float = 1.0
    obstacle_labels: tuple = ()
    target_label: str = ""

    def __post_init__(self):
        p = np.asarray(self.pregrasp_position, float)
        R = np.asarray(self.pregrasp_rotation, float)
        sets = tuple(np.atleast_2d(np.asarray(s, float)) for s in self.obstacle_sets)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidInputError(f"ReachTargets.pregrasp_position must be 3 finite numbers (m), got {p.tolist()}")
        if R.shape != (3, 3) or not np.all(np.isfinite(R)) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
            raise InvalidInputError("ReachTargets.pregrasp_rotation must be a finite 3x3 rotation matrix")
        for j, s in enumerate(sets):
            if s.shape[1] != 3 or not np.all(np.isfinite(s)):
                raise InvalidInputError(f"ReachTargets.obstacle_sets[{j}] must be finite (n, 3) positions (m)")
        v = np.asarray([self.target_entropy, *self.obstacle_entropies], float)
        if len(self.obstacle_entropies) != len(sets) or not np.all(np.isfinite(v)) or np.any(v < 0):
            raise InvalidInputError(
                f"ReachTargets needs one finite entropy >= 0 per obstacle set ({len(sets)} sets) and a "
                f"finite target entropy >= 0; got {v.tolist()}"
            )
        object.__setattr__(self, "pregrasp_position", p)
        object.__setattr__(self, "pregrasp_rotation", R)
        object.__setattr__(self, "obstacle_sets", sets)
        object.__setattr__(self, "obstacle_entropies", tuple(float(x) for x in self.obstacle_entropies))
        object.__setattr__(self, "target_entropy", float(self.target_entropy))

    def same_field(self, other: ReachTargets | None) -> bool:
        """True when ``other`` defines the same field (attractor, repellers, entropies)."""
        return (
            other is not None
            and np.array_equal(self.pregrasp_position, other.pregrasp_position)
            and self.target_entropy == other.target_entropy
            and self.obstacle_entropies == other.obstacle_entropies
            and len(self.obstacle_sets) == len(other.obstacle_sets)
            and all(np.array_equal(a, b) for a, b in zip(self.obstacle_sets, other.obstacle_sets))
        )


def repeller_points(mesh_bounds: np.ndarray, X_WO: np.ndarray, heights: Sequence[float] = REPELLER_HEIGHTS) -> np.ndarray:
    """Repellers of one object: points on its vertical axis (m, world).

    Args:
        mesh_bounds: (2, 3) axis-aligned bounds of the object's mesh in its frame (m).
        X_WO: 4x4 pose of the object frame in the world.
    """
    b = np.asarray(mesh_bounds, float)
    centre = b.mean(axis=0)
    pts_O = np.array([[centre[0], centre[1], b[0, 2] + f * (b[1, 2] - b[0, 2])] for f in heights])
    X = np.asarray(X_WO, float)
    return pts_O @ X[:3, :3].T + X[:3, 3]


def targets_from_beliefs(
    pregrasp_position,
    pregrasp_rotation,
    target_belief: BeliefFunction | None,
    obstacle_points: Sequence[np.ndarray],
    obstacle_beliefs: Sequence[BeliefFunction | None],
    fallback_labels: Sequence[str] | None = None,
) -> ReachTargets:
    """Group the obstacles by recognised class and weight the field by class entropies.

    An object without a belief (not classified yet) takes its label from
    ``fallback_labels`` (e.g. the catalog class) and entropy 1 (the paper's T setting
    order of magnitude: neither certain nor ignorant).

    Args:
        target_belief: the target's belief function, or None.
        obstacle_points: per obstacle, its (n, 3) repellers (m).
        obstacle_beliefs: per obstacle, its belief function or None.
    """
    if len(obstacle_points) != len(obstacle_beliefs):
        raise InvalidInputError(f"{len(obstacle_points)} obstacles but {len(obstacle_beliefs)} beliefs")
    fallback = list(fallback_labels) if fallback_labels is not None else ["?"] * len(obstacle_points)

    def label_entropy(b, default_label):
        if b is None:
            return default_label, 1.0
        d = disambiguate(b)
        return d.label, float(d.entropies[d.label])

    target_label, target_entropy = label_entropy(target_belief, "")
    groups: dict[str, list] = {}
    for pts, b, fb in zip(obstacle_points, obstacle_beliefs, fallback):
        label, h = label_entropy(b, fb)
        groups.setdefault(label, []).append((np.asarray(pts, float), h))
    order = sorted(groups, key=lambda c: (CLASSES.index(c) if c in CLASSES else len(CLASSES), c))
    return ReachTargets(
        pregrasp_position=pregrasp_position,
        pregrasp_rotation=pregrasp_rotation,
        obstacle_sets=tuple(np.concatenate([p for p, _ in groups[c]]) for c in order),
        obstacle_entropies=tuple(float(np.mean([h for _, h in groups[c]])) for c in order),
        target_entropy=target_entropy,
        obstacle_labels=tuple(order),
        target_label=target_label,
    )

"""Evidential k-NN classifier: belief functions over object classes from partial views.

Denœux's evidential k-nearest-neighbour rule (IEEE SMC 25(5), 1995): each of the ``k``
prototypes nearest to the observed feature vector is a piece of evidence that gives
mass ``alpha * exp(-gamma_c d^2)`` to its class ``c`` and the rest to ``Θ``; the pieces are
combined by Dempster's rule. ``gamma_c`` is the inverse mean squared distance between
prototypes of class ``c`` (Denœux's heuristic).

Composite focal elements. When a neighbour of class ``c`` at distance ``d`` has a neighbour
of another class ``c'`` within the relative margin ``d' ∈ [d/(1+m), d(1+m)]``, the two cannot
be told apart at this resolution; the neighbour then gives its mass to the union of the
classes within the margin instead of to ``{c}``. Ambiguous views thus yield composite
elements such as ``{PYRD, LSHP}``, as in the reach paper's example (§2.1.2).

Prototypes are built offline (:meth:`EvidentialClassifier.build`) from random-size meshes
of each class (:mod:`drake_grasp.reach.prototypes`) seen from random viewpoints at random
distances; features are standardised with the prototypes' mean and spread.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from drake_grasp.errors import InvalidInputError
from drake_grasp.reach.evidence import BeliefFunction, combine_all, dempster_combine, discount, disambiguate
from drake_grasp.reach.prototypes import CLASSES, OBJECT_CLASSES, catalog_mesh, prototype_mesh
from drake_grasp.reach.sensing import Observation, SensorModel, observe, random_viewpoint, shape_features


class EvidentialClassifier:
    """Belief functions over :data:`CLASSES` from point clouds.

    Args:
        features: (n, f) prototype feature vectors (raw, unstandardised).
        labels: n class names.
        k: number of neighbours (>= 1).
        alpha: maximum mass one neighbour commits, in (0, 1).
        margin: relative distance margin for ambiguous neighbours (>= 0; 0 = never).
        classes: the frame of discernment.
    """

    def __init__(
        self,
        features: np.ndarray,
        labels: Sequence[str],
        *,
        k: int = 7,
        alpha: float = 0.9,
        margin: float = 0.04,
        classes: Sequence[str] = CLASSES,
    ):
        x = np.asarray(features, dtype=float)
        labels = list(labels)
        if x.ndim != 2 or len(x) != len(labels) or len(x) == 0 or not np.all(np.isfinite(x)):
            raise InvalidInputError(f"need finite (n, f) features and n labels, got {x.shape} and {len(labels)}")
        unknown = set(labels) - set(classes)
        if unknown:
            raise InvalidInputError(f"labels {sorted(unknown)} are not in the frame {tuple(classes)}")
        if not (1 <= k <= len(x)) or not (0 < alpha < 1) or margin < 0:
            raise InvalidInputError(f"need 1 <= k <= {len(x)}, 0 < alpha < 1, margin >= 0")
        self.classes = tuple(classes)
        self.k, self.alpha, self.margin = int(k), float(alpha), float(margin)
        self.mean = x.mean(axis=0)
        self.spread = np.where(x.std(axis=0) > 1e-12, x.std(axis=0), 1.0)
        self.prototypes = (x - self.mean) / self.spread
        self.labels = np.array(labels)
        self.gamma = {}
        for c in set(labels):
            z = self.prototypes[self.labels == c]
            d2 = np.sum((z[:, None] - z[None]) ** 2, axis=2)
            mean_d2 = d2.sum() / max(len(z) * (len(z) - 1), 1)
            self.gamma[c] = 1.0 / mean_d2 if mean_d2 > 0 else 1.0

    @classmethod
    def build(
        cls,
        seed: int = 0,
        *,
        sizes_per_class: int = 16,
        views_per_size: int = 4,
        distances: tuple[float, float] = (0.2, 1.5),
        sensor: SensorModel = SensorModel(),
        **kwargs,
    ) -> EvidentialClassifier:
        """Prototype set from seeded random meshes and views; kwargs go to the constructor."""
        features, labels = _prototype_features(seed, sizes_per_class, views_per_size, distances, sensor)
        return cls(features, labels, **kwargs)

    # -- classification -----------------------------------------------------------
    def neighbours(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """Distances (standardised feature space) and labels of the ``k`` nearest prototypes."""
        z = (shape_features(obs) - self.mean) / self.spread
        d = np.linalg.norm(self.prototypes - z, axis=1)
        order = np.argsort(d, kind="stable")[: self.k]
        return d[order], self.labels[order]

    def classify(self, obs: Observation) -> BeliefFunction:
        """The belief function of one view (Dempster combination of the k neighbours)."""
        d, labels = self.neighbours(obs)
        pieces = []
        for di, ci in zip(d, labels):
            lo, hi = di / (1 + self.margin), di * (1 + self.margin)
            element = frozenset(c for dj, c in zip(d, labels) if lo <= dj <= hi) | {ci}
            m = self.alpha * math.exp(-self.gamma[ci] * di * di)
            pieces.append(BeliefFunction.with_ignorance(self.classes, {element: m}))
        return combine_all(pieces)

    def update(self, belief: BeliefFunction, obs: Observation, reliability: float = 1.0) -> BeliefFunction:
        """Combine a new view into ``belief`` online (the view discounted by ``reliability``)."""
        return dempster_combine(belief, discount(self.classify(obs), reliability))


@functools.lru_cache(maxsize=8)
def _prototype_features(seed, sizes_per_class, views_per_size, distances, sensor):
    rng = np.random.default_rng(seed)
    features, labels = [], []
    for c in CLASSES:
        for _ in range(sizes_per_class):
            mesh = prototype_mesh(c, rng)
            for _ in range(views_per_size):
                obs = observe(mesh, random_viewpoint(rng), rng.uniform(*distances), rng, sensor)
                features.append(shape_features(obs))
                labels.append(c)
    out = np.array(features)
    out.flags.writeable = False
    return out, tuple(labels)


@functools.lru_cache(maxsize=4)
def default_classifier(seed: int = 0) -> EvidentialClassifier:
    """A classifier built once per process from prototypes seeded with ``seed``."""
    return EvidentialClassifier.build(seed)


def evaluate_accuracy(
    noise_levels: Sequence[float] = (0.25, 0.5, 1.0, 2.0, 3.0),
    n_views: int = 20,
    seed: int = 1,
    *,
    classifier: EvidentialClassifier | None = None,
    sensor: SensorModel = SensorModel(),
) -> dict[float, float]:
    """Accuracy of minimum-entropy disambiguation on held-out noisy views.

    A view with too few visible points counts as a miss. A noise level is the camera
    distance (m): the sensor's noise, dropout and occlusion
    grow with it (:class:`~drake_grasp.reach.sensing.SensorModel`). For each level and
    class, ``n_views`` views of fresh random meshes (seeded by ``seed``, distinct from the
    prototypes' default seed 0) are classified.

    Returns:
        noise level → fraction of views classified correctly.
    """
    clf = classifier or default_classifier()
    out = {}
    for level in noise_levels:
        rng = np.random.default_rng([seed, int(round(1000 * level))])
        hits = total = 0
        for c in clf.classes:
            for _ in range(n_views):
                try:
                    obs = observe(prototype_mesh(c, rng), random_viewpoint(rng), level, rng, sensor)
                except InvalidInputError:  # too few points visible: counts as a miss
                    total += 1
                    continue
                hits += disambiguate(clf.classify(obs)).label == c
                total += 1
        out[float(level)] = hits / total
    return out


def evaluate_catalog(
    distance: float = 0.5,
    n_views: int = 10,
    seed: int = 2,
    *,
    classifier: EvidentialClassifier | None = None,
    names: Sequence[str] | None = None,
) -> dict[str, float]:
    """Per catalog object, the fraction of views classified as :data:`OBJECT_CLASSES` says."""
    clf = classifier or default_classifier()
    out = {}
    for name in names or sorted(OBJECT_CLASSES):
        mesh, cls_name = catalog_mesh(name)
        rng = np.random.default_rng([seed, sorted(OBJECT_CLASSES).index(name)])
        hits = sum(
            disambiguate(clf.classify(observe(mesh, random_viewpoint(rng), distance, rng))).label == cls_name
            for _ in range(n_views)
        )
        out[name] = hits / n_views
    return out

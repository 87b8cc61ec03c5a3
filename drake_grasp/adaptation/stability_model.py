"""The stability model Θ (HFTS Eq. 18, §IV): a Gaussian mixture over the grasp state
g = (K, L, S) with its feature transform, score, decision and file format.

**Features** (:mod:`~drake_grasp.adaptation.stability_features`). g = (K (3, N/m),
L (3, m), S (57, N)); K may enter as log K; S is reduced to tactile features (raw
readings, 12 moments or 12 ``centroid`` features) and those to their first principal
components; optional history features of L's (and S's) recent past follow. Every
feature is standardised with the training mean and deviation, so
z = ((K, L, PCA(S), history) - mean) / scale, and the mixtures live in z. The shipped
model's choice, and the alternatives measured, are in ``docs/stability.md``.

**Score.** log p(z | Θ) = log Σ_i π_i N(z | μ_i, Σ_i) (Eq. 18), in standardised units,
so its values and threshold are ours, not the paper's -100: the threshold is calibrated
on labelled simulated grasps (:mod:`drake_grasp.experiments.stability_training`). A
model may carry a second mixture Θ_u fitted on the *unstable* training samples; its score
is then the log-likelihood ratio log p(z | Θ) − log p(z | Θ_u) (Bayes' rule with two
mixtures). Θ_u ends with a broad background component (:data:`BACKGROUND`) so that a
grasp far from every training grasp scores "unstable" instead of letting the ratio of
two quadratic forms run to +∞. Θ alone drives the rest of the decision.

**Decision** (HFTS §IV): score >= threshold → stable. Otherwise let m_d be the smallest
Mahalanobis distance of z to a component of Θ. "Within two standard deviations" is read
as inside that component's 95.45 % probability region (the 1-D 2σ mass) in d
dimensions: m_d <= sqrt(χ²_d⁻¹(0.9545)) → force adaptation with K ← E[K | L, S] (GMR);
beyond it → finger gaiting toward the rest length L* of the nearest component's mean.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from drake_grasp.adaptation.mixture import Mixture, Regression, check_weights, fit_mixture
from drake_grasp.adaptation.stability_features import (history_features, history_width, needs_tactile_history,
                                                       parse_history, tactile_features)
from drake_grasp.errors import InvalidInputError

__all__ = ["ADAPT", "BACKGROUND", "DECISIONS", "GAIT", "NO_DATA", "STABLE", "StabilityModel"]

STABLE, ADAPT, GAIT, NO_DATA = 0, 1, 2, 3
BACKGROUND = (1e-3, 3.0)
"""Θ_u's broad component (weight, scale in standardised units): see :meth:`StabilityModel.with_unstable`."""
DECISIONS = ("stable", "adapt", "gait", "no_data")
TWO_SIGMA_MASS = 0.9545


def _cached(owner, name: str, arrays: tuple, build):
    """``build()`` once per ``arrays`` (compared by identity, and kept alive by the cache,
    so a model whose mixture arrays are replaced rebuilds it)."""
    cache = owner.__dict__.setdefault("_cache", {})
    hit = cache.get(name)
    if hit is None or len(hit[0]) != len(arrays) or any(a is not b for a, b in zip(hit[0], arrays)):
        hit = cache[name] = (arrays, build())
    return hit[1]


@dataclasses.dataclass
class StabilityModel:
    """A trained Θ with its feature transform and decision constants (module docstring).

    Attributes:
        weights, means, covariances: the mixture in standardised feature space z.
        feature_mean, feature_scale: z = (g - feature_mean) / feature_scale, (d,).
        pca_mean, pca_components (m, ·): T ↦ (T - pca_mean) @ pca_components.T, T the tactile
            features of S.
        threshold: score (:meth:`score`: Eq. 18's log-likelihood, or its ratio to Θ_u) below
            which a grasp is unstable.
        adapt_radius: m_d bound for force adaptation (default: the 2σ region of d dims).
        tactile_kind: ``pca`` or ``moments`` (:func:`tactile_features`), reduced by the PCA.
        log_stiffness: the K coordinates are log K (K is drawn log-uniformly in training).
        history: features of L's recent past after the tactile block (:func:`parse_history`;
            may be empty): ``assess`` then needs L at those lags.
        info: training metadata (counts, AUC, seed...).
        unstable_weights, unstable_means, unstable_covariances: Θ_u, a mixture of unstable
            samples in the same z (empty: the score is Eq. 18 alone).
    """

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    feature_mean: np.ndarray
    feature_scale: np.ndarray
    pca_mean: np.ndarray
    pca_components: np.ndarray
    threshold: float
    adapt_radius: float | None = None
    tactile_kind: str = "pca"
    log_stiffness: bool = False
    info: dict = dataclasses.field(default_factory=dict)
    history: tuple = ()
    # Θ_u: a mixture of the unstable training samples (empty: the score is Eq. 18 alone)
    unstable_weights: np.ndarray | None = None
    unstable_means: np.ndarray | None = None
    unstable_covariances: np.ndarray | None = None

    def __post_init__(self):
        self.weights = np.asarray(self.weights, float)
        self.means = np.atleast_2d(np.asarray(self.means, float))
        self.covariances = np.asarray(self.covariances, float)
        n, d = self.means.shape
        if self.weights.shape != (n,) or self.covariances.shape != (n, d, d):
            raise InvalidInputError(f"mixture shapes disagree: weights {self.weights.shape}, means "
                                    f"{self.means.shape}, covariances {self.covariances.shape}")
        self.history = parse_history(self.history)
        check_weights(self.weights, "mixture")
        parts = (self.unstable_weights, self.unstable_means, self.unstable_covariances)
        given = [p is not None and np.size(p) > 0 for p in parts]
        if not any(given):
            self.unstable_weights, self.unstable_means = np.zeros(0), np.zeros((0, d))
            self.unstable_covariances = np.zeros((0, d, d))
        elif not all(given):
            raise InvalidInputError("the unstable mixture needs its weights, means and covariances together")
        else:
            self.unstable_weights = np.asarray(self.unstable_weights, float)
            self.unstable_means = np.atleast_2d(np.asarray(self.unstable_means, float))
            self.unstable_covariances = np.asarray(self.unstable_covariances, float)
            nu = len(self.unstable_weights)
            if (self.unstable_weights.shape != (nu,) or self.unstable_means.shape != (nu, d)
                    or self.unstable_covariances.shape != (nu, d, d)):
                raise InvalidInputError(f"unstable mixture shapes disagree with d = {d}: weights "
                                        f"{self.unstable_weights.shape}, means {self.unstable_means.shape}, "
                                        f"covariances {self.unstable_covariances.shape}")
            check_weights(self.unstable_weights, "unstable mixture")
        # The evaluation caches its factorisations per array object (``_cached``): an array
        # changed in place would be evaluated stale, so the mixtures are read-only (assign
        # new arrays, or use dataclasses.replace, to change a model).
        for name in ("weights", "means", "covariances", "unstable_weights", "unstable_means",
                     "unstable_covariances"):
            arr = np.array(getattr(self, name), float)
            arr.flags.writeable = False
            setattr(self, name, arr)
        if d != 6 + len(self.pca_components) + history_width(self.history):
            raise InvalidInputError(f"feature dimension {d} != 6 + {len(self.pca_components)} tactile components "
                                    f"+ {history_width(self.history)} history features")
        if self.adapt_radius is None:
            from scipy.stats import chi2

            self.adapt_radius = float(np.sqrt(chi2.ppf(TWO_SIGMA_MASS, d)))

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_cache", None)  # rebuilt on first use; do not pickle the factorisations
        return state

    @property
    def dim(self) -> int:
        return self.means.shape[1]

    # ------------------------------------------------------------------ features

    @property
    def history_lags(self) -> tuple[float, ...]:
        """The lags (s) at which :meth:`encode` needs past rest lengths."""
        return tuple(sorted({lag for _, lag in self.history}))

    @property
    def tactile_history(self) -> bool:
        """Whether the history features need the past tactile readings too (``dT``): the
        history values are then L and S side by side (60), not L alone (3)."""
        return needs_tactile_history(self.history)

    def history_at_rest(self, L, S) -> dict:
        """The history of a grasp at rest (nothing changed over any lag)."""
        now = np.hstack([np.atleast_2d(L), np.atleast_2d(S)]) if self.tactile_history else np.asarray(L, float)
        return {lag: now for lag in self.history_lags}

    def encode(self, K, L, S, history: dict | None = None) -> np.ndarray:
        """z (N, d) or (d,) from K (.., 3) N/m, L (.., 3) m, S (.., 57) N, and, if the model
        has history features, ``history``: lag (s) → L (.., 3) that long ago, or L and S
        side by side (.., 60) for a model with tactile history (:attr:`tactile_history`)."""
        K, L, S = (np.asarray(a, float) for a in (K, L, S))
        single = K.ndim == 1
        K, L, S = np.atleast_2d(K), np.atleast_2d(L), np.atleast_2d(S)
        T = tactile_features(S, self.tactile_kind)
        Kf = np.log(np.maximum(K, 1e-6)) if self.log_stiffness else K
        parts = [Kf, L, (T - self.pca_mean) @ self.pca_components.T]
        if self.history:
            if history is None:
                raise InvalidInputError(f"this model needs the rest lengths {self.history_lags} s earlier")
            parts.append(history_features(L, history, self.history, S))
        g = np.hstack(parts)
        z = (g - self.feature_mean) / self.feature_scale
        return z[0] if single else z

    # ------------------------------------------------------------------ Eq. 18 and friends

    def log_likelihood(self, z) -> np.ndarray | float:
        """log p(z | Θ) (Eq. 18), standardised units."""
        return self._theta().log_likelihood(z)

    def _theta(self) -> Mixture:
        arrays = (self.weights, self.means, self.covariances)
        return _cached(self, "theta", arrays, lambda: Mixture(*arrays))

    def _theta_u(self) -> Mixture:
        arrays = (self.unstable_weights, self.unstable_means, self.unstable_covariances)
        return _cached(self, "theta_u", arrays, lambda: Mixture(*arrays))

    def _regression(self) -> Regression:
        arrays = (self.weights, self.means, self.covariances)
        return _cached(self, "gmr", arrays, lambda: Regression(*arrays, 3))

    @property
    def has_unstable(self) -> bool:
        """Whether the model carries Θ_u (the score is then a likelihood ratio)."""
        return len(self.unstable_weights) > 0

    def unstable_log_likelihood(self, z) -> np.ndarray | float:
        """log p(z | Θ_u), standardised units (needs Θ_u)."""
        if not self.has_unstable:
            raise InvalidInputError("this model has no mixture of unstable grasps (Θ_u)")
        return self._theta_u().log_likelihood(z)

    def score(self, z) -> np.ndarray | float:
        """The stability score compared with ``threshold``: log p(z | Θ) − log p(z | Θ_u)
        with Θ_u, else log p(z | Θ) (Eq. 18). Higher = more stable."""
        ll = self.log_likelihood(z)
        return ll - self.unstable_log_likelihood(z) if self.has_unstable else ll

    def mahalanobis(self, z) -> tuple[np.ndarray, np.ndarray]:
        """(distance to every component (N, n), nearest component (N,))."""
        _, m2 = self._theta().log_gaussians(z)
        m = np.sqrt(m2)
        return m, np.argmin(m, axis=1)

    def adapted_stiffness(self, z) -> np.ndarray:
        """E[K | L, S] in N/m (GMR over the standardised mixture, then un-standardised)."""
        zk = self._regression().predict(np.asarray(z, float)[..., 3:])
        k = zk * self.feature_scale[:3] + self.feature_mean[:3]
        return np.exp(k) if self.log_stiffness else k

    def target_rest_length(self, component: int) -> np.ndarray:
        """L* (3,) m: the rest lengths of a component's mean."""
        return self.means[component, 3:6] * self.feature_scale[3:6] + self.feature_mean[3:6]

    def assess(self, K, L, S, history: dict | None = None) -> dict:
        """The decision for one grasp: log_likelihood (Eq. 18), score (see :meth:`score`), m_d,
        nearest, decision, K_adapted, L_target.
        ``history`` (lag s → L then, or L and S: :meth:`encode`) for a model with history
        features; None treats the grasp as unchanged over every lag (at rest)."""
        if self.history and history is None:
            history = self.history_at_rest(L, S)
        z = self.encode(K, L, S, history)
        logn, m2 = self._theta().log_gaussians(z)  # once for Eq. 18 and the gating
        ll = self._theta().log_likelihood(z, logn)
        score = ll - self.unstable_log_likelihood(z) if self.has_unstable else ll
        j = int(np.argmin(m2[0]))
        md = float(np.sqrt(m2[0, j]))
        if score >= self.threshold:
            decision = STABLE
        elif md <= self.adapt_radius:
            decision = ADAPT
        else:
            decision = GAIT
        return {"log_likelihood": ll, "score": score, "mahalanobis": md, "nearest": j, "decision": decision,
                "stiffness": self.adapted_stiffness(z), "rest_length_target": self.target_rest_length(j)}

    # ------------------------------------------------------------------ files

    def save(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, weights=self.weights, means=self.means, covariances=self.covariances,
                            feature_mean=self.feature_mean, feature_scale=self.feature_scale,
                            pca_mean=self.pca_mean, pca_components=self.pca_components,
                            threshold=self.threshold, adapt_radius=self.adapt_radius,
                            tactile_kind=self.tactile_kind, log_stiffness=self.log_stiffness,
                            history=",".join(f"{k}:{lag:g}" for k, lag in self.history),
                            unstable_weights=self.unstable_weights, unstable_means=self.unstable_means,
                            unstable_covariances=self.unstable_covariances, info=json.dumps(self.info))
        return path

    @classmethod
    def load(cls, path=None) -> "StabilityModel":
        """Loads a saved model; None loads the one shipped in ``adaptation/data``."""
        path = Path(path) if path is not None else Path(__file__).parent / "data" / "stability_model.npz"
        if not path.is_file():
            raise InvalidInputError(f"stability model {path} does not exist; train one with "
                                    "`drake-grasp train-stability`")
        with np.load(path, allow_pickle=False) as f:
            return cls(weights=f["weights"], means=f["means"], covariances=f["covariances"],
                       feature_mean=f["feature_mean"], feature_scale=f["feature_scale"],
                       pca_mean=f["pca_mean"], pca_components=f["pca_components"],
                       threshold=float(f["threshold"]), adapt_radius=float(f["adapt_radius"]),
                       tactile_kind=str(f["tactile_kind"]), log_stiffness=bool(f["log_stiffness"]),
                       info=json.loads(str(f["info"])),
                       history=str(f["history"]) if "history" in f.files else (),
                       **{k: f[k] for k in ("unstable_weights", "unstable_means", "unstable_covariances")
                          if k in f.files})

    @classmethod
    def fit(cls, K, L, S, *, n_components: int = 4, n_tactile: int = 4, seed: int = 0,
            threshold: float = 0.0, tactile_kind: str = "pca", log_stiffness: bool = False,
            standardise_tactile: bool = False, history_spec=(), history: dict | None = None,
            n_fits: int = 1) -> "StabilityModel":
        """Fits PCA, the standardisation and Θ (scikit-learn, full covariances) on stable grasps.

        ``standardise_tactile``: the PCA acts on the tactile features divided by their
        standard deviation (so a feature with large units does not take every principal
        component); the scale is folded into ``pca_components``, the file format is the same.
        ``history_spec`` (:func:`parse_history`) adds features of the rest lengths' past,
        ``history`` (lag s → L that long before each sample, or L and S side by side for
        ``dT`` features: :meth:`encode`) supplies them. ``n_fits`` > 1:
        Θ is that many mixtures fitted with seeds ``seed``, ``seed + 1``, ... on the same z and
        pooled into one (each fit's weights / n_fits; see :func:`fit_mixture`).
        """
        from sklearn.decomposition import PCA

        K, L, S = (np.atleast_2d(np.asarray(a, float)) for a in (K, L, S))
        if not (len(K) == len(L) == len(S)) or K.shape[1] != 3 or L.shape[1] != 3 or S.shape[1] != 57:
            raise InvalidInputError(f"need K (N, 3), L (N, 3), S (N, 57); got {K.shape}, {L.shape}, {S.shape}")
        if len(K) < max(2 * n_components, n_tactile + 1):
            raise InvalidInputError(f"{len(K)} stable grasps are too few for {n_components} components")
        T = tactile_features(S, tactile_kind)
        t_scale = np.ones(T.shape[1])
        if standardise_tactile:
            t_scale = T.std(axis=0)
            t_scale = np.where(t_scale > 1e-9, t_scale, 1.0)
        pca = PCA(n_components=min(n_tactile, T.shape[1]), random_state=seed).fit(T / t_scale)
        components = pca.components_ / t_scale[None, :]  # (T - μ) @ (C / σ).T = ((T - μ) / σ) @ C.T
        pca_mean = pca.mean_ * t_scale
        spec = parse_history(history_spec)
        if spec and history is None:
            raise InvalidInputError("history features need the past rest lengths (history=)")
        g = np.hstack([np.log(np.maximum(K, 1e-6)) if log_stiffness else K, L, (T - pca_mean) @ components.T,
                       history_features(L, history or {}, spec, S)])
        mean, scale = g.mean(axis=0), g.std(axis=0)
        scale = np.where(scale > 1e-9, scale, 1.0)
        z = (g - mean) / scale
        weights, means, covs = fit_mixture(z, n_components, seed, n_fits)
        return cls(weights=weights, means=means, covariances=covs, feature_mean=mean,
                   feature_scale=scale, pca_mean=pca_mean, pca_components=components,
                   threshold=float(threshold), tactile_kind=tactile_kind, log_stiffness=log_stiffness,
                   history=spec, info={"n_stable": int(len(K)), "seed": int(seed), "n_fits": int(n_fits),
                                       "standardise_tactile": bool(standardise_tactile)})

    def with_unstable(self, K, L, S, *, n_components: int = 4, seed: int = 0,
                      history: dict | None = None, background: tuple[float, float] | None = BACKGROUND,
                      n_fits: int = 1) -> "StabilityModel":
        """A copy with Θ_u: a mixture (full covariances, scikit-learn) fitted on the given
        *unstable* samples, encoded with this model's PCA and standardisation (so Θ and Θ_u
        share the units z). The copy's score is the log-likelihood ratio (:meth:`score`);
        its threshold is left as it was (recalibrate it on the new score).

        ``background`` (weight ε, scale σ): one more component of Θ_u, N(0, σ² I) with
        weight ε (the fitted ones share 1 − ε). Without it the ratio of two Gaussian
        mixtures grows without bound wherever Θ is wider than Θ_u, so a grasp far from
        *every* training grasp could score "stable"; the broad component makes Θ_u the
        likelier of the two far out (an unfamiliar grasp is not a stable one), while inside
        the data it is negligible (log ε N ≈ −55 at z = 0 in 24 dimensions, against
        log p of −15…+30). None: no background. ``n_fits``: pooled fits as in :meth:`fit`."""

        z = np.atleast_2d(self.encode(K, L, S, history))
        if len(z) < max(2 * n_components, self.dim + 1):
            raise InvalidInputError(f"{len(z)} unstable samples are too few for {n_components} components "
                                    f"in {self.dim} dimensions")
        weights, means, covs = fit_mixture(z, n_components, seed, n_fits)
        info = dict(self.info, n_unstable=int(len(z)))
        if background is not None:
            eps, sigma = (float(v) for v in background)
            if not (0.0 < eps < 1.0 and np.isfinite(sigma) and sigma > 0):
                raise InvalidInputError(f"background needs a weight in (0, 1) and a scale > 0, got {background}")
            weights = np.r_[(1.0 - eps) * weights, eps]
            means = np.vstack([means, np.zeros(self.dim)])
            covs = np.concatenate([covs, (sigma ** 2 * np.eye(self.dim))[None]])
            info["unstable_background"] = [eps, sigma]
        return dataclasses.replace(self, unstable_weights=weights, unstable_means=means,
                                   unstable_covariances=covs, info=info)

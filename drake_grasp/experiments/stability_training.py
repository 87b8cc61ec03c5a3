"""Training of the stability model Θ (HFTS §IV, Eq. 18) on the labelled samples of
:mod:`~drake_grasp.experiments.training_data`.

**Training.** :func:`train` is the plain version: one 75/25 split by episode, Θ on the
stable training samples, Youden's J threshold. :func:`fit_config` fits one candidate
(:class:`ModelConfig`: features, mixture sizes, Θ_u); :func:`select_config` chooses
among candidates by cross-validation over grasps (:func:`grasp_folds`: a grasp's samples
are 50 ms apart and strongly correlated, so a sample split would leak). The honest
measurement of the whole procedure, nested cross-validation with a CI over grasps, is
:mod:`~drake_grasp.experiments.stability_validation`.
Every sample also carries L and S at ``LAGS`` earlier samples, for the history features
(:func:`~drake_grasp.adaptation.stability_features.parse_history`).
:func:`train_selected` makes the model to ship (selection and fit on all grasps). The
measured numbers, and what was tried to raise them, are in ``docs/stability.md``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.adaptation.stability_model import StabilityModel
from drake_grasp.errors import InvalidInputError
from drake_grasp.experiments.training_data import LAGS, SAMPLE_PERIOD, labelled_samples

__all__ = ["ModelConfig", "TrainingReport", "calibrated_threshold", "drop_scores", "fit_config", "grasp_folds",
           "history_of", "roc_auc", "select_config", "train", "train_selected"]


def calibrated_threshold(scores_unstable: np.ndarray, y: np.ndarray, false_alarm: float | None) -> float:
    """The score threshold from ``scores_unstable`` (−score, :func:`drop_scores`): Youden's J
    if ``false_alarm`` is None, else the level below which that fraction of the stable
    samples (y = 0) falls."""
    if false_alarm is None:
        return _youden_threshold(scores_unstable, y)
    if not 0.0 < false_alarm < 1.0:
        raise InvalidInputError(f"the false-alarm rate must be in (0, 1), got {false_alarm}")
    return float(-np.quantile(scores_unstable[y == 0], 1.0 - false_alarm))


def _youden_threshold(scores_unstable: np.ndarray, y: np.ndarray) -> float:
    """The log-likelihood threshold maximising TPR - FPR for y = 1 (unstable)."""
    from sklearn.metrics import roc_curve

    fpr, tpr, thr = roc_curve(y, scores_unstable)
    best = int(np.argmax(tpr - fpr))
    return float(-thr[best])  # score = -log p, so log p < -thr is "unstable"


@dataclasses.dataclass
class TrainingReport:
    episodes: int
    samples: int
    unstable_fraction: float
    auc_heldout: float
    auc_train: float
    threshold: float
    heldout_tpr: float
    heldout_fpr: float
    n_components: int
    n_tactile: int
    tactile_kind: str
    log_stiffness: bool

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def train(folder, *, grasps: int | None = None, seed: int = 0, n_components: int = 4, n_tactile: int = 4,
          tactile_kind: str = "pca", log_stiffness: bool = False,
          heldout_fraction: float = 0.25) -> tuple[StabilityModel, TrainingReport]:
    """Fits Θ on the cached episodes and reports held-out ROC AUC (module docstring)."""
    from sklearn.metrics import roc_auc_score

    data = labelled_samples(folder, grasps)
    episodes = np.unique(data["episode"])
    rng = np.random.default_rng(seed)
    held = rng.choice(episodes, size=max(1, int(round(heldout_fraction * len(episodes)))), replace=False)
    test = np.isin(data["episode"], held)
    train_mask = ~test
    stable = train_mask & (data["y"] == 0)
    model = StabilityModel.fit(data["K"][stable], data["L"][stable], data["S"][stable], n_components=n_components,
                               n_tactile=n_tactile, seed=seed, tactile_kind=tactile_kind,
                               log_stiffness=log_stiffness)
    ll = model.log_likelihood(model.encode(data["K"], data["L"], data["S"]))
    y = data["y"].astype(int)

    def auc(mask):
        return float(roc_auc_score(y[mask], -ll[mask])) if len(np.unique(y[mask])) == 2 else float("nan")

    model.threshold = _youden_threshold(-ll[train_mask], y[train_mask])
    pred = ll < model.threshold
    tpr = float(np.mean(pred[test & (y == 1)])) if np.any(test & (y == 1)) else float("nan")
    fpr = float(np.mean(pred[test & (y == 0)])) if np.any(test & (y == 0)) else float("nan")
    report = TrainingReport(episodes=int(len(episodes)), samples=int(len(y)), unstable_fraction=float(y.mean()),
                            auc_heldout=auc(test), auc_train=auc(train_mask), threshold=model.threshold,
                            heldout_tpr=tpr, heldout_fpr=fpr, n_components=n_components, n_tactile=n_tactile,
                            tactile_kind=tactile_kind, log_stiffness=log_stiffness)
    model.info.update(report.to_json())
    return model, report


# ---------------------------------------------------------------------- model selection and honest AUC


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """One candidate feature set and mixture size (see :meth:`StabilityModel.fit`)."""

    n_components: int = 2
    n_tactile: int = 4
    tactile_kind: str = "centroid"
    log_stiffness: bool = True
    standardise_tactile: bool = False
    history: str = ""  # history features (stability_features.parse_history), e.g. "ndL:0.1,dL:1"
    unstable_components: int = 0  # > 0: also Θ_u on the unstable samples; the score is the ratio
    held_grasps_only: bool = False  # Θ from the grasps never lost (not every sample labelled stable)
    fits: int = 1  # > 1: Θ and Θ_u each pooled from that many seeded fits (mixture.fit_mixture)

    def label(self) -> str:
        return (f"{self.n_components}c/{self.tactile_kind}{'-std' if self.standardise_tactile else ''}"
                f"-{self.n_tactile}{'/logK' if self.log_stiffness else ''}"
                f"{'/' + self.history if self.history else ''}"
                f"{f'/u{self.unstable_components}' if self.unstable_components else ''}"
                f"{'/held' if self.held_grasps_only else ''}"
                f"{f'/x{self.fits}' if self.fits > 1 else ''}")


def history_of(data: dict, mask: np.ndarray | None = None, lags=None, tactile: bool = False) -> dict:
    """lag (s) → L that long before each sample, from ``labelled_samples``' L_lag;
    ``tactile``: L and S side by side (60 wide, from L_lag and S_lag), for ``dT`` features."""
    mask = slice(None) if mask is None else mask
    if tactile:
        out = {round(n * SAMPLE_PERIOD, 9): np.concatenate([data["L_lag"][mask, j], data["S_lag"][mask, j]], axis=1)
               for j, n in enumerate(LAGS)}
    else:
        out = {round(n * SAMPLE_PERIOD, 9): data["L_lag"][mask, j] for j, n in enumerate(LAGS)}
    if lags is not None:
        missing = [lag for lag in lags if round(lag, 9) not in out]
        if missing:
            raise InvalidInputError(f"history lags {missing} s are not among the recorded "
                                    f"{[round(n * SAMPLE_PERIOD, 9) for n in LAGS]} s")
        out = {lag: out[round(lag, 9)] for lag in lags}
    return out


def fit_config(data: dict, mask: np.ndarray, config: ModelConfig, seed: int = 0) -> StabilityModel:
    """Θ fitted on the stable samples of ``mask`` (Eq. 18 is a model of stable grasps);
    with ``config.unstable_components`` > 0 also Θ_u on its unstable samples
    (:meth:`StabilityModel.with_unstable`). ``config.held_grasps_only``: Θ from the samples
    of grasps that are never lost (a stable *grasp*), leaving out the early samples of
    grasps lost later (labelled stable: still held 2 s on)."""
    from drake_grasp.adaptation.stability_features import needs_tactile_history, parse_history

    stable = mask & (data["y"] == 0)
    if config.held_grasps_only:
        stable &= ~np.isfinite(data["time_to_loss"])
        if not stable.any():
            raise InvalidInputError("no grasp in the training data is held to the end; cannot fit Θ on held grasps")
    spec = parse_history(config.history)
    lags = sorted({lag for _, lag in spec})
    tactile = needs_tactile_history(spec)
    history = history_of(data, stable, lags, tactile) if spec else None
    model = StabilityModel.fit(data["K"][stable], data["L"][stable], data["S"][stable],
                               n_components=config.n_components, n_tactile=config.n_tactile, seed=seed,
                               tactile_kind=config.tactile_kind, log_stiffness=config.log_stiffness,
                               standardise_tactile=config.standardise_tactile, history_spec=spec,
                               history=history, n_fits=config.fits)
    if config.unstable_components > 0:
        unstable = mask & (data["y"] == 1)
        model = model.with_unstable(data["K"][unstable], data["L"][unstable], data["S"][unstable],
                                    n_components=config.unstable_components, seed=seed,
                                    history=history_of(data, unstable, lags, tactile) if spec else None,
                                    n_fits=config.fits)
    return model


def drop_scores(model: StabilityModel, data: dict) -> np.ndarray:
    """−score of every sample (−log p of Eq. 18, or minus the ratio to Θ_u): higher = more
    likely to drop."""
    history = history_of(data, lags=model.history_lags, tactile=model.tactile_history) if model.history else None
    return -model.score(model.encode(data["K"], data["L"], data["S"], history))


def roc_auc(y, score, weight=None) -> float:
    """ROC AUC of ``score`` for y = 1, optionally weighted per sample (zero weights dropped);
    NaN unless both classes are present."""
    from sklearn.metrics import roc_auc_score

    if weight is not None:
        keep = weight > 0
        y, score, weight = y[keep], score[keep], weight[keep]
    if len(np.unique(y)) < 2:
        return float("nan")
    return float(roc_auc_score(y, score, sample_weight=weight))


def grasp_folds(episode: np.ndarray, y: np.ndarray, *, folds: int = 4, repeats: int = 3,
                seed: int = 0) -> list[np.ndarray]:
    """Test masks of ``repeats`` × ``folds`` splits BY GRASP (samples of one grasp are
    strongly correlated, so a grasp is never on both sides). Stratified: the grasps that
    drop in the labelled window and the others are each shuffled (``default_rng([seed,
    repeat])``) and dealt round-robin over the folds, so every fold holds dropping grasps."""
    if folds < 2:
        raise InvalidInputError(f"need at least 2 folds, got {folds}")
    grasps = np.unique(episode)
    dropping = np.unique(episode[y == 1])
    strata = (dropping, np.setdiff1d(grasps, dropping))
    if len(dropping) < folds or len(strata[1]) < folds:
        raise InvalidInputError(f"{len(dropping)} dropping and {len(strata[1])} held grasps are too few "
                                f"for {folds} folds; run more grasps")
    masks = []
    for r in range(repeats):
        rng = np.random.default_rng([seed, r])
        fold_of = {}
        offset = 0
        for stratum in strata:
            order = rng.permutation(stratum)
            for j, g in enumerate(order):
                fold_of[int(g)] = (j + offset) % folds
            offset += len(order)  # the next stratum starts where this one stopped
        f = np.array([fold_of[int(g)] for g in episode])
        masks.extend(f == k for k in range(folds))
    return masks


def select_config(data: dict, train_mask: np.ndarray, candidates, *, inner_folds: int = 3,
                  seed: int = 0) -> tuple[ModelConfig, list[dict]]:
    """The candidate with the best mean ROC AUC over grouped inner folds of the training
    grasps only (the held-out grasps are never looked at), and every candidate's row
    (config, inner_auc; -1 where no fold could be fitted)."""
    candidates = list(candidates)
    sub = {k: (v[train_mask] if isinstance(v, np.ndarray) else v) for k, v in data.items()}
    inner = grasp_folds(sub["episode"], sub["y"], folds=inner_folds, repeats=1, seed=seed + 1000)
    rows = []
    for cfg in candidates:
        aucs = []
        for test in inner:
            try:
                model = fit_config(sub, ~test, cfg, seed)
            except InvalidInputError:
                aucs.append(float("nan"))
                continue
            sc = drop_scores(model, sub)
            aucs.append(roc_auc(sub["y"][test], sc[test]))
        rows.append({"config": cfg, "inner_auc": float(np.nanmean(aucs)) if np.any(np.isfinite(aucs)) else -1.0})
    best = max(rows, key=lambda r: r["inner_auc"])["config"]
    return best, rows


DEFAULT_COMPONENTS = (1, 2, 3, 4, 6)
DEFAULT_CANDIDATES = tuple(ModelConfig(n_components=c) for c in DEFAULT_COMPONENTS)


def train_selected(data: dict, candidates=DEFAULT_CANDIDATES, *, seed: int = 0,
                   false_alarm: float | None = None) -> tuple[StabilityModel, list[dict]]:
    """The model to ship: the config chosen by grouped CV over all grasps, Θ fitted on all
    their stable samples, the threshold on all samples (Youden's J, or the level that
    flags ``false_alarm`` of the stable ones)."""
    everything = np.ones(len(data["y"]), bool)
    candidates = list(candidates)
    if len(candidates) == 1:
        cfg, rows = candidates[0], []
    else:
        cfg, rows = select_config(data, everything, candidates, seed=seed)
    model = fit_config(data, everything, cfg, seed)
    model.threshold = calibrated_threshold(drop_scores(model, data), data["y"].astype(int), false_alarm)
    model.info.update({"threshold_rule": "youden" if false_alarm is None else f"false alarm {false_alarm:g}",
                       "config": cfg.label(), "n_components": cfg.n_components, "n_tactile": cfg.n_tactile,
                       "tactile_kind": cfg.tactile_kind, "log_stiffness": cfg.log_stiffness,
                       "history": cfg.history, "unstable_components": cfg.unstable_components,
                       "held_grasps_only": cfg.held_grasps_only, "fits": cfg.fits})
    return model, rows

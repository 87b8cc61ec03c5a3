"""Training of the stability model Θ (HFTS §IV, Eq. 18) on the labelled samples of
:mod:`~drake_grasp.experiments.training_data` (whose names are re-exported here).

**Training.** :func:`train` is the plain version: one 75/25 split by episode, Θ on the
stable training samples, Youden's J threshold. :func:`cross_validate` is the honest
measurement: nested cross-validation, 3 repeats × 4 folds **by grasp** (a grasp's
samples are 50 ms apart and strongly correlated, so a sample split would leak), stratified
so every held-out fold has dropping grasps; in each training split the number of
components is chosen by :func:`select_config` (grouped inner CV on the training grasps
only); the mean held-out AUC over the splits gets a 95 % CI from resampling grasps, and
a baseline model (the shipped one) is scored on the same grasps and resamplings.
Every sample also carries L at ``LAGS`` earlier samples, for the history features of
the v5 model (:func:`~drake_grasp.adaptation.stability.parse_history`).
:func:`train_selected` makes the model to ship (selection and fit on all grasps). The
measured numbers, and what was tried to raise them, are in ``docs/stability.md``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.experiments.training_data import (DESIGN, DESIGN2_MAX_STIFFNESS, DESIGNS, HOLD_TIME, HORIZON, LAGS,
                                                  SAMPLE_PERIOD, SETTLE, STIFFNESS_RANGE, TRAINING_MAX_STIFFNESS,
                                                  TRAINING_OBJECTS, collect, episode_parameters, labelled_samples)
from drake_grasp.errors import InvalidInputError

__all__ = ["DESIGN", "DESIGN2_MAX_STIFFNESS", "DESIGNS", "HOLD_TIME", "HORIZON", "SETTLE", "STIFFNESS_RANGE",
           "TRAINING_MAX_STIFFNESS", "TRAINING_OBJECTS", "CrossValidation", "ModelConfig", "collect", "cross_validate",
           "episode_parameters", "fit_config", "grasp_folds", "history_of", "labelled_samples", "score_on", "select_config",
           "train", "train_selected"]


def _calibrated_threshold(scores_unstable: np.ndarray, y: np.ndarray, false_alarm: float | None) -> float:
    """The log-likelihood threshold: Youden's J if ``false_alarm`` is None, else the level
    below which that fraction of the stable samples (y = 0) falls."""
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
    history: str = ""  # history features of L (stability.parse_history), e.g. "ndL:0.1,dL:1"
    unstable_components: int = 0  # > 0: also Θ_u on the unstable samples; the score is the ratio
    held_grasps_only: bool = False  # Θ from the grasps never lost (not every sample labelled stable)
    fits: int = 1  # > 1: Θ and Θ_u each pooled from that many seeded fits (stability._fit_mixture)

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


def _scores(model: StabilityModel, data: dict) -> np.ndarray:
    """−score of every sample (−log p of Eq. 18, or minus the ratio to Θ_u): higher = more
    likely to drop."""
    history = history_of(data, lags=model.history_lags, tactile=model.tactile_history) if model.history else None
    return -model.score(model.encode(data["K"], data["L"], data["S"], history))


def _resampled_grasps(rng, n_grasps: int, index: np.ndarray) -> np.ndarray:
    """Per-sample weights of one bootstrap draw over grasps: how often each sample's grasp
    (``index`` into the ``n_grasps`` grasps) was drawn, with replacement."""
    return np.bincount(rng.integers(0, n_grasps, n_grasps), minlength=n_grasps)[index].astype(float)


def _auc(y, score, weight=None) -> float:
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
    grasps only (the held-out grasps are never looked at). Also reports each candidate's
    BIC (fitted on all stable training samples) for comparison."""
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
            sc = _scores(model, sub)
            aucs.append(_auc(sub["y"][test], sc[test]))
        rows.append({"config": cfg, "inner_auc": float(np.nanmean(aucs)) if np.any(np.isfinite(aucs)) else -1.0})
    best = max(rows, key=lambda r: r["inner_auc"])["config"]
    return best, rows


@dataclasses.dataclass
class CrossValidation:
    """Held-out ROC AUCs of nested, grasp-grouped cross-validation (see :func:`cross_validate`)."""

    splits: list  # per split: repeat, fold, grasps, dropping grasps, auc, ci, config, baseline_auc
    auc_mean: float
    auc_sd: float
    auc_ci: tuple  # 95 % bootstrap over grasps of the mean over splits
    baseline_mean: float | None
    baseline_ci: tuple | None
    difference_ci: tuple | None  # (new − baseline), same bootstrap draws
    threshold_tpr: float
    threshold_fpr: float
    # name -> {auc_mean, auc_sd, auc_ci, baseline_mean, difference_ci, per_split}: the same
    # held-out scores restricted to a subset of the grasps (e.g. one training design)
    subsets: dict = dataclasses.field(default_factory=dict)

    def to_json(self) -> dict:
        out = dataclasses.asdict(self)
        for row in out["splits"]:
            row["config"] = row["config"] if isinstance(row["config"], str) else ModelConfig(**row["config"]).label()
        return out


def cross_validate(data: dict, candidates, *, folds: int = 4, repeats: int = 3, seed: int = 0,
                   baseline: StabilityModel | None = None, n_boot: int = 500, false_alarm: float | None = None,
                   progress: bool = False, subsets: dict | None = None,
                   train_within: np.ndarray | None = None) -> CrossValidation:
    """Nested cross-validation of "select a config, fit Θ on stable grasps, score by −log p".

    Outer: ``repeats`` × ``folds`` splits by grasp (:func:`grasp_folds`); in each, the
    config is chosen by :func:`select_config` on the training grasps only, Θ is fitted on
    their stable samples and the threshold on their samples (Youden's J, or the level
    that flags ``false_alarm`` of their stable samples); the ROC AUC
    for "lost within 2 s" is measured on the held-out grasps. The CI of the mean over
    splits comes from ``n_boot`` resamplings of the grasps (with replacement; a resampled
    grasp brings all its samples), the models held fixed: it covers which grasps happen
    to be tested, not the refitting. ``baseline`` (e.g. the shipped model) is scored on
    the same held-out grasps and the same resamplings, so the difference is paired.
    ``subsets`` (name → boolean mask over the samples, constant within a grasp) reports
    the same held-out scores restricted to those grasps too (models and folds unchanged),
    e.g. the old designs' grasps alone when new-design grasps were added to the data.
    ``train_within`` (boolean mask over the samples) fits and selects on the training
    grasps inside it only, with the folds of the whole data: the procedure without the
    other grasps, tested on the same held-out grasps.
    """
    from tqdm import tqdm

    candidates = list(candidates)
    y = data["y"].astype(int)
    ep = data["episode"]
    masks = grasp_folds(ep, y, folds=folds, repeats=repeats, seed=seed)
    base_score = _scores(baseline, data) if baseline is not None else None
    rows, scores, tp, fp, npos, nneg = [], [], 0, 0, 0, 0
    for i, test in enumerate(tqdm(masks, desc="splits", disable=not progress)):
        train_mask = ~test if train_within is None else ~test & np.asarray(train_within, bool)
        cfg = candidates[0] if len(candidates) == 1 else select_config(data, train_mask, candidates, seed=seed)[0]
        model = fit_config(data, train_mask, cfg, seed)
        sc = _scores(model, data)
        thr = -_calibrated_threshold(sc[train_mask], y[train_mask], false_alarm)  # on −log p
        pred = sc[test] > thr
        tp += int(np.sum(pred & (y[test] == 1)))
        fp += int(np.sum(pred & (y[test] == 0)))
        npos += int(np.sum(y[test] == 1))
        nneg += int(np.sum(y[test] == 0))
        scores.append(sc)
        rows.append({"repeat": i // folds, "fold": i % folds, "grasps": int(len(np.unique(ep[test]))),
                     "dropping_grasps": int(len(np.unique(ep[test & (y == 1)]))),
                     "auc": _auc(y[test], sc[test]), "config": cfg.label(),
                     "baseline_auc": _auc(y[test], base_score[test]) if base_score is not None else None})
    grasps, index = np.unique(ep, return_inverse=True)
    rng = np.random.default_rng([seed, 99])
    boot, boot_base = [], []
    for _ in range(n_boot):
        w = _resampled_grasps(rng, len(grasps), index)
        boot.append(np.nanmean([_auc(y[t], s[t], w[t]) for t, s in zip(masks, scores)]))
        if base_score is not None:
            boot_base.append(np.nanmean([_auc(y[t], base_score[t], w[t]) for t in masks]))
    boot = np.array(boot)

    def ci(a):
        return (float(np.nanpercentile(a, 2.5)), float(np.nanpercentile(a, 97.5)))

    sub_out = {}
    for name, sub in (subsets or {}).items():
        sub = np.asarray(sub, bool)
        per = [_auc(y[t & sub], s[t & sub]) for t, s in zip(masks, scores)]
        per_base = [_auc(y[t & sub], base_score[t & sub]) for t in masks] if base_score is not None else None
        b, bb = [], []
        for _ in range(n_boot):
            w = _resampled_grasps(rng, len(grasps), index)
            b.append(np.nanmean([_auc(y[t & sub], s[t & sub], w[t & sub]) for t, s in zip(masks, scores)]))
            if base_score is not None:
                bb.append(np.nanmean([_auc(y[t & sub], base_score[t & sub], w[t & sub]) for t in masks]))
        b, bb = np.array(b), np.array(bb)
        sub_out[name] = {"grasps": int(len(np.unique(ep[sub]))), "dropping_grasps": int(len(np.unique(ep[sub & (y == 1)]))),
                         "auc_mean": float(np.nanmean(per)), "auc_sd": float(np.nanstd(per)), "auc_ci": ci(b),
                         "baseline_mean": float(np.nanmean(per_base)) if per_base is not None else None,
                         "difference_ci": ci(b - bb) if base_score is not None else None,
                         "per_split": [float(a) for a in per],
                         "baseline_per_split": [float(a) for a in per_base] if per_base is not None else None}

    aucs = np.array([r["auc"] for r in rows])
    base = np.array(boot_base) if boot_base else None
    return CrossValidation(
        splits=rows, auc_mean=float(np.nanmean(aucs)), auc_sd=float(np.nanstd(aucs)), auc_ci=ci(boot),
        baseline_mean=(float(np.nanmean([r["baseline_auc"] for r in rows])) if base is not None else None),
        baseline_ci=ci(base) if base is not None else None,
        difference_ci=ci(boot - base) if base is not None else None,
        threshold_tpr=tp / max(npos, 1), threshold_fpr=fp / max(nneg, 1), subsets=sub_out)


def score_on(model: StabilityModel, data: dict, *, baseline: StabilityModel | None = None, n_boot: int = 1000,
             seed: int = 0) -> dict:
    """ROC AUC of ``model`` for "lost within 2 s" on labelled samples it was not trained on
    (e.g. grasps simulated afterwards with a new seed), with a 95 % CI from ``n_boot``
    resamplings of the grasps, the TPR / FPR at the model's own threshold, the same per
    design, and (with ``baseline``) the baseline's AUC and the paired difference's CI."""
    y = data["y"].astype(int)
    if len(np.unique(y)) < 2:
        raise InvalidInputError("the test grasps need both stable and unstable samples to score an AUC")
    ep = data["episode"]
    grasps, index = np.unique(ep, return_inverse=True)
    rng = np.random.default_rng([seed, 7])
    weights = [_resampled_grasps(rng, len(grasps), index)
               for _ in range(n_boot)]
    sc = _scores(model, data)
    base = _scores(baseline, data) if baseline is not None else None

    def ci(a):
        return [float(np.nanpercentile(a, 2.5)), float(np.nanpercentile(a, 97.5))]

    def block(mask):
        flag = sc[mask] > -model.threshold  # _scores is −score
        row = {"grasps": int(len(np.unique(ep[mask]))), "dropping_grasps": int(len(np.unique(ep[mask & (y == 1)]))),
               "samples": int(mask.sum()), "auc": _auc(y[mask], sc[mask]),
               "auc_ci95": ci([_auc(y[mask], sc[mask], w[mask]) for w in weights]),
               "tpr": float(flag[y[mask] == 1].mean()) if np.any(y[mask] == 1) else None,
               "fpr": float(flag[y[mask] == 0].mean()) if np.any(y[mask] == 0) else None}
        if base is not None:
            row["baseline_auc"] = _auc(y[mask], base[mask])
            row["difference_ci95"] = ci([_auc(y[mask], sc[mask], w[mask]) - _auc(y[mask], base[mask], w[mask])
                                         for w in weights])
        return row

    out = block(np.ones(len(y), bool))
    designs = np.unique(data["design"])
    if len(designs) > 1:
        out["by_design"] = {f"design {int(d)}": block(data["design"] == d) for d in designs}
    return out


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
    model.threshold = _calibrated_threshold(_scores(model, data), data["y"].astype(int), false_alarm)
    model.info.update({"threshold_rule": "youden" if false_alarm is None else f"false alarm {false_alarm:g}",
                       "config": cfg.label(), "n_components": cfg.n_components, "n_tactile": cfg.n_tactile,
                       "tactile_kind": cfg.tactile_kind, "log_stiffness": cfg.log_stiffness,
                       "history": cfg.history, "unstable_components": cfg.unstable_components,
                       "held_grasps_only": cfg.held_grasps_only, "fits": cfg.fits})
    return model, rows

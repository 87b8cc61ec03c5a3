"""The honest measurement of the stability model's training (HFTS §IV, Eq. 18):
nested cross-validation over grasps and the score on grasps never trained on.

:func:`cross_validate`: 3 repeats × 4 folds **by grasp**
(:func:`~drake_grasp.experiments.stability_training.grasp_folds`), stratified so every
held-out fold has dropping grasps; in each training split the configuration is chosen by
:func:`~drake_grasp.experiments.stability_training.select_config` (grouped inner CV on
the training grasps only); the mean held-out AUC over the splits gets a 95 % CI from
resampling grasps, and a baseline model (e.g. the shipped one) is scored on the same
grasps and resamplings, so the difference is paired. :func:`score_on` scores a finished
model on new grasps. The measured numbers are in ``docs/stability.md``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.adaptation.stability_model import StabilityModel
from drake_grasp.errors import InvalidInputError
from drake_grasp.experiments.stability_training import (ModelConfig, calibrated_threshold, drop_scores, fit_config,
                                                        grasp_folds, roc_auc, select_config)

__all__ = ["CrossValidation", "cross_validate", "score_on"]


def _resampled_grasps(rng, n_grasps: int, index: np.ndarray) -> np.ndarray:
    """Per-sample weights of one bootstrap draw over grasps: how often each sample's grasp
    (``index`` into the ``n_grasps`` grasps) was drawn, with replacement."""
    return np.bincount(rng.integers(0, n_grasps, n_grasps), minlength=n_grasps)[index].astype(float)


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
    candidates = list(candidates)
    y = data["y"].astype(int)
    ep = data["episode"]
    masks = grasp_folds(ep, y, folds=folds, repeats=repeats, seed=seed)
    base_score = drop_scores(baseline, data) if baseline is not None else None
    rows, scores, (tp, fp, npos, nneg) = _outer_splits(data, candidates, masks, folds=folds, seed=seed,
                                                       base_score=base_score, false_alarm=false_alarm,
                                                       progress=progress, train_within=train_within)
    grasps, index = np.unique(ep, return_inverse=True)
    rng = np.random.default_rng([seed, 99])
    every = np.ones(len(y), bool)
    boot, boot_base = _bootstrap(rng, len(grasps), index, y, masks, scores, base_score, every, n_boot)
    boot = np.array(boot)
    sub_out = {name: _subset_report(rng, len(grasps), index, ep, y, masks, scores, base_score,
                                    np.asarray(sub, bool), n_boot)
               for name, sub in (subsets or {}).items()}
    aucs = np.array([r["auc"] for r in rows])
    base = np.array(boot_base) if boot_base else None
    return CrossValidation(
        splits=rows, auc_mean=float(np.nanmean(aucs)), auc_sd=float(np.nanstd(aucs)), auc_ci=_ci(boot),
        baseline_mean=(float(np.nanmean([r["baseline_auc"] for r in rows])) if base is not None else None),
        baseline_ci=_ci(base) if base is not None else None,
        difference_ci=_ci(boot - base) if base is not None else None,
        threshold_tpr=tp / max(npos, 1), threshold_fpr=fp / max(nneg, 1), subsets=sub_out)


def _outer_splits(data: dict, candidates: list, masks: list, *, folds: int, seed: int, base_score, false_alarm,
                  progress: bool, train_within) -> tuple[list, list, tuple[int, int, int, int]]:
    """Per outer split of :func:`cross_validate`: its report row and the scores of every sample
    by the split's model; and the threshold's (true, false) positives and (positive, negative)
    counts over all held-out samples."""
    from tqdm import tqdm

    y, ep = data["y"].astype(int), data["episode"]
    rows, scores, tp, fp, npos, nneg = [], [], 0, 0, 0, 0
    for i, test in enumerate(tqdm(masks, desc="splits", disable=not progress)):
        train_mask = ~test if train_within is None else ~test & np.asarray(train_within, bool)
        cfg = candidates[0] if len(candidates) == 1 else select_config(data, train_mask, candidates, seed=seed)[0]
        model = fit_config(data, train_mask, cfg, seed)
        sc = drop_scores(model, data)
        thr = -calibrated_threshold(sc[train_mask], y[train_mask], false_alarm)  # on −log p
        pred = sc[test] > thr
        tp += int(np.sum(pred & (y[test] == 1)))
        fp += int(np.sum(pred & (y[test] == 0)))
        npos += int(np.sum(y[test] == 1))
        nneg += int(np.sum(y[test] == 0))
        scores.append(sc)
        rows.append({"repeat": i // folds, "fold": i % folds, "grasps": int(len(np.unique(ep[test]))),
                     "dropping_grasps": int(len(np.unique(ep[test & (y == 1)]))),
                     "auc": roc_auc(y[test], sc[test]), "config": cfg.label(),
                     "baseline_auc": roc_auc(y[test], base_score[test]) if base_score is not None else None})
    return rows, scores, (tp, fp, npos, nneg)


def _bootstrap(rng, n_grasps: int, index, y, masks, scores, base_score, sub, n_boot: int) -> tuple[list, list]:
    """``n_boot`` resampled means over the splits of the held-out AUC within ``sub`` (model,
    and baseline if ``base_score``): each draw resamples the grasps (:func:`_resampled_grasps`)."""
    boot, boot_base = [], []
    for _ in range(n_boot):
        w = _resampled_grasps(rng, n_grasps, index)
        boot.append(np.nanmean([roc_auc(y[t & sub], s[t & sub], w[t & sub]) for t, s in zip(masks, scores)]))
        if base_score is not None:
            boot_base.append(np.nanmean([roc_auc(y[t & sub], base_score[t & sub], w[t & sub]) for t in masks]))
    return boot, boot_base


def _subset_report(rng, n_grasps: int, index, ep, y, masks, scores, base_score, sub, n_boot: int) -> dict:
    """The held-out AUCs of :func:`cross_validate` restricted to the grasps of ``sub``."""
    per = [roc_auc(y[t & sub], s[t & sub]) for t, s in zip(masks, scores)]
    per_base = [roc_auc(y[t & sub], base_score[t & sub]) for t in masks] if base_score is not None else None
    b, bb = _bootstrap(rng, n_grasps, index, y, masks, scores, base_score, sub, n_boot)
    b, bb = np.array(b), np.array(bb)
    return {"grasps": int(len(np.unique(ep[sub]))), "dropping_grasps": int(len(np.unique(ep[sub & (y == 1)]))),
            "auc_mean": float(np.nanmean(per)), "auc_sd": float(np.nanstd(per)), "auc_ci": _ci(b),
            "baseline_mean": float(np.nanmean(per_base)) if per_base is not None else None,
            "difference_ci": _ci(b - bb) if base_score is not None else None,
            "per_split": [float(a) for a in per],
            "baseline_per_split": [float(a) for a in per_base] if per_base is not None else None}


def _ci(a) -> tuple[float, float]:
    """The 95 % percentile interval of bootstrap values (NaNs ignored)."""
    return (float(np.nanpercentile(a, 2.5)), float(np.nanpercentile(a, 97.5)))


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
    sc = drop_scores(model, data)
    base = drop_scores(baseline, data) if baseline is not None else None

    def ci(a):
        return [float(np.nanpercentile(a, 2.5)), float(np.nanpercentile(a, 97.5))]

    def block(mask):
        flag = sc[mask] > -model.threshold  # drop_scores is −score
        row = {"grasps": int(len(np.unique(ep[mask]))), "dropping_grasps": int(len(np.unique(ep[mask & (y == 1)]))),
               "samples": int(mask.sum()), "auc": roc_auc(y[mask], sc[mask]),
               "auc_ci95": ci([roc_auc(y[mask], sc[mask], w[mask]) for w in weights]),
               "tpr": float(flag[y[mask] == 1].mean()) if np.any(y[mask] == 1) else None,
               "fpr": float(flag[y[mask] == 0].mean()) if np.any(y[mask] == 0) else None}
        if base is not None:
            row["baseline_auc"] = roc_auc(y[mask], base[mask])
            row["difference_ci95"] = ci([roc_auc(y[mask], sc[mask], w[mask]) - roc_auc(y[mask], base[mask], w[mask])
                                         for w in weights])
        return row

    out = block(np.ones(len(y), bool))
    designs = np.unique(data["design"])
    if len(designs) > 1:
        out["by_design"] = {f"design {int(d)}": block(data["design"] == d) for d in designs}
    return out

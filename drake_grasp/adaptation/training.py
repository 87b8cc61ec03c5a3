"""Training data and training of the stability model Θ (HFTS §IV, Eq. 18).

**Data** (:func:`collect`, design ``DESIGN`` = 2). Each randomised grasp (episode ``i``
of seed ``s`` draws its parameters from ``numpy.random.default_rng([s, i])``) picks an
object from ``TRAINING_OBJECTS``, a friction coefficient μ ~ U(0.7, 1.0), a stiffness
K = K_x (1, r_y/6, r_z/6) with K_x log-uniform in [150, 800] N/m and r ~ U(0.7, 1.3),
an added mass (the paper's pepper beans) of U(0, ``MAX_ADDED_MASS``) kg in the object
before it is lifted plus a slow further filling of U(0, ``MAX_MASS_RATE``) kg/s during
the hold, tactile noise of ``TACTILE_NOISE`` N per electrode (as in the weight
experiment), and, with probability 0.3, a horizontal push of U(0.2, 0.8) N for 0.3 s,
U(0.5, 3) s into the hold. The load is in place before the first labelled sample (a
sudden step of the load made the object slip at once), so the state at a sample
carries most of what decides the outcome. The grasp runs without adaptation (fixed K)
for ``HOLD_TIME`` s of hold or until the object is lost
(:mod:`~drake_grasp.adaptation.episode`). Episodes are cached one file each
(``episodes/ep_00012.npz``), so an interrupted run resumes where it stopped; a folder
holds one seed, hold time and design.

**Labels.** Every hold sample g = (K, L, S) taken ``SETTLE`` s after the hold began is
*unstable* if the object is lost within ``HORIZON`` = 2 s after it, *stable* if it is
still held 2 s later; samples of the last 2 s of a run that never dropped are unlabelled
(censored), samples after a loss are dropped, and so are the samples before a push in
a run that was lost after the push (the push had not begun: nothing in g can foretell
it, so those labels would be noise).

**Training.** :func:`train` is the plain version: one 75/25 split by episode, Θ on the
stable training samples, Youden's J threshold. :func:`cross_validate` is the honest
measurement: nested cross-validation, 3 repeats × 4 folds **by grasp** (a grasp's
samples are 50 ms apart and strongly correlated, so a sample split would leak), stratified
so every held-out fold has dropping grasps; in each training split the number of
components is chosen by :func:`select_config` (grouped inner CV on the training grasps
only); the mean held-out AUC over the splits gets a 95 % CI from resampling grasps, and
a baseline model (the shipped one) is scored on the same grasps and resamplings.
:func:`train_selected` makes the model to ship (selection and fit on all grasps). The
measured numbers, and what was tried to raise them, are in ``docs/stability.md``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.errors import InvalidInputError

__all__ = ["TRAINING_OBJECTS", "CrossValidation", "ModelConfig", "collect", "cross_validate", "episode_parameters",
           "fit_config", "grasp_folds", "labelled_samples", "select_config", "train", "train_selected"]

TRAINING_OBJECTS = ("bottle1", "bottle2", "rivella", "milk", "spray", "jug", "box", "cylinder")
DESIGN = 2  # version of the random draw below; a cache folder holds one design
HOLD_TIME = 6.0  # s
HORIZON = 2.0  # s: "a drop within 2 s"
SETTLE = 0.5  # s after the hold began
SAMPLE_PERIOD = 0.05  # s
# Since the impedance law holds the grasp centre (impedance.py) a fingertip grasp carries
# 250 g and more at K0; the old 0.15 kg bound produced almost no drops.
MAX_ADDED_MASS = 0.4  # kg
MAX_MASS_RATE = 0.04  # kg/s (the weight experiment fills at 0.02 kg/s)
TACTILE_NOISE = 0.01  # N per electrode, as in the weight experiment


def episode_parameters(seed: int, index: int) -> dict:
    """The random draw of one training grasp (JSON-serialisable)."""
    rng = np.random.default_rng([seed, index])
    kx = float(np.exp(rng.uniform(np.log(150.0), np.log(800.0))))
    ratio = rng.uniform(0.7, 1.3, 2)
    params = {
        "object": str(rng.choice(TRAINING_OBJECTS)),
        "friction": float(rng.uniform(0.7, 1.0)),
        "stiffness": [kx, kx * ratio[0] / 6, kx * ratio[1] / 6],
        "added_mass": float(rng.uniform(0.0, MAX_ADDED_MASS)),
        "mass_rate": float(rng.uniform(0.0, MAX_MASS_RATE)),
        "push": None,
        "tactile_noise": TACTILE_NOISE,
    }
    if rng.random() < 0.3:
        angle = rng.uniform(0, 2 * np.pi)
        magnitude = rng.uniform(0.2, 0.8)
        params["push"] = [float(rng.uniform(0.5, 3.0)), 0.3,
                          [float(magnitude * np.cos(angle)), float(magnitude * np.sin(angle)), 0.0]]
    return params


def _run_one(args) -> tuple[int, dict]:
    index, seed, folder, hold_time = args
    import logging

    from drake_grasp.adaptation.episode import run_episode
    from drake_grasp.adaptation.tactile import TactileNoise
    from drake_grasp.objects import get_object
    from drake_grasp.station import Scenario
    from drake_grasp.station.scenario import apply_overrides

    logging.getLogger("drake").setLevel(logging.WARNING)
    p = episode_parameters(seed, index)
    scenario = apply_overrides(Scenario(), {"object.name": p["object"], "plant.friction": p["friction"]})
    m0 = get_object(p["object"]).mass

    def mass(t):
        return m0 + p["added_mass"] + p["mass_rate"] * max(t, 0.0)

    push = None if p["push"] is None else (p["push"][0], p["push"][1], np.array(p["push"][2]))
    noise = TactileNoise(noise=p.get("tactile_noise", 0.0), seed=int(seed) * 1_000_003 + int(index))
    rec = run_episode(scenario, duration=hold_time, stiffness=p["stiffness"], mass_schedule=mass, push=push,
                      record_period=SAMPLE_PERIOD, tactile_noise=noise)
    path = Path(folder) / f"ep_{index:05d}.npz"
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, t=rec.t, K=rec.stiffness, L=rec.rest_length, S=rec.tactile, mass=rec.mass,
                        hold_start=rec.hold_start, drop_time=rec.drop_time, finite=rec.finite,
                        displacement=rec.displacement, contacts=rec.contacts, params=json.dumps(p))
    os.replace(tmp, path)  # atomic: a killed run leaves no half-written episode
    return index, {"dropped": rec.dropped, "wall": rec.wall_time_s}


def collect(out_dir, *, grasps: int, seed: int = 0, workers: int = 1, progress: bool = True,
            hold_time: float = HOLD_TIME) -> Path:
    """Simulates the missing episodes ``0..grasps-1`` into ``out_dir/episodes``.

    Returns the episode folder. Existing episode files are kept (resume); a folder holds
    one seed and one hold time.
    """
    if grasps < 1:
        raise InvalidInputError(f"--grasps must be >= 1, got {grasps}")
    if workers < 1:
        raise InvalidInputError(f"--workers must be >= 1, got {workers}")
    folder = Path(out_dir) / "episodes"
    folder.mkdir(parents=True, exist_ok=True)
    meta = folder / "seed.json"
    settings = {"seed": seed, "hold_time": hold_time, "design": DESIGN}
    if meta.exists():
        stored = json.loads(meta.read_text())
        # A cache written before "design" existed had hold_time 4 s, so the hold time tells them apart.
        if {k: stored.get(k, DESIGN if k == "design" else None) for k in settings} != settings:
            raise InvalidInputError(f"{folder} holds episodes of {stored}, not {settings}; "
                                    "use another --out or the same --seed")
    meta.write_text(json.dumps(settings))
    todo = [i for i in range(grasps) if not (folder / f"ep_{i:05d}.npz").exists()]
    from tqdm import tqdm

    bar = tqdm(total=grasps, initial=grasps - len(todo), desc="grasps", unit="grasp", disable=not progress)
    jobs = [(i, seed, str(folder), hold_time) for i in todo]
    if workers == 1:
        for job in jobs:
            _run_one(job)
            bar.update(1)
    else:
        import multiprocessing as mp

        with mp.get_context("spawn").Pool(workers) as pool:
            for _ in pool.imap_unordered(_run_one, jobs):
                bar.update(1)
    bar.close()
    return folder


def labelled_samples(folder, grasps: int | None = None) -> dict:
    """Stacks the labelled samples of the cached episodes (see the module docstring).

    Returns a dict of K (N, 3), L (N, 3), S (N, 57), y (N,: 1 = lost within 2 s),
    episode (N,), time_to_loss (N, s; inf if never lost), object (N, name), and the
    episode count.
    """
    files = sorted(Path(folder).glob("ep_*.npz"))
    if grasps is not None:
        files = [f for f in files if int(f.stem.split("_")[1]) < grasps]
    out = {k: [] for k in ("K", "L", "S", "y", "episode", "time_to_loss", "object")}
    for f in files:
        with np.load(f) as d:
            if not bool(d["finite"]):
                continue
            t, hold, drop = d["t"], float(d["hold_start"]), float(d["drop_time"])
            end = t[-1]
            keep = t >= hold + SETTLE
            params = json.loads(str(d["params"])) if "params" in d.files else {}
            push = params.get("push")
            if not np.isfinite(drop):
                drop = np.inf
            if np.isfinite(drop):
                keep &= t < drop
                y = (drop - t) <= HORIZON
                if push is not None and hold + push[0] < drop:
                    keep &= t >= hold + push[0]  # lost after a push that had not begun: not in the state
            else:
                keep &= t <= end - HORIZON
                y = np.zeros(len(t), bool)
            out["K"].append(d["K"][keep])
            out["L"].append(d["L"][keep])
            out["S"].append(d["S"][keep])
            out["y"].append(y[keep])
            out["episode"].append(np.full(int(keep.sum()), int(f.stem.split("_")[1])))
            out["time_to_loss"].append((drop - t)[keep])  # inf: never lost
            out["object"].append(np.full(int(keep.sum()), str(params.get("object", ""))))
    if not out["y"] or sum(len(y) for y in out["y"]) == 0:
        raise InvalidInputError(f"no labelled samples in {folder}; run more grasps")
    res = {k: np.concatenate(v) for k, v in out.items()}
    res["episodes"] = len(files)
    return res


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

    def label(self) -> str:
        return (f"{self.n_components}c/{self.tactile_kind}{'-std' if self.standardise_tactile else ''}"
                f"-{self.n_tactile}{'/logK' if self.log_stiffness else ''}")


def fit_config(data: dict, mask: np.ndarray, config: ModelConfig, seed: int = 0) -> StabilityModel:
    """Θ fitted on the stable samples of ``mask`` (Eq. 18 is a model of stable grasps)."""
    stable = mask & (data["y"] == 0)
    return StabilityModel.fit(data["K"][stable], data["L"][stable], data["S"][stable],
                              n_components=config.n_components, n_tactile=config.n_tactile, seed=seed,
                              tactile_kind=config.tactile_kind, log_stiffness=config.log_stiffness,
                              standardise_tactile=config.standardise_tactile)


def _scores(model: StabilityModel, data: dict) -> np.ndarray:
    """−log p (Eq. 18) of every sample: higher = more likely to drop."""
    return -model.log_likelihood(model.encode(data["K"], data["L"], data["S"]))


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

    def to_json(self) -> dict:
        out = dataclasses.asdict(self)
        for row in out["splits"]:
            row["config"] = row["config"] if isinstance(row["config"], str) else ModelConfig(**row["config"]).label()
        return out


def cross_validate(data: dict, candidates, *, folds: int = 4, repeats: int = 3, seed: int = 0,
                   baseline: StabilityModel | None = None, n_boot: int = 500, false_alarm: float | None = None,
                   progress: bool = False) -> CrossValidation:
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
    """
    from tqdm import tqdm

    candidates = list(candidates)
    y = data["y"].astype(int)
    ep = data["episode"]
    masks = grasp_folds(ep, y, folds=folds, repeats=repeats, seed=seed)
    base_score = _scores(baseline, data) if baseline is not None else None
    rows, scores, tp, fp, npos, nneg = [], [], 0, 0, 0, 0
    for i, test in enumerate(tqdm(masks, desc="splits", disable=not progress)):
        train_mask = ~test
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
        w = np.bincount(rng.integers(0, len(grasps), len(grasps)), minlength=len(grasps))[index].astype(float)
        boot.append(np.nanmean([_auc(y[t], s[t], w[t]) for t, s in zip(masks, scores)]))
        if base_score is not None:
            boot_base.append(np.nanmean([_auc(y[t], base_score[t], w[t]) for t in masks]))
    boot = np.array(boot)

    def ci(a):
        return (float(np.nanpercentile(a, 2.5)), float(np.nanpercentile(a, 97.5)))

    aucs = np.array([r["auc"] for r in rows])
    base = np.array(boot_base) if boot_base else None
    return CrossValidation(
        splits=rows, auc_mean=float(np.nanmean(aucs)), auc_sd=float(np.nanstd(aucs)), auc_ci=ci(boot),
        baseline_mean=(float(np.nanmean([r["baseline_auc"] for r in rows])) if base is not None else None),
        baseline_ci=ci(base) if base is not None else None,
        difference_ci=ci(boot - base) if base is not None else None,
        threshold_tpr=tp / max(npos, 1), threshold_fpr=fp / max(nneg, 1))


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
                       "tactile_kind": cfg.tactile_kind, "log_stiffness": cfg.log_stiffness})
    return model, rows

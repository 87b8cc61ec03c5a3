"""Training data and training of the stability model Θ (HFTS §IV, Eq. 18).

**Data** (:func:`collect`, design ``DESIGN`` = 3; design 2 made the v4 cache). Each
randomised grasp (episode ``i`` of seed ``s`` draws its parameters from
``numpy.random.default_rng([s, i])``) picks an object from ``TRAINING_OBJECTS``, a
friction coefficient μ ~ U(0.7, 1.0), a stiffness K = K_x (1, r_y/6, r_z/6) with K_x
log-uniform in ``STIFFNESS_RANGE`` (design 2: 150–800 N/m; design 3: 300–1200 N/m,
complementing design 2 up to beyond the weight experiment's 1000 N/m) and r ~ U(0.7,
1.3), an added mass (the paper's pepper beans) of U(0, ``MAX_ADDED_MASS`` · f) kg in the
object before it is lifted plus a slow further filling of U(0, ``MAX_MASS_RATE`` · f)
kg/s during the hold (f = 1 in design 2, (K_x / 240 N/m)^0.6 in design 3: a firmer grasp
carries more, so it still drops now and then), tactile noise of ``TACTILE_NOISE`` N per
electrode (as in the weight experiment), and, with probability 0.3, a horizontal push
of U(0.2, 0.8) N for 0.3 s, U(0.5, 3) s into the hold. The load is in place before the
first labelled sample (a sudden step of the load made the object slip at once), so the
state at a sample carries most of what decides the outcome. The grasp runs without
adaptation (fixed K) for ``HOLD_TIME`` s of hold or until the object is lost
(:mod:`~drake_grasp.adaptation.episode`). Episodes are cached one file each
(``episodes/ep_00012.npz``), so an interrupted run resumes where it stopped; a folder
holds one seed, hold time and design.

**The K recorded is the K applied.** The impedance controller clips every component of
K at ``ImpedanceParams.max_stiffness`` (600 N/m by default), while an episode records
the supervisor's command. Design 3 runs with the controller's bound raised to
``TRAINING_MAX_STIFFNESS`` (≥ every K drawn) and stores ``ImpedanceParams.applied_stiffness``
of the command (also the raw command as ``K_commanded``); design-2 episodes (bound
600 N/m, commanded K up to 800) are clipped back to 600 N/m when they are read
(:func:`labelled_samples`), so their samples carry the stiffness that acted.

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
Every sample also carries L at ``LAGS`` earlier samples, for the history features of
the v5 model (:func:`~drake_grasp.adaptation.stability.parse_history`).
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
           "fit_config", "grasp_folds", "history_of", "labelled_samples", "select_config", "train", "train_selected"]

TRAINING_OBJECTS = ("bottle1", "bottle2", "rivella", "milk", "spray", "jug", "box", "cylinder")
DESIGN = 3  # version of the random draw below; a cache folder holds one design
DESIGNS = (2, 3)
HOLD_TIME = 6.0  # s
HORIZON = 2.0  # s: "a drop within 2 s"
SETTLE = 0.5  # s after the hold began
SAMPLE_PERIOD = 0.05  # s
# Since the impedance law holds the grasp centre (impedance.py) a fingertip grasp carries
# 250 g and more at K0; the old 0.15 kg bound produced almost no drops.
MAX_ADDED_MASS = 0.4  # kg (design 2; design 3 scales it with K, see episode_parameters)
MAX_MASS_RATE = 0.04  # kg/s (design 2; design 3 scales it with K)
TACTILE_NOISE = 0.01  # N per electrode, as in the weight experiment
# Design 3 draws K_x up to 1200 N/m (force adaptation in the weight experiment goes to
# 1000 N/m) and raises the impedance controller's bound for the run to the same value, so
# the K recorded is the K applied. Design-2 episodes ran with the controller's default
# bound (600 N/m) while recording the commanded K; labelled_samples clips them back.
STIFFNESS_RANGE = {2: (150.0, 800.0), 3: (300.0, 1200.0)}  # N/m, K_x log-uniform (design 3 complements design 2)
TRAINING_MAX_STIFFNESS = 1200.0  # N/m, ImpedanceParams.max_stiffness during design-3 runs
DESIGN2_MAX_STIFFNESS = 600.0  # N/m, the controller bound design-2 episodes ran with
LOAD_EXPONENT = 0.6  # design 3: load bounds x (K_x / 240 N/m)^0.6 (a firmer grasp carries more)


def episode_parameters(seed: int, index: int, design: int = DESIGN) -> dict:
    """The random draw of one training grasp (JSON-serialisable) of ``design`` 2 or 3."""
    if design not in DESIGNS:
        raise InvalidInputError(f"training design must be one of {DESIGNS}, got {design}")
    rng = np.random.default_rng([seed, index])
    lo, hi = STIFFNESS_RANGE[design]
    kx = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    ratio = rng.uniform(0.7, 1.3, 2)
    load = (kx / 240.0) ** LOAD_EXPONENT if design >= 3 else 1.0
    params = {
        "object": str(rng.choice(TRAINING_OBJECTS)),
        "friction": float(rng.uniform(0.7, 1.0)),
        "stiffness": [kx, kx * ratio[0] / 6, kx * ratio[1] / 6],
        "added_mass": float(rng.uniform(0.0, MAX_ADDED_MASS * load)),
        "mass_rate": float(rng.uniform(0.0, MAX_MASS_RATE * load)),
        "push": None,
        "tactile_noise": TACTILE_NOISE,
    }
    if rng.random() < 0.3:
        angle = rng.uniform(0, 2 * np.pi)
        magnitude = rng.uniform(0.2, 0.8)
        params["push"] = [float(rng.uniform(0.5, 3.0)), 0.3,
                          [float(magnitude * np.cos(angle)), float(magnitude * np.sin(angle)), 0.0]]
    if design >= 3:
        params["design"] = design
        params["max_stiffness"] = TRAINING_MAX_STIFFNESS
    return params


def _run_one(args) -> tuple[int, dict]:
    index, seed, folder, hold_time, design = args
    import logging

    from drake_grasp.adaptation.episode import run_episode
    from drake_grasp.adaptation.impedance import ImpedanceParams
    from drake_grasp.adaptation.tactile import TactileNoise
    from drake_grasp.objects import get_object
    from drake_grasp.station import Scenario
    from drake_grasp.station.scenario import apply_overrides

    logging.getLogger("drake").setLevel(logging.WARNING)
    p = episode_parameters(seed, index, design)
    impedance = ImpedanceParams(max_stiffness=p.get("max_stiffness", DESIGN2_MAX_STIFFNESS))
    scenario = apply_overrides(Scenario(), {"object.name": p["object"], "plant.friction": p["friction"]})
    m0 = get_object(p["object"]).mass

    def mass(t):
        return m0 + p["added_mass"] + p["mass_rate"] * max(t, 0.0)

    push = None if p["push"] is None else (p["push"][0], p["push"][1], np.array(p["push"][2]))
    noise = TactileNoise(noise=p.get("tactile_noise", 0.0), seed=int(seed) * 1_000_003 + int(index))
    rec = run_episode(scenario, duration=hold_time, stiffness=p["stiffness"], mass_schedule=mass, push=push,
                      record_period=SAMPLE_PERIOD, tactile_noise=noise, impedance=impedance)
    path = Path(folder) / f"ep_{index:05d}.npz"
    tmp = path.with_suffix(".tmp.npz")
    # K: what the controller applied (the supervisor's command, clipped by the controller's bound).
    np.savez_compressed(tmp, t=rec.t, K=impedance.applied_stiffness(rec.stiffness), K_commanded=rec.stiffness,
                        L=rec.rest_length, S=rec.tactile, mass=rec.mass,
                        hold_start=rec.hold_start, drop_time=rec.drop_time, finite=rec.finite,
                        displacement=rec.displacement, contacts=rec.contacts, params=json.dumps(p))
    os.replace(tmp, path)  # atomic: a killed run leaves no half-written episode
    return index, {"dropped": rec.dropped, "wall": rec.wall_time_s}


def collect(out_dir, *, grasps: int, seed: int = 0, workers: int = 1, progress: bool = True,
            hold_time: float = HOLD_TIME, design: int = DESIGN) -> Path:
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
    if design not in DESIGNS:
        raise InvalidInputError(f"training design must be one of {DESIGNS}, got {design}")
    settings = {"seed": seed, "hold_time": hold_time, "design": design}
    if meta.exists():
        stored = json.loads(meta.read_text())
        # A cache written before "design" existed had hold_time 4 s, so the hold time tells them apart.
        if {k: stored.get(k, 2 if k == "design" else None) for k in settings} != settings:
            raise InvalidInputError(f"{folder} holds episodes of {stored}, not {settings}; "
                                    "use another --out or the same --seed")
    meta.write_text(json.dumps(settings))
    todo = [i for i in range(grasps) if not (folder / f"ep_{i:05d}.npz").exists()]
    from tqdm import tqdm

    bar = tqdm(total=grasps, initial=grasps - len(todo), desc="grasps", unit="grasp", disable=not progress)
    jobs = [(i, seed, str(folder), hold_time, design) for i in todo]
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


LAGS = (1, 2, 5, 10, 20)  # samples (50 ms each) of history returned with every labelled sample


def labelled_samples(folder, grasps: int | None = None) -> dict:
    """Stacks the labelled samples of the cached episodes (see the module docstring).

    ``folder`` is an episode folder or a list of them (e.g. a design-2 and a design-3
    cache); episode ids of the i-th folder are offset by i × 100 000 so grasps stay
    distinct. ``grasps`` (if given) keeps the episodes ``0..grasps-1`` of the FIRST folder
    and all of the others.

    Returns a dict of K (N, 3: the stiffness the controller applied), L (N, 3), S (N, 57),
    K_lag / L_lag / S_lag (N, len(LAGS), ·: the same ``LAGS`` samples earlier, for rate
    features), L0 (N, 3: L at the first sample of the hold), y (N,: 1 = lost within 2 s),
    episode (N,), time_to_loss (N, s; inf if never lost), object (N, name), and the
    episode count.
    """
    folders = [folder] if isinstance(folder, (str, Path)) else list(folder)
    keys = ("K", "L", "S", "K_lag", "L_lag", "S_lag", "L0", "y", "episode", "time_to_loss", "object")
    out = {k: [] for k in keys}
    n_files = 0
    for fi, fold in enumerate(folders):
        files = sorted(Path(fold).glob("ep_*.npz"))
        if grasps is not None and fi == 0:
            files = [f for f in files if int(f.stem.split("_")[1]) < grasps]
        n_files += len(files)
        for f in files:
            _episode_samples(f, fi * 100_000 + int(f.stem.split("_")[1]), out)
    if not out["y"] or sum(len(y) for y in out["y"]) == 0:
        raise InvalidInputError(f"no labelled samples in {folder}; run more grasps")
    res = {k: np.concatenate(v) for k, v in out.items()}
    res["episodes"] = n_files
    return res


def _episode_samples(f: Path, episode: int, out: dict) -> None:
    with np.load(f) as d:
        if not bool(d["finite"]):
            return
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
        # The K the controller applied: design-2 runs recorded the command, clipped at 600 N/m.
        K = np.clip(d["K"], 0.0, params.get("max_stiffness", DESIGN2_MAX_STIFFNESS))
        idx = np.flatnonzero(keep)
        lag = np.maximum(idx[:, None] - np.array(LAGS)[None, :], 0)  # (n, lags)
        first = int(np.searchsorted(t, hold - 1e-9))
        out["K"].append(K[idx])
        out["L"].append(d["L"][idx])
        out["S"].append(d["S"][idx])
        out["K_lag"].append(K[lag])
        out["L_lag"].append(d["L"][lag])
        out["S_lag"].append(d["S"][lag])
        out["L0"].append(np.repeat(d["L"][min(first, len(t) - 1)][None, :], len(idx), axis=0))
        out["y"].append(y[idx])
        out["episode"].append(np.full(len(idx), episode))
        out["time_to_loss"].append((drop - t)[idx])  # inf: never lost
        out["object"].append(np.full(len(idx), str(params.get("object", ""))))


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

    def label(self) -> str:
        return (f"{self.n_components}c/{self.tactile_kind}{'-std' if self.standardise_tactile else ''}"
                f"-{self.n_tactile}{'/logK' if self.log_stiffness else ''}"
                f"{'/' + self.history if self.history else ''}")


def history_of(data: dict, mask: np.ndarray | None = None, lags=None) -> dict:
    """lag (s) → L that long before each sample, from ``labelled_samples``' L_lag."""
    mask = slice(None) if mask is None else mask
    out = {round(n * SAMPLE_PERIOD, 9): data["L_lag"][mask, j] for j, n in enumerate(LAGS)}
    if lags is not None:
        missing = [lag for lag in lags if round(lag, 9) not in out]
        if missing:
            raise InvalidInputError(f"history lags {missing} s are not among the recorded "
                                    f"{[round(n * SAMPLE_PERIOD, 9) for n in LAGS]} s")
        out = {lag: out[round(lag, 9)] for lag in lags}
    return out


def fit_config(data: dict, mask: np.ndarray, config: ModelConfig, seed: int = 0) -> StabilityModel:
    """Θ fitted on the stable samples of ``mask`` (Eq. 18 is a model of stable grasps)."""
    from drake_grasp.adaptation.stability import parse_history

    stable = mask & (data["y"] == 0)
    spec = parse_history(config.history)
    history = history_of(data, stable, [lag for _, lag in spec]) if spec else None
    return StabilityModel.fit(data["K"][stable], data["L"][stable], data["S"][stable],
                              n_components=config.n_components, n_tactile=config.n_tactile, seed=seed,
                              tactile_kind=config.tactile_kind, log_stiffness=config.log_stiffness,
                              standardise_tactile=config.standardise_tactile, history_spec=spec,
                              history=history)


def _scores(model: StabilityModel, data: dict) -> np.ndarray:
    """−log p (Eq. 18) of every sample: higher = more likely to drop."""
    history = history_of(data, lags=model.history_lags) if model.history else None
    return -model.log_likelihood(model.encode(data["K"], data["L"], data["S"], history))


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
                       "tactile_kind": cfg.tactile_kind, "log_stiffness": cfg.log_stiffness,
                       "history": cfg.history})
    return model, rows

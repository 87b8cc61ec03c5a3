"""Training data and training of the stability model Θ (HFTS §IV, Eq. 18).

**Data** (:func:`collect`). Each randomised grasp (episode ``i`` of seed ``s`` draws its
parameters from ``numpy.random.default_rng([s, i])``) picks an object from
``TRAINING_OBJECTS``, a friction coefficient μ ~ U(0.7, 1.0), a stiffness
K = K_x (1, r_y/6, r_z/6) with K_x log-uniform in [150, 800] N/m and r ~ U(0.7, 1.3),
an added mass (the paper's pepper beans) of U(0, ``MAX_ADDED_MASS``) kg in the object
before it is lifted plus a slow further filling of U(0, ``MAX_MASS_RATE``) kg/s during the hold, and, with
probability 0.3, a horizontal push of U(0.2, 0.8) N for 0.3 s, U(0.5, 3) s into the
hold. The load is in place before the first labelled sample (a sudden step of the load
made the object slip at once), so the state at a sample carries what decides the
outcome; a mass ramp of several grams per second would make "dropped within 2 s" a
property of the future filling rather than of the grasp (we measured a held-out AUC of
0.5–0.6 for that design). The grasp runs without adaptation (fixed K) for ``HOLD_TIME``
s of hold or until the object is lost (:mod:`~drake_grasp.adaptation.episode`).
Episodes are cached one file each (``episodes/ep_00012.npz``), so an interrupted run
resumes where it stopped.

**Labels.** Every hold sample g = (K, L, S) taken ``SETTLE`` s after the hold began is
*unstable* if the object is lost within ``HORIZON`` = 2 s after it, *stable* if it is
still held 2 s later; samples of the last 2 s of a run that never dropped are unlabelled
(censored), samples after a loss are dropped.

**Training** (:func:`train`). Episodes are split 75/25 by episode (never by sample, so
held-out grasps are unseen). Θ is fitted on the stable samples of the training episodes;
the log-likelihood threshold maximises Youden's J (true-positive rate − false-positive
rate for "drop within 2 s") on all training samples; the ROC AUC of −log p for a drop
within 2 s is reported on the held-out episodes.

**What we measured** (held-out AUC; mean over 8 random 75/25 episode splits unless
noted). The target of 0.9 is not reached: with 148 grasps (seed 5) the shipped model
scores 0.81 on its held-out split, 0.82 on average over splits. Raw-reading PCA gives
0.72–0.76, the tactile centroid moments 0.81–0.83, log K rather than K +0.02–0.04; more
components than 3–4 overfit. A shear gain of 2 instead of 0.5 in the tactile kernel
dropped the AUC to 0.6. Samples close to a loss are well separated (0.88 within 0.5 s
of it) and samples 1.5–2 s before it poorly (0.68): the slow creep that precedes many
losses in our point-contact simulation is barely visible in one (K, L, S) snapshot.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import numpy as np

from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.errors import InvalidInputError

__all__ = ["TRAINING_OBJECTS", "collect", "episode_parameters", "labelled_samples", "train"]

TRAINING_OBJECTS = ("bottle1", "bottle2", "rivella", "milk", "spray", "jug", "box", "cylinder")
HOLD_TIME = 4.0  # s
HORIZON = 2.0  # s: "a drop within 2 s"
SETTLE = 0.5  # s after the hold began
SAMPLE_PERIOD = 0.05  # s
# Since the impedance law holds the grasp centre (impedance.py) a fingertip grasp carries
# 250 g and more at K0; the old 0.15 kg bound produced almost no drops.
MAX_ADDED_MASS = 0.5  # kg
MAX_MASS_RATE = 0.05  # kg/s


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
    rec = run_episode(scenario, duration=hold_time, stiffness=p["stiffness"], mass_schedule=mass, push=push,
                      record_period=SAMPLE_PERIOD)
    path = Path(folder) / f"ep_{index:05d}.npz"
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, t=rec.t, K=rec.stiffness, L=rec.rest_length, S=rec.tactile, mass=rec.mass,
                        hold_start=rec.hold_start, drop_time=rec.drop_time, finite=rec.finite,
                        params=json.dumps(p))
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
    settings = {"seed": seed, "hold_time": hold_time}
    if meta.exists() and json.loads(meta.read_text()) != settings:
        raise InvalidInputError(f"{folder} holds episodes of {json.loads(meta.read_text())}, not {settings}; "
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
    episode (N,), and the episode count.
    """
    files = sorted(Path(folder).glob("ep_*.npz"))
    if grasps is not None:
        files = [f for f in files if int(f.stem.split("_")[1]) < grasps]
    out = {k: [] for k in ("K", "L", "S", "y", "episode")}
    for f in files:
        with np.load(f) as d:
            if not bool(d["finite"]):
                continue
            t, hold, drop = d["t"], float(d["hold_start"]), float(d["drop_time"])
            end = t[-1]
            keep = t >= hold + SETTLE
            if np.isfinite(drop):
                keep &= t < drop
                y = (drop - t) <= HORIZON
            else:
                keep &= t <= end - HORIZON
                y = np.zeros(len(t), bool)
            out["K"].append(d["K"][keep])
            out["L"].append(d["L"][keep])
            out["S"].append(d["S"][keep])
            out["y"].append(y[keep])
            out["episode"].append(np.full(int(keep.sum()), int(f.stem.split("_")[1])))
    if not out["y"] or sum(len(y) for y in out["y"]) == 0:
        raise InvalidInputError(f"no labelled samples in {folder}; run more grasps")
    res = {k: np.concatenate(v) for k, v in out.items()}
    res["episodes"] = len(files)
    return res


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

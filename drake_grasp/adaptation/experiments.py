"""The weight experiment of HFTS §VI-B.1 (Fig. 15) and its time plot (Fig. 18).

For each object, condition (``none``: no adaptation, ``force``: force adaptation only,
``gait``: force adaptation plus finger gaiting) and seed, the object is grasped with
the scripted fingertip grasp, lifted, and then filled: its mass grows by ``rate`` kg/s
(the paper pours in pepper beans) until the estimator has predicted an unstable grasp
for more than 2 s, the object is lost (slip > 20 mm or contact lost), or ``max_time``
s have passed. The *weight held* is the object's mass (kg) at that moment.

A seed moves the object by up to ±5 mm and ±0.1 rad on the table (so the grasp lands
differently) and seeds the tactile noise (0.01 N); conditions with the same seed see the
same placement.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from drake_grasp.adaptation.stability import StabilityModel
from drake_grasp.adaptation.supervisor import ADAPTATION_MODES
from drake_grasp.adaptation.tactile import TactileNoise
from drake_grasp.errors import TaskFailedError

__all__ = ["WeightRun", "plot_time_series", "plot_weights", "run_weight_experiment", "summarise"]

# N/m. Force adaptation's bound here: with the grasp centre held, a fixed K_x of 240 / 600
# / 1000 N/m drops bottle2 at 359 / 524 / 814 g (0.1 kg/s, seed 0; no joint reached its
# torque limit), so the package default of 600 would cap adaptation at 1.5x.
MAX_STIFFNESS = 1000.0


@dataclasses.dataclass
class WeightRun:
    object: str
    condition: str
    seed: int
    empty_mass_kg: float
    weight_held_kg: float
    reason: str  # "dropped", "predicted unstable > 2 s" or "max_time"
    gaits: int
    switches: int
    finite: bool
    wall_time_s: float
    plan_times_ms: list
    nodes_explored: list
    max_stiffness: float = float("nan")  # N/m, the largest K_x commanded
    unstable_fraction: float = float("nan")  # of the hold's samples predicted unstable


    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def _scenario(name: str, seed: int, friction: float):
    from drake_grasp.station import Scenario
    from drake_grasp.station.scenario import apply_overrides

    rng = np.random.default_rng([seed, 77])
    base = Scenario()
    position = list(np.asarray(base.object.position) + np.r_[rng.uniform(-0.005, 0.005, 2), 0.0])
    return apply_overrides(base, {"object.name": name, "object.position": position,
                                  "object.yaw": float(rng.uniform(-0.1, 0.1)), "plant.friction": friction})


def weight_run(name: str, condition: str, seed: int, *, model: StabilityModel, rate: float = 0.1,
               max_time: float = 15.0, friction: float = 1.0, record=None, supervisor: dict | None = None,
               max_stiffness: float = MAX_STIFFNESS) -> WeightRun:
    """One run of the weight experiment (module docstring); ``record`` receives the EpisodeRecord.

    ``max_stiffness`` (N/m) bounds force adaptation (supervisor and impedance controller);
    ``supervisor`` overrides other :class:`SupervisorConfig` fields."""
    from drake_grasp.adaptation.episode import run_episode
    from drake_grasp.adaptation.gaiting import gaiting_planner_for
    from drake_grasp.adaptation.impedance import ImpedanceParams
    from drake_grasp.objects import get_object

    if condition not in ADAPTATION_MODES:
        from drake_grasp.errors import UnknownNameError

        raise UnknownNameError("condition", condition, ADAPTATION_MODES)
    m0 = get_object(name).mass
    planners = []

    def factory(station):
        planners.append(gaiting_planner_for(station))
        return planners[-1]

    rec = run_episode(_scenario(name, seed, friction), duration=max_time, model=model, adaptation=condition,
                      mass_schedule=lambda t: m0 + rate * max(t, 0.0),
                      tactile_noise=TactileNoise(noise=0.01, seed=seed),
                      planner_factory=factory if condition == "gait" else None, unstable_stop=2.0,
                      impedance=ImpedanceParams(max_stiffness=max_stiffness),
                      supervisor={"max_stiffness": max_stiffness, **(supervisor or {})})
    if record is not None:
        record(rec)
    if rec.dropped:
        end, reason = rec.drop_time, "dropped"
    elif np.isfinite(rec.stop_time):
        end, reason = rec.stop_time, "predicted unstable > 2 s"
    else:
        end, reason = rec.t[-1], "max_time"
    held = float(np.interp(end, rec.t, rec.mass))
    plans = planners[0].plans if planners else []
    hold = (rec.t >= rec.hold_start) & (rec.t <= end)
    unstable = float(np.mean(np.isin(rec.stability[hold, 3], (1, 2)))) if np.any(hold) else float("nan")
    return WeightRun(object=name, condition=condition, seed=seed, empty_mass_kg=m0, weight_held_kg=held,
                     reason=reason, gaits=int(sum(1 for e in rec.switch_log if e[2] == "gait")),
                     switches=len(rec.switch_log), finite=bool(rec.finite), wall_time_s=round(rec.wall_time_s, 2),
                     plan_times_ms=[round(1000 * p.plan_time, 3) for p in plans],
                     nodes_explored=[int(p.nodes_explored) for p in plans],
                     max_stiffness=float(np.max(rec.stiffness[:, 0])), unstable_fraction=unstable)


def _job(args):
    """One run in a worker process: (WeightRun, EpisodeRecord or None)."""
    import logging

    logging.getLogger("drake").setLevel(logging.WARNING)
    (name, condition, seed), keep, model, kwargs = args
    records = []
    run = weight_run(name, condition, seed, model=model, record=records.append if keep else None, **kwargs)
    return run, (records[0] if records else None)


def run_weight_experiment(objects, *, conditions=ADAPTATION_MODES, seeds=range(5), model: StabilityModel,
                          out_dir=None, progress: bool = True, workers: int = 1, records: dict | None = None,
                          **kwargs) -> list[WeightRun]:
    """All runs; results are appended to ``out_dir/weight_runs.jsonl`` (a rerun skips done ones).

    ``workers`` > 1 runs that many processes. ``records``: a dict whose keys are
    (object, condition, seed) jobs; the EpisodeRecord of each such job run here is stored
    under its key (for the time plots)."""
    from tqdm import tqdm

    from drake_grasp.objects import get_object

    for name in objects:
        get_object(name)  # raises UnknownNameError listing the valid names
    jobs = [(o, c, s) for o in objects for c in conditions for s in seeds]
    done: dict = {}
    log = None
    if out_dir is not None:
        log = Path(out_dir) / "weight_runs.jsonl"
        log.parent.mkdir(parents=True, exist_ok=True)
        if log.exists():
            for line in log.read_text().splitlines():
                r = WeightRun(**json.loads(line))
                done[(r.object, r.condition, r.seed)] = r
    keep = set(records or ())
    todo = [(job, job in keep, model, kwargs) for job in jobs if job not in done]
    results = dict(done)
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="weight runs", disable=not progress)

    def finish(r, rec):
        results[(r.object, r.condition, r.seed)] = r
        if rec is not None and records is not None:
            records[(r.object, r.condition, r.seed)] = rec
        if log is not None:
            with log.open("a") as f:
                f.write(json.dumps(r.to_json()) + "\n")
        bar.update(1)

    if workers > 1 and len(todo) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            for future in as_completed([pool.submit(_job, a) for a in todo]):
                finish(*future.result())
    else:
        for a in todo:
            finish(*_job(a))
    bar.close()
    return [results[job] for job in jobs]


def summarise(runs: list[WeightRun]) -> dict:
    """{object: {condition: (mean g, std g, n)}} of the weight held, in grams (as Fig. 15)."""
    out: dict = {}
    for r in runs:
        out.setdefault(r.object, {}).setdefault(r.condition, []).append(1000 * r.weight_held_kg)
    return {o: {c: (float(np.mean(v)), float(np.std(v)), len(v)) for c, v in cs.items()} for o, cs in out.items()}


def plot_weights(runs: list[WeightRun], path) -> Path:
    """A grouped bar chart of weight held (mean ± std, g) per object and condition."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = summarise(runs)
    objects = list(table)
    conditions = [c for c in ADAPTATION_MODES if any(c in table[o] for o in objects)]
    fig, ax = plt.subplots(figsize=(1.8 + 1.4 * len(objects), 3.6))
    width = 0.8 / len(conditions)
    labels = {"none": "no adaptation", "force": "force adaptation", "gait": "force + gaiting"}
    for k, c in enumerate(conditions):
        means = [table[o].get(c, (np.nan,))[0] for o in objects]
        stds = [table[o].get(c, (0, 0))[1] for o in objects]
        ax.bar(np.arange(len(objects)) + (k - (len(conditions) - 1) / 2) * width, means, width, yerr=stds,
               capsize=3, label=labels[c])
    ax.set_xticks(np.arange(len(objects)), objects)
    ax.set_ylabel("weight held (g)")
    ax.set_title("Weight test (cf. HFTS Fig. 15)")
    ax.legend(frameon=False, fontsize=8)
    return save_figure(fig, path)


def plot_time_series(record, path, title: str = "", threshold: float | None = None) -> Path:
    """Fig. 18: |K| with gaiting events (red) and the object's mass (green, top) and
    log-likelihood (bottom, with the threshold) from the start of impedance control; a
    dotted line marks the hold start, a dashed one the drop."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = record.t
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
    a.plot(t, np.linalg.norm(record.stiffness, axis=1), color="k")
    for e in record.switch_log:
        if e[2] == "gait":
            a.axvline(e[0], color="r", lw=0.8)
    a.set_ylabel("|K| (N/m)")
    m = a.twinx()  # the filling, as the paper's x axis is time while the object fills
    m.plot(t, 1000 * np.asarray(record.mass), color="tab:green", lw=0.8)
    m.set_ylabel("mass (g)", color="tab:green")
    if np.isfinite(record.drop_time):
        a.axvline(record.drop_time, color="k", ls="--", lw=0.8)
    gripping = record.phase >= 2  # hold, adapt, gait, safe_hold
    ll = np.where((record.stability[:, 3] < 3) & gripping, record.stability[:, 0], np.nan)
    if np.any(np.isfinite(ll)):  # a drop sends log p to -1e3: keep the scale of the hold
        lo = (threshold - 30.0) if threshold is not None else float(np.nanpercentile(ll, 2))
        ll = np.maximum(ll, lo)
        b.set_ylim(lo - 1.0, float(np.nanmax(ll)) + 2.0)
    b.plot(t, ll, color="b")
    if threshold is not None:
        b.axhline(threshold, color="gray", ls="--", lw=0.8)
    for ax in (a, b):
        ax.axvline(record.hold_start, color="gray", ls=":", lw=0.8)
    b.set_ylabel("log p(g | Θ)")
    b.set_xlabel("t (s)")
    a.set_title(title or "grasp stiffness, gaiting (red) and stability likelihood")
    return save_figure(fig, path)



def save_figure(fig, path) -> Path:
    """Lays out ``fig``, writes it to ``path`` (PNG, 120 dpi, folders created), closes it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path

def check_runs(runs: list[WeightRun]) -> None:
    """Raises if a run crashed or produced NaN."""
    bad = [r for r in runs if not r.finite or not np.isfinite(r.weight_held_kg)]
    if bad:
        which = [(r.object, r.condition, r.seed) for r in bad]
        raise TaskFailedError(f"{len(bad)} runs crashed or produced NaN: {which}")

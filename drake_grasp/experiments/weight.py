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
import inspect
from pathlib import Path

import numpy as np

from drake_grasp.experiments.run_log import RunLog
from drake_grasp.adaptation.stability_model import StabilityModel
from drake_grasp.adaptation.supervisor import ADAPTATION_MODES
from drake_grasp.adaptation.tactile import TactileNoise
from drake_grasp.errors import TaskFailedError

__all__ = ["MAX_STIFFNESS", "WEIGHT_SUPERVISOR", "WeightRun", "gait_summary", "paired_difference", "plot_time_series",
           "plot_weights", "score_label", "report", "run_weight_experiment", "settings_fingerprint", "summarise",
           "weight_controller"]

# N/m. Force adaptation's bound here: with the grasp centre held, a fixed K_x of 240 / 600
# / 1000 N/m drops bottle2 at 359 / 524 / 814 g (0.1 kg/s, seed 0; no joint reached its
# torque limit), so the package default of 600 would cap adaptation at 1.5x.
MAX_STIFFNESS = 1000.0
# Force adaptation's reaction in this experiment (SupervisorConfig overrides; the package
# defaults, 600 N/m/s after 0.3 s, stay for the shaking experiment and data collection).
# Measured (shipped v4 model, seed 0, 0.1 kg/s): the first "unstable" sample comes 0.85 s
# before bottle1 drops and 0.35 s before spray does; at 600 N/m/s after 0.3 s K rose only
# 240 -> 278 (bottle1) and 240 -> 300 N/m (spray) before the drop (389 / 188 g held). At
# 3000 N/m/s after 0.05 s K reaches the bound within 0.3 s of the first unstable sample
# and the same runs held 804 / 363 g.
# Gaiting (session 11, docs/adaptation.md "Session 11"): one proactive gait, planned 0.3 s into
# the hold (the object still light), only for a grasp whose gravity-load capacity (LP, mu = 1) is
# below 1.2 N per N and that a fingertip move of <= 30 mm raises by >= 0.2 (capacity objective,
# the pendulum check of 10 mm), executed on a lifted path (8 mm, 0.6 s) and ended where the tip
# touches again; the gait spring 20000 N/m^2 (the package's 2000 pulls 0.03 N at 4 mm, so gaits
# stalled short of p-hat); no reactive gaits (the estimator's gaiting decisions adapt the force:
# every last-resort gait of sessions 9-10 started with the object 8-15 mm out in the hand and
# cost weight on average). Chosen on seeds 10-19 (probes), checked on seeds 20-79, not used to
# choose: gait - force +19.2 g (95 % +3.1 .. +35.2; 20-49 +16.6, 50-79 +21.8), a fifth of the runs
# gaited; session 12 added two fresh blocks (80-109 +14.2, 110-139 +11.7; 20-139: +16.1 g, 95 % +4.6 ..
# +27.6), all with session 11's settings (both fingers; the middle-only setting below equals them on
# seeds 110-139, which had no index gait). Without the 2 s rule the same gaits cost 26.0 / 7.2 / 16.6 g
# (seeds 20-49 / 50-79 / 110-139): the gain is mostly the rule's false alarms in the force runs, and
# about a quarter of the gaits drop the object. gait_last_resort and
# gait_friction stay (the friction check refuses a proactive gait the two holding tips could
# not carry; gait_last_resort is inert without reactive gaits).
WEIGHT_SUPERVISOR = {"stiffness_rate": 3000.0, "escalate_after": 0.05, "gait_last_resort": 1.5,
                     "gait_friction": 0.35, "gait_proactive": 0.3, "gait_reactive": False, "gait_lift": 0.008}
# During a gait the squeeze is balanced between the two holding fingertips
# (ImpedanceParams.gait_pinch, session 9): without it the lifted tip's squeeze command
# pushes the object toward where that tip was (impedance module docstring).
WEIGHT_GAIT_PINCH = True
WEIGHT_GAIT_GAIN = 20000.0  # N/m^2, the gait spring's Gamma (ImpedanceParams.gait_gain; package default 2000)
# The gait planner's options in this experiment (GaitSearch keyword arguments): above.
# Only the middle fingertip is relocated (session 12): every index gait of seeds 20-109 dropped the object.
WEIGHT_GAIT_SEARCH: dict = {"objective": "capacity", "min_margin": 0.01, "max_move": 0.03, "capacity_below": 1.2,
                            "fingers": (2,)}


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
    max_stiffness: float = float("nan")  # N/m, the largest K_x of the grasp (pre-gait K during an isotropic gait)
    unstable_fraction: float = float("nan")  # of the hold's samples predicted unstable
    # Fig. 21 per gait (see drake_grasp.experiments.shake.gait_statistics)
    gait_durations_ms: list = dataclasses.field(default_factory=list)
    likelihood_improvement: list = dataclasses.field(default_factory=list)
    rest_length_error_m: list = dataclasses.field(default_factory=list)
    plan_cpu_ms: list = dataclasses.field(default_factory=list)  # CPU time per plan (plan_times_ms is wall time)
    settings: str = ""  # settings_fingerprint of the run ("" : made before session 9)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def settings_fingerprint(model: StabilityModel, *, rate: float = 0.1, max_time: float = 15.0, friction: float = 1.0,
                         supervisor: dict | None = None, max_stiffness: float = MAX_STIFFNESS,
                         gait_search: dict | None = None) -> str:
    """12 hex digits naming everything a weight run's result depends on besides the code
    of the simulation itself: the controller (:func:`weight_controller`), the gait planner's
    options (:data:`WEIGHT_GAIT_SEARCH` and ``gait_search``; not named when there are none), the
    protocol's rate, time and friction, and the stability model's numbers. A rerun into a folder
    skips only runs with the same fingerprint (a run made with other settings is made
    again, and the report uses the new one)."""
    import hashlib
    import json

    impedance, settings = weight_controller(max_stiffness, supervisor)
    named = {"impedance": dataclasses.asdict(impedance), "supervisor": settings, "rate": rate, "max_time": max_time,
             "friction": friction}
    search = gait_search_options(gait_search)
    if search:  # absent when empty, so runs made before the planner had options keep their fingerprint
        named["gait_search"] = search
    h = hashlib.sha1(json.dumps(named, sort_keys=True, default=str).encode())
    for a in (model.weights, model.means, model.covariances, model.unstable_weights, np.r_[model.threshold]):
        if a is not None:
            h.update(np.ascontiguousarray(a, float).tobytes())
    return h.hexdigest()[:12]


def seeded_scenario(name: str, seed: int, friction: float):
    """The default station scenario with ``name`` at a seeded pose: the object moved by up to
    ±5 mm on the table and turned by up to ±0.1 rad, at friction coefficient ``friction``."""
    from drake_grasp.station import Scenario
    from drake_grasp.station.scenario import apply_overrides

    rng = np.random.default_rng([seed, 77])
    base = Scenario()
    position = list(np.asarray(base.object.position) + np.r_[rng.uniform(-0.005, 0.005, 2), 0.0])
    return apply_overrides(base, {"object.name": name, "object.position": position,
                                  "object.yaw": float(rng.uniform(-0.1, 0.1)), "plant.friction": friction})


def weight_run(name: str, condition: str, seed: int, *, model: StabilityModel, rate: float = 0.1,
               max_time: float = 15.0, friction: float = 1.0, record=None, supervisor: dict | None = None,
               max_stiffness: float = MAX_STIFFNESS, gait_search: dict | None = None) -> WeightRun:
    """One run of the weight experiment (module docstring); ``record`` receives the EpisodeRecord.

    ``max_stiffness`` (N/m) bounds force adaptation (supervisor and impedance controller);
    ``supervisor`` overrides other :class:`SupervisorConfig` fields (on top of
    :data:`WEIGHT_SUPERVISOR`), ``gait_search`` the planner's (:class:`~drake_grasp.adaptation.gaiting.GaitSearch`
    keyword arguments, on top of :data:`WEIGHT_GAIT_SEARCH`). The same settings apply to all three conditions."""
    from drake_grasp.experiments.episode import run_episode
    from drake_grasp.adaptation.gaiting import gaiting_planner_for
    from drake_grasp.experiments.shake import gait_statistics
    from drake_grasp.objects import get_object

    if condition not in ADAPTATION_MODES:
        from drake_grasp.errors import UnknownNameError

        raise UnknownNameError("condition", condition, ADAPTATION_MODES)
    m0 = get_object(name).mass
    planners = []

    search = gait_search_options(gait_search)

    def factory(station):
        planners.append(gaiting_planner_for(station, **search))
        return planners[-1]

    samples: dict = {"t": [], "tips": [], "gait_target": []}

    def sample(t, root, ad):  # for the gaiting statistics
        samples["t"].append(t)
        samples["tips"].append(ad.impedance.GetOutputPort("fingertip_positions").Eval(
            ad.impedance.GetMyContextFromRoot(root)).reshape(3, 3).copy())
        samples["gait_target"].append(ad.supervisor.GetOutputPort("gait_goal").Eval(
            ad.supervisor.GetMyContextFromRoot(root)).copy())

    impedance, settings = weight_controller(max_stiffness, supervisor)
    rec = run_episode(seeded_scenario(name, seed, friction), duration=max_time, model=model, adaptation=condition,
                      mass_schedule=lambda t: m0 + rate * max(t, 0.0),
                      tactile_noise=TactileNoise(noise=0.01, seed=seed),
                      planner_factory=factory if condition == "gait" else None, unstable_stop=UNSTABLE_STOP,
                      impedance=impedance, supervisor=settings, on_sample=sample)
    if record is not None:
        record(rec)
    stats = gait_statistics(rec, {k: np.asarray(v) for k, v in samples.items()})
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
                     reason=reason, gaits=int(sum(1 for e in rec.switch_log if e[2] == "gait" and e[1] != "gait")),
                     switches=len(rec.switch_log), finite=bool(rec.finite), wall_time_s=round(rec.wall_time_s, 2),
                     plan_times_ms=[round(1000 * p.plan_time, 3) for p in plans],
                     plan_cpu_ms=[round(1000 * p.cpu_time, 3) for p in plans],
                     nodes_explored=[int(p.nodes_explored) for p in plans],
                     max_stiffness=float(np.max(rec.stiffness[:, 0])), unstable_fraction=unstable,
                     settings=settings_fingerprint(model, rate=rate, max_time=max_time, friction=friction,
                                                   gait_search=gait_search,
                                                   supervisor=supervisor, max_stiffness=max_stiffness), **stats)


def gait_search_options(gait_search: dict | None = None) -> dict:
    """:data:`WEIGHT_GAIT_SEARCH` with ``gait_search`` on top, checked against
    :class:`~drake_grasp.adaptation.gaiting.GaitSearch`'s options (an unknown one raises
    InvalidInputError here, before any run, not inside the gait condition's episode)."""
    from drake_grasp.adaptation.gaiting import GaitSearch
    from drake_grasp.errors import InvalidInputError

    search = {**WEIGHT_GAIT_SEARCH, **(gait_search or {})}
    valid = set(inspect.signature(GaitSearch).parameters) - {"hierarchy", "unit_points", "unit_normals", "workspace",
                                                              "com"}
    unknown = sorted(set(search) - valid)
    if unknown:
        raise InvalidInputError(f"unknown gait planner option(s) {unknown}; valid: {sorted(valid)}")
    if "fingers" in search:  # checked here, before any run; [2], (2,) and {2} name the same settings
        from drake_grasp.adaptation.gaiting import relocatable_fingers

        search["fingers"] = relocatable_fingers(search["fingers"])
    return search


UNSTABLE_STOP = 2.0  # s: a run ends once the estimator has predicted "unstable" this long (HFTS §VI-B.1)


def weight_controller(max_stiffness: float = MAX_STIFFNESS, supervisor: dict | None = None):
    """(ImpedanceParams, SupervisorConfig overrides) of the weight experiment: force
    adaptation bounded at ``max_stiffness`` N/m, the gait pinch (:data:`WEIGHT_GAIT_PINCH`), the
    gait spring (:data:`WEIGHT_GAIT_GAIN`) and :data:`WEIGHT_SUPERVISOR`, then ``supervisor``.
    Used by :func:`weight_run`, :func:`settings_fingerprint`, ``diagrams/adaptation_weight.py``
    and training design 4 (which pins its own gait rule and gain over these)."""
    from drake_grasp.adaptation.impedance import ImpedanceParams

    return (ImpedanceParams(max_stiffness=max_stiffness, gait_pinch=WEIGHT_GAIT_PINCH, gait_gain=WEIGHT_GAIT_GAIN),
            {"max_stiffness": max_stiffness, **WEIGHT_SUPERVISOR, **(supervisor or {})})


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
    """All runs; results are appended to ``out_dir/weight_runs.jsonl`` (a rerun skips the runs
    done with the same settings, :func:`settings_fingerprint`; the file keeps the others).

    ``workers`` > 1 runs that many processes. ``records``: a dict whose keys are
    (object, condition, seed) jobs; the EpisodeRecord of each such job run here is stored
    under its key (for the time plots)."""
    from tqdm import tqdm

    from drake_grasp.objects import get_object

    for name in objects:
        get_object(name)  # raises UnknownNameError listing the valid names
    for c in conditions:  # before any run (a worker process would only find it when that job's turn came)
        if c not in ADAPTATION_MODES:
            from drake_grasp.errors import UnknownNameError

            raise UnknownNameError("condition", c, ADAPTATION_MODES)
    jobs = [(o, c, s) for o in objects for c in conditions for s in seeds]
    log = RunLog(out_dir, "weight_runs.jsonl", WeightRun, lambda r: (r.object, r.condition, r.seed))
    named = set(inspect.signature(settings_fingerprint).parameters) - {"model"}  # every setting it names
    fingerprint = settings_fingerprint(model, **{k: v for k, v in kwargs.items() if k in named})
    done = log.done(lambda r: r.settings == fingerprint)  # a run made with other settings is made again
    keep = set(records or ())
    todo = [(job, job in keep, model, kwargs) for job in jobs if job not in done]
    results = dict(done)
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="weight runs", disable=not progress)

    def finish(r, rec):
        results[(r.object, r.condition, r.seed)] = r
        if rec is not None and records is not None:
            records[(r.object, r.condition, r.seed)] = rec
        log.append(r)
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
    """{object: {condition: (mean g, sample std g (ddof 1; 0 for one run), n)}} of the
    weight held, in grams (as Fig. 15)."""
    out: dict = {}
    for r in runs:
        out.setdefault(r.object, {}).setdefault(r.condition, []).append(1000 * r.weight_held_kg)
    return {o: {c: (float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else 0.0, len(v))
                for c, v in cs.items()} for o, cs in out.items()}


def report(runs: list[WeightRun]) -> str:
    """The results as Markdown: a Fig. 15 table (mean ± sample std, g; the ratios of the
    means), how the runs ended, and the issue's targets (force + gaiting >= 2x no
    adaptation on at least five of six objects and above force only on average; no run
    crashed or NaN) checked on these runs."""
    table = summarise(runs)
    by: dict = {}
    for r in runs:
        by.setdefault((r.object, r.condition), []).append(r)

    def cell(o, c):
        m, sd, n = table[o].get(c, (float("nan"), 0.0, 0))
        return f"{m:.0f} ± {sd:.0f} (n={n})"

    lines = ["| object | empty (g) | no adaptation (g) | force adaptation (g) | force + gaiting (g) | gait / none "
             "| gait / force | force / none | gaits per run | max K (N/m, gait) |", "|" + "---|" * 10]
    twice, objects = 0, list(table)
    for o in objects:
        mean = {c: table[o].get(c, (float("nan"),))[0] for c in ADAPTATION_MODES}
        g = by.get((o, "gait"), [])
        twice += bool(mean["gait"] >= 2 * mean["none"])
        empty = next(x.empty_mass_kg for x in runs if x.object == o)
        lines.append(f"| {o} | {1000 * empty:.0f} | {cell(o, 'none')} | "
                     f"{cell(o, 'force')} | {cell(o, 'gait')} | {mean['gait'] / mean['none']:.2f} | "
                     f"{mean['gait'] / mean['force']:.2f} | {mean['force'] / mean['none']:.2f} | "
                     f"{np.mean([x.gaits for x in g]) if g else float('nan'):.1f} | "
                     f"{np.mean([x.max_stiffness for x in g]) if g else float('nan'):.0f} |")
    means = {c: [table[o][c][0] for o in objects if c in table[o]] for c in ADAPTATION_MODES}
    avg = {c: float(np.mean(v)) if v else float("nan") for c, v in means.items()}
    lines += ["", f"mean over objects: none {avg['none']:.0f} g, force {avg['force']:.0f} g, "
              f"force + gaiting {avg['gait']:.0f} g"]
    for c in ADAPTATION_MODES:
        ends: dict = {}
        for r in runs:
            if r.condition == c:
                ends[r.reason] = ends.get(r.reason, 0) + 1
        lines.append(f"- {c}: " + ", ".join(f"{k} {v}" for k, v in sorted(ends.items())))
    finite = all(r.finite and np.isfinite(r.weight_held_kg) for r in runs)
    lines += ["", f"- force + gaiting >= 2x no adaptation on {twice} of {len(objects)} objects (target: 5 of 6): "
              f"{'met' if twice >= 5 else 'NOT MET'}",
              f"- force + gaiting above force only on average ({avg['gait']:.0f} vs {avg['force']:.0f} g): "
              f"{'met' if avg['gait'] > avg['force'] else 'NOT MET'}",
              f"- no run crashed or produced NaN ({len(runs)} runs): {'met' if finite else 'NOT MET'}"]
    paired = paired_difference(runs)
    if paired["n"] >= 2:
        verdict = ("gait above force" if paired["low"] > 0 else "gait below force" if paired["high"] < 0
                   else "not resolved: the interval contains 0")
        lines.append(f"- force + gaiting − force only, paired by seed (mean over objects): {paired['mean']:+.1f} g, "
                     f"95 % t-interval over {paired['n']} seeds {paired['low']:+.1f} … {paired['high']:+.1f} g "
                     f"({verdict}; one run moves by ±70–100 g with a 0.1 µm change of the object's placement, "
                     "docs/adaptation.md)")
    return "\n".join(lines) + "\n"


def paired_difference(runs: list[WeightRun], a: str = "gait", b: str = "force") -> dict:
    """The mean over objects of (weight held in ``a`` − in ``b``), g, per seed, for the
    seeds that have every object in both conditions; its mean and 95 % t-interval over
    those seeds (``n`` seeds; NaN bounds for fewer than 2). The closed loop is chaotic
    (docs/adaptation.md, "Session 8"), so a difference of means says little without this."""
    from scipy import stats

    held = {(r.object, r.condition, r.seed): 1000 * r.weight_held_kg for r in runs}
    objects = sorted({r.object for r in runs})
    seeds = sorted({r.seed for r in runs})
    per_seed = [float(np.mean([held[(o, a, s)] - held[(o, b, s)] for o in objects])) for s in seeds
                if all((o, a, s) in held and (o, b, s) in held for o in objects)]
    n = len(per_seed)
    if n < 2:
        mean = per_seed[0] if n else float("nan")
        return {"mean": mean, "low": float("nan"), "high": float("nan"), "n": n}
    d = np.asarray(per_seed)
    half = float(stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n))
    return {"mean": float(d.mean()), "low": float(d.mean() - half), "high": float(d.mean() + half), "n": n}


def gait_summary(runs: list[WeightRun]) -> dict:
    """Fig. 21's statistics over the runs that gaited, per object (``all`` for every
    object): gaits per run, and over all gaits / plans the median and mean of the gait
    duration (ms), log-likelihood improvement, plan time (wall and CPU, ms), rest-length
    error (m) and nodes explored. NaN where there is nothing to average."""
    groups: dict = {}
    for r in runs:
        if r.condition == "gait":
            groups.setdefault(r.object, []).append(r)
            groups.setdefault("all", []).append(r)

    def stats(values):
        v = np.asarray(values, float)
        if not len(v):
            return {"n": 0, "median": float("nan"), "mean": float("nan")}
        return {"n": int(len(v)), "median": round(float(np.median(v)), 4), "mean": round(float(np.mean(v)), 4)}

    return {o: {"runs": len(rs), "gaits_per_run": round(float(np.mean([r.gaits for r in rs])), 2),
                "gait_duration_ms": stats([d for r in rs for d in r.gait_durations_ms]),
                "likelihood_improvement": stats([d for r in rs for d in r.likelihood_improvement]),
                "plan_time_ms": stats([d for r in rs for d in r.plan_times_ms]),
                "plan_cpu_ms": stats([d for r in rs for d in r.plan_cpu_ms]),
                "rest_length_error_m": stats([d for r in rs for d in r.rest_length_error_m]),
                "nodes_explored": stats([d for r in rs for d in r.nodes_explored])}
            for o, rs in groups.items()}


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


def plot_time_series(record, path, title: str = "", threshold: float | None = None,
                     score_label: str = "log p(g | Θ)") -> Path:
    """Fig. 18: |K| with gaiting events (red) and the object's mass (green, top) and the
    stability score (bottom, with the threshold: Eq. 18's log-likelihood, or its ratio to
    Θ_u for such a model, see :func:`score_label`) from the start of impedance control; a
    dotted line marks the hold start, a dashed one the drop."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = record.t
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(6, 4))
    a.plot(t, np.linalg.norm(record.stiffness, axis=1), color="k")
    for e in record.switch_log:
        if e[2] == "gait" and e[1] != "gait":  # gait starts (not a switch of fingertip within one)
            a.axvline(e[0], color="r", lw=0.8)
    a.set_ylabel("|K| (N/m)")
    m = a.twinx()  # the filling, as the paper's x axis is time while the object fills
    m.plot(t, 1000 * np.asarray(record.mass), color="tab:green", lw=0.8)
    m.set_ylabel("mass (g)", color="tab:green")
    if np.isfinite(record.drop_time):
        a.axvline(record.drop_time, color="k", ls="--", lw=0.8)
    gripping = record.phase >= 2  # hold, adapt, gait, safe_hold
    ll = np.where((record.stability[:, 3] < 3) & gripping, record.stability[:, 0], np.nan)
    if np.any(np.isfinite(ll)):  # a drop sends the score to -1e3 or below: keep the scale of the hold
        lo = (threshold - 30.0) if threshold is not None else float(np.nanpercentile(ll, 2))
        ll = np.maximum(ll, lo)
        # The top: the hold's values, not the spike of the first samples on the table (at K0
        # exactly, where a mixture with a near-constant log K coordinate is very narrow).
        hi = float(np.nanpercentile(ll[t >= record.hold_start], 99)) if np.any(
            np.isfinite(ll[t >= record.hold_start])) else float(np.nanmax(ll))
        b.set_ylim(lo - 1.0, max(hi, threshold if threshold is not None else hi) + 5.0)
    b.plot(t, ll, color="b")
    if threshold is not None:
        b.axhline(threshold, color="gray", ls="--", lw=0.8)
    for ax in (a, b):
        ax.axvline(record.hold_start, color="gray", ls=":", lw=0.8)
    b.set_ylabel(score_label)
    b.set_xlabel("t (s)")
    a.set_title(title or "grasp stiffness, gaiting (red) and stability likelihood")
    return save_figure(fig, path)


def score_label(model) -> str:
    """The axis label of a model's stability score."""
    return "log p(g|Θ) − log p(g|Θ_u)" if getattr(model, "has_unstable", False) else "log p(g | Θ)"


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

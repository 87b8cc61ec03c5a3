"""The weight experiment of HFTS §VI-B.1 (Fig. 15) and its time plot (Fig. 18).

For each object, condition (``none``: no adaptation, ``force``: force adaptation only,
``gait``: force adaptation plus finger gaiting) and seed, the object is grasped with
the scripted fingertip grasp, lifted, and then filled: its mass grows by ``rate`` kg/s
(the paper pours in pepper beans) until the estimator has predicted an unstable grasp
for more than 2 s, the object is lost (slip > 20 mm or contact lost), or ``max_time``
s have passed. The *weight held* is the object's mass (kg) at that moment.

The controller (gains, bounds, gaiting rules and planner options) is the same in all three
conditions: :data:`WEIGHT_CONTROLLER`, ``weight.yaml`` beside this module, loaded by
:func:`weight_controller` into a typed
:class:`~drake_grasp.adaptation.controller_config.ControllerConfig`.

A seed moves the object by up to ±5 mm and ±0.1 rad on the table (so the grasp lands
differently) and seeds the tactile noise (0.01 N); conditions with the same seed see the
same placement.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from drake_grasp.adaptation.controller_config import ControllerConfig, load_controller_config
from drake_grasp.adaptation.stability_model import StabilityModel
from drake_grasp.adaptation.supervisor_config import ADAPTATION_MODES, SupervisorConfig
from drake_grasp.adaptation.tactile import TactileNoise
from drake_grasp.errors import TaskFailedError, UnknownNameError

__all__ = ["UNSTABLE_STOP", "WEIGHT_CONTROLLER", "WeightRun", "check_runs", "episode_arrays", "episode_from_arrays",
           "gait_summary", "paired_difference", "report", "run_weight_experiment", "runs_of", "seeded_scenario",
           "settings_fingerprint", "summarise", "weight_controller", "weight_item", "weight_items", "weight_run"]

WEIGHT_CONTROLLER = Path(__file__).with_name("weight.yaml")
UNSTABLE_STOP = 2.0  # s: a run ends once the estimator has predicted "unstable" this long (HFTS §VI-B.1)


def weight_controller(path=None) -> ControllerConfig:
    """The weight experiment's controller: ``path`` (a ControllerConfig YAML file; default
    :data:`WEIGHT_CONTROLLER`), validated."""
    return load_controller_config(WEIGHT_CONTROLLER if path is None else path)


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
    settings: str = ""  # settings_fingerprint of the run ("": made before runs had one)

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def _plain(value):
    return list(value) if isinstance(value, (tuple, list, np.ndarray)) else value


def controller_settings(controller: ControllerConfig) -> dict:
    """What a run's fingerprint names of ``controller``: the impedance constants, K's bound
    with the supervisor fields that differ from their defaults, and the gait planner's options
    that differ from theirs (absent when none do)."""
    default = SupervisorConfig()
    supervisor = {f.name: _plain(getattr(controller.supervisor, f.name)) for f in dataclasses.fields(SupervisorConfig)
                  if _plain(getattr(controller.supervisor, f.name)) != _plain(getattr(default, f.name))}
    named = {"impedance": dataclasses.asdict(controller.impedance),
             "supervisor": {"max_stiffness": controller.impedance.max_stiffness, **supervisor}}
    search = controller.gait_search.changed()
    if search:
        named["gait_search"] = search
    return named


def settings_fingerprint(model: StabilityModel, *, rate: float = 0.1, max_time: float = 15.0, friction: float = 1.0,
                         controller: ControllerConfig | None = None) -> str:
    """12 hex digits naming everything a weight run's result depends on besides the code
    of the simulation itself: the controller (default :func:`weight_controller`;
    :func:`controller_settings`), the protocol's rate, time and friction, and the stability
    model's numbers. A rerun into a folder skips only runs with the same fingerprint (a run
    made with other settings is made again, and the report uses the new one)."""
    import hashlib
    import json

    named = {**controller_settings(controller or weight_controller()), "rate": rate, "max_time": max_time,
             "friction": friction}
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
               max_time: float = 15.0, friction: float = 1.0, record=None,
               controller: ControllerConfig | None = None) -> WeightRun:
    """One run of the weight experiment (module docstring); ``record`` receives the EpisodeRecord.
    ``controller``: the controller and planner options (default :func:`weight_controller`)."""
    from drake_grasp.experiments.episode import run_episode
    from drake_grasp.adaptation.gaiting import gaiting_planner_for
    from drake_grasp.experiments.shake import gait_statistics
    from drake_grasp.objects import get_object

    if condition not in ADAPTATION_MODES:
        raise UnknownNameError("condition", condition, ADAPTATION_MODES)
    m0 = get_object(name).mass
    planners = []
    controller = controller or weight_controller()

    def factory(station):
        planners.append(gaiting_planner_for(station, config=controller.gait_search))
        return planners[-1]

    samples: dict = {"t": [], "tips": [], "gait_target": []}

    def sample(t, root, ad):  # for the gaiting statistics
        samples["t"].append(t)
        samples["tips"].append(ad.impedance.GetOutputPort("fingertip_positions").Eval(
            ad.impedance.GetMyContextFromRoot(root)).reshape(3, 3).copy())
        samples["gait_target"].append(ad.supervisor.GetOutputPort("gait_goal").Eval(
            ad.supervisor.GetMyContextFromRoot(root)).copy())

    rec = run_episode(seeded_scenario(name, seed, friction), duration=max_time, model=model, adaptation=condition,
                      mass_schedule=lambda t: m0 + rate * max(t, 0.0),
                      tactile_noise=TactileNoise(noise=0.01, seed=seed),
                      planner_factory=factory if condition == "gait" else None, unstable_stop=UNSTABLE_STOP,
                      controller=controller, on_sample=sample)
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
                                                   controller=controller), **stats)


TIMING_FIELDS = ("wall_time_s", "plan_times_ms", "plan_cpu_ms")  # vary from run to run: the batch's timing file


def controller_text(controller: ControllerConfig | None) -> str:
    """``controller`` (default :func:`weight_controller`) as ControllerConfig YAML: how a batch item carries it."""
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(controller or weight_controller())


def controller_from_text(text: str) -> ControllerConfig:
    from pydrake.common.yaml import yaml_load_typed

    return yaml_load_typed(schema=ControllerConfig, data=text, defaults=ControllerConfig()).validate()


def episode_arrays(rec) -> dict:
    """An EpisodeRecord as arrays (the switch log as JSON text): what a batch item keeps for the plots."""
    import json

    out = {f.name: np.asarray(getattr(rec, f.name)) for f in dataclasses.fields(rec) if f.name != "switch_log"}
    out["switch_log"] = np.asarray(json.dumps([list(e) for e in rec.switch_log], default=str))
    return out


def episode_from_arrays(arrays: dict):
    """The EpisodeRecord :func:`episode_arrays` wrote."""
    import json

    from drake_grasp.pipeline.hold_record import EpisodeRecord

    scalars = {"hold_start": float, "drop_time": float, "stop_time": float, "wall_time_s": float, "finite": bool}
    fields = {f.name: (scalars[f.name](arrays[f.name]) if f.name in scalars else arrays[f.name])
              for f in dataclasses.fields(EpisodeRecord) if f.name != "switch_log"}
    return EpisodeRecord(switch_log=[tuple(e) for e in json.loads(str(arrays["switch_log"]))], **fields)


def weight_item(config: dict, seed: int, keep: bool):
    """The batch job ``weight``: one :func:`weight_run` from a plain config (``object``,
    ``condition``, ``rate``, ``max_time``, ``friction``, ``controller`` YAML text, ``model`` path
    or None, ``settings``); its EpisodeRecord's arrays if ``keep``."""
    from drake_grasp.batch import Outcome

    model = StabilityModel.load(config["model"])
    records: list = []
    run = weight_run(config["object"], config["condition"], seed, model=model, rate=config["rate"],
                     max_time=config["max_time"], friction=config["friction"],
                     controller=controller_from_text(config["controller"]), record=records.append if keep else None)
    result = run.to_json()
    if result["settings"] != config["settings"]:
        raise RuntimeError(f"run settings {result['settings']} differ from the item's {config['settings']}")
    timing = {k: result.pop(k) for k in TIMING_FIELDS}
    return Outcome(result=result, timing=timing, arrays=episode_arrays(records[0]) if records else None)


def runs_of(report, cls=WeightRun, timing_fields=TIMING_FIELDS) -> list:
    """The runs of a finished batch (:class:`~drake_grasp.batch.BatchReport`) as ``cls``, with
    their timing fields read back from the timing file; a failed item raises TaskFailedError."""
    failures = report.failures()
    if failures:
        which = "; ".join(f"{r['config'].get('object')} {r['config'].get('condition')} seed {r['seed']}: {r['error']}"
                          for r in failures[:5])
        raise TaskFailedError(f"{len(failures)} of {len(report.records)} runs failed ({which})")
    timings = report.store.timings()
    return [cls(**r["result"], **{k: timings.get(r["key"], {}).get(k, []) for k in timing_fields})
            for r in report.records]


def weight_items(objects, conditions, seeds, *, model=None, rate: float = 0.1, max_time: float = 15.0,
                 friction: float = 1.0, controller: ControllerConfig | None = None, keep=()) -> list:
    """The batch items of a weight experiment (object-major, then condition, then seed); ``keep``:
    the (object, condition, seed) jobs whose EpisodeRecord is kept."""
    from drake_grasp.batch import Item
    from drake_grasp.objects import get_object

    for name in objects:
        get_object(name)  # raises UnknownNameError listing the valid names
    for c in conditions:  # before any run (a worker would only find it when that item's turn came)
        if c not in ADAPTATION_MODES:
            raise UnknownNameError("condition", c, ADAPTATION_MODES)
    controller = controller or weight_controller()
    settings = settings_fingerprint(StabilityModel.load(model), rate=rate, max_time=max_time, friction=friction,
                                    controller=controller)
    base = {"rate": float(rate), "max_time": float(max_time), "friction": float(friction),
            "controller": controller_text(controller), "model": None if model is None else str(Path(model).resolve()),
            "settings": settings}
    keep = set(keep)
    return [Item("weight", {"object": o, "condition": c, **base}, int(s), keep=(o, c, s) in keep)
            for o in objects for c in conditions for s in seeds]


def run_weight_experiment(objects, *, conditions=ADAPTATION_MODES, seeds=range(5), model=None, out_dir=None,
                          progress: bool = True, batch=None, records: dict | None = None, rate: float = 0.1,
                          max_time: float = 15.0, friction: float = 1.0,
                          controller: ControllerConfig | None = None) -> list[WeightRun]:
    """All runs, on the batch layer (:mod:`drake_grasp.batch`): one record per run in
    ``weight.jsonl`` of the results folder (``batch.results``, default ``out_dir``); a rerun
    skips the runs made with the same code, settings and seed.

    ``model``: the stability model file (None: the shipped one). ``batch``: a
    :class:`~drake_grasp.batch.BatchOptions` (default serial). ``records``: a dict whose keys
    are (object, condition, seed) jobs; their EpisodeRecords are kept in the results folder and
    stored under their keys (for the time plots; a resumed run reads them back instead of
    simulating again). ``rate``, ``max_time``, ``friction`` and ``controller`` (default
    :func:`weight_controller`) are :func:`weight_run`'s."""
    from drake_grasp.batch import BatchOptions, run_batch

    items = weight_items(objects, conditions, seeds, model=model, rate=rate, max_time=max_time, friction=friction,
                         controller=controller, keep=records or ())
    options = dataclasses.replace(batch or BatchOptions(), results=(batch.results if batch and batch.results
                                                                    else out_dir))
    report = run_batch(items, options=options, progress=progress, desc="weight runs")
    runs = runs_of(report)
    if records is not None:
        for item, record in zip(items, report.records):
            if item.keep:
                arrays = report.store.arrays(item, record["key"])
                records[(item.config["object"], item.config["condition"], item.seed)] = (
                    None if arrays is None else episode_from_arrays(arrays))
    return runs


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
    (docs/adaptation.md), so a difference of means says little without this."""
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


def check_runs(runs: list[WeightRun]) -> None:
    """Raises if a run crashed or produced NaN."""
    bad = [r for r in runs if not r.finite or not np.isfinite(r.weight_held_kg)]
    if bad:
        which = [(r.object, r.condition, r.seed) for r in bad]
        raise TaskFailedError(f"{len(bad)} runs crashed or produced NaN: {which}")

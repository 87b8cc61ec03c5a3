"""Training data for the stability model Θ (HFTS §IV, Eq. 18): randomised simulated
grasps (episodes), cached one file each, and their labelled samples. Training is
:mod:`~drake_grasp.experiments.stability_training`.

**Episodes** (:func:`collect`). Episode ``i`` of seed ``s`` draws its parameters from
``numpy.random.default_rng([s, i])`` by a *design* (:func:`episode_parameters`, one of
``DESIGNS``, default ``DESIGN``): designs 2 and 3 hold a scripted fingertip grasp at a
fixed stiffness K while the object fills, without adaptation; design 4 is a
weight-experiment run (force adaptation, sometimes gaiting) with a fixed model in the
loop; design 5 is a pipeline run (reach, enclose, grip, lift) filled in the air. Each
design's draw is spelled out in its function's docstring. The load is in place before
the first labelled sample, so the state at a sample carries most of what decides the
outcome. Episodes are cached one file each (``episodes/ep_00012.npz``), so an
interrupted run resumes where it stopped; a folder holds one seed, hold time and design.

**The K recorded is the K applied.** The impedance controller clips every component of
K at ``ImpedanceParams.max_stiffness``; an episode stores
``ImpedanceParams.applied_stiffness`` of the supervisor's command (the raw command as
``K_commanded``). Design-2 episodes recorded the command (bound 600 N/m, K up to
800 N/m) and are clipped back when read (:func:`labelled_samples`).

**Labels.** Every hold sample g = (K, L, S) taken ``SETTLE`` s after the hold began is
*unstable* if the object is lost within ``HORIZON`` = 2 s after it, *stable* if it is
still held 2 s later; samples of the last 2 s of a run that never dropped are unlabelled
(censored), samples after a loss are dropped, and so are the samples before a push in
a run that was lost after the push (the push had not begun: nothing in g can foretell
it, so those labels would be noise).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from drake_grasp.errors import DrakeGraspError, InvalidInputError, TaskFailedError

__all__ = ["DESIGN", "HOLD_TIME", "HORIZON", "LAGS", "SAMPLE_PERIOD", "TRAINING_OBJECTS", "collect",
           "episode_item", "episode_parameters", "labelled_samples"]

TRAINING_OBJECTS = ("bottle1", "bottle2", "rivella", "milk", "spray", "jug", "box", "cylinder")
DESIGN = 3  # the default design of new episodes; a cache folder holds one design
DESIGNS = (2, 3, 4, 5)
HOLD_TIME = 6.0  # s
HORIZON = 2.0  # s: "a drop within 2 s"
SETTLE = 0.5  # s after the hold began
SAMPLE_PERIOD = 0.05  # s
MAX_ADDED_MASS = 0.4  # kg (design 2; design 3 scales it with K, see episode_parameters)
MAX_MASS_RATE = 0.04  # kg/s (design 2; design 3 scales it with K)
TACTILE_NOISE = 0.01  # N per electrode, as in the weight experiment
STIFFNESS_RANGE = {2: (150.0, 800.0), 3: (300.0, 1200.0)}  # N/m, K_x log-uniform (design 3 complements design 2)
TRAINING_MAX_STIFFNESS = 1200.0  # N/m, ImpedanceParams.max_stiffness during design-3 runs (>= every K drawn)
DESIGN2_MAX_STIFFNESS = 600.0  # N/m, the controller bound design-2 episodes ran with
LOAD_EXPONENT = 0.6  # design 3: load bounds x (K_x / 240 N/m)^0.6 (a firmer grasp carries more)
DESIGN4_MODEL = "stability_model_v5.npz"  # the estimator in the loop (experiments/data), fixed for reproducibility
DESIGN4_HOLD_TIME = 8.0  # s
DESIGN4_GAIT_SHARE = 0.3  # of the episodes run with force adaptation plus gaiting (the rest force only)
DESIGN5_OBJECTS = ("bottle1", "bottle2", "rivella", "milk", "spray", "jug")  # the pipeline's targets
DESIGN5_MODEL = "stability_model_v7.npz"  # the estimator in the loop, fixed as design 4's
DESIGN5_HOLD_TIME = 6.0  # s in the air
DESIGN5_HFTS_SHARE = 0.3  # of the episodes grasped with an HFTS grasp (the rest: the scripted fingertip grasp)


def episode_parameters(seed: int, index: int, design: int = DESIGN) -> dict:
    """The random draw of one training grasp (JSON-serialisable) of ``design`` (``DESIGNS``).

    Designs 2 and 3 (the scripted grasp at fixed K, :func:`~drake_grasp.experiments.episode.run_episode`,
    for ``HOLD_TIME`` s of hold or until the object is lost): an object from
    ``TRAINING_OBJECTS``, friction μ ~ U(0.7, 1.0), K = K_x (1, r_y/6, r_z/6) with K_x
    log-uniform in ``STIFFNESS_RANGE`` and r ~ U(0.7, 1.3), an added mass of
    U(0, ``MAX_ADDED_MASS`` · f) kg before the lift and a filling of
    U(0, ``MAX_MASS_RATE`` · f) kg/s during the hold (f = 1 in design 2,
    (K_x / 240 N/m)^``LOAD_EXPONENT`` in design 3: a firmer grasp carries more, so it still
    drops now and then), tactile noise ``TACTILE_NOISE``, and with probability 0.3 a
    horizontal push of U(0.2, 0.8) N for 0.3 s, U(0.5, 3) s into the hold. Design 3 runs
    with the controller's bound raised to ``TRAINING_MAX_STIFFNESS``.
    """
    if design not in DESIGNS:
        raise InvalidInputError(f"training design must be one of {DESIGNS}, got {design}")
    rng = np.random.default_rng([seed, index])
    if design == 4:
        return _design4_parameters(rng)
    if design == 5:
        return _design5_parameters(rng)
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


def _design4_parameters(rng) -> dict:
    """Design 4, the states the estimator meets in use: a weight-experiment run (force
    adaptation escalating K to a bound, with gaiting in ``DESIGN4_GAIT_SHARE`` of them) with
    the ``DESIGN4_MODEL`` estimator in the loop and no stop rule, for ``DESIGN4_HOLD_TIME`` s:
    K0 the package default (half of the episodes) or K_x log-uniform 150–500 N/m, the bound
    U(600, 1200) N/m, the escalation rate log-uniform 600–3000 N/m/s after U(0.05, 0.3) s,
    an added mass U(0, 0.4) kg, a filling of U(0.04, 0.16) kg/s, the object moved by ±5 mm
    and ±0.1 rad on the table, no push."""
    from drake_grasp.adaptation.supervisor import DEFAULT_STIFFNESS

    if rng.random() < 0.5:
        k0 = [float(k) for k in DEFAULT_STIFFNESS]  # the weight experiment's and the pipeline's K0
    else:
        kx = float(np.exp(rng.uniform(np.log(150.0), np.log(500.0))))
        ratio = rng.uniform(0.7, 1.3, 2)
        k0 = [kx, kx * ratio[0] / 6, kx * ratio[1] / 6]
    return {
        "design": 4,
        "object": str(rng.choice(TRAINING_OBJECTS)),
        "friction": float(rng.uniform(0.7, 1.0)),
        "stiffness": k0,
        "max_stiffness": float(rng.uniform(600.0, 1200.0)),  # force adaptation's bound (supervisor and controller)
        "stiffness_rate": float(np.exp(rng.uniform(np.log(600.0), np.log(3000.0)))),  # N/m/s
        "escalate_after": float(rng.uniform(0.05, 0.3)),  # s
        "adaptation": "gait" if rng.random() < DESIGN4_GAIT_SHARE else "force",
        "added_mass": float(rng.uniform(0.0, 0.4)),  # kg before the lift
        "mass_rate": float(rng.uniform(0.04, 0.16)),  # kg/s during the hold (weight experiment: 0.1)
        "offset": [float(v) for v in rng.uniform(-0.005, 0.005, 2)],  # m, object placement (as the weight experiment)
        "yaw": float(rng.uniform(-0.1, 0.1)),  # rad
        "push": None,
        "tactile_noise": TACTILE_NOISE,
        "model": DESIGN4_MODEL,
    }


# Design 4's gaiting rule and gait spring, fixed as they were when the design-4 cache was
# made, so that it stays reproducible whatever the weight experiment's own rule becomes.
DESIGN4_GAIT_RULE = {"gait_friction": 0.5, "gait_proactive": float("inf"), "gait_reactive": True, "gait_lift": 0.0}
DESIGN4_GAIT_GAIN = 2000.0


def design4_controller(p: dict):
    """The ControllerConfig of a design-4 episode with parameters ``p``: the weight experiment's
    controller with the gaiting rule and gait spring as when the cache was made (not
    the experiment's current ones), so the cached episodes stay reproducible (the planner: defaults)."""
    from drake_grasp.adaptation.controller_config import ControllerConfig
    from drake_grasp.adaptation.gait_search_config import GaitSearchConfig
    from drake_grasp.experiments.weight import weight_controller

    c = weight_controller()
    return ControllerConfig(
        impedance=dataclasses.replace(c.impedance, max_stiffness=p["max_stiffness"], gait_pinch=False,
                                      gait_gain=DESIGN4_GAIT_GAIN),
        supervisor=dataclasses.replace(c.supervisor, stiffness_rate=p["stiffness_rate"],
                                       escalate_after=p["escalate_after"], **DESIGN4_GAIT_RULE),
        gait_search=GaitSearchConfig())


def _design5_parameters(rng) -> dict:
    """Design 5, the pipeline's own grasps: one :func:`~drake_grasp.pipeline.run_pipeline` run
    in the default scene with the target one of ``DESIGN5_OBJECTS`` (views and IK seeded per
    episode), the scripted fingertip grasp or (``DESIGN5_HFTS_SHARE``) an HFTS grasp, force
    adaptation (``DESIGN4_GAIT_SHARE``: force plus gaiting) with the ``DESIGN5_MODEL``
    estimator and the package's bound (600 N/m), an added mass U(0, 0.3) kg from the start
    and a filling of U(0.02, 0.12) kg/s from the hold in the air on, for
    ``DESIGN5_HOLD_TIME`` s. A draw the pipeline cannot plan leaves an episode without
    samples; the table friction is the scene's."""
    return {
        "design": 5,
        "object": str(rng.choice(DESIGN5_OBJECTS)),
        "grasp": "hfts" if rng.random() < DESIGN5_HFTS_SHARE else "fingertip",
        "pipeline_seed": int(rng.integers(0, 1000)),  # views and IK restarts
        "adaptation": "gait" if rng.random() < DESIGN4_GAIT_SHARE else "force",
        "added_mass": float(rng.uniform(0.0, 0.3)),  # kg, in the object from the start
        "mass_rate": float(rng.uniform(0.02, 0.12)),  # kg/s once the hold in the air begins
        "push": None,
        "tactile_noise": TACTILE_NOISE,
        "max_stiffness": 600.0,  # the pipeline's bound (package defaults)
        "model": DESIGN5_MODEL,
    }


def _run_pipeline_episode(p: dict, hold_time: float):
    """One design-5 episode: the EpisodeRecord of a pipeline run (see :func:`_design5_parameters`)."""
    from drake_grasp.objects import get_object
    from drake_grasp.pipeline import load_pipeline_scenario, run_pipeline

    sc = load_pipeline_scenario(None, object_name=p["object"])
    sc.grasp, sc.adaptation, sc.tactile_noise = p["grasp"], p["adaptation"], p["tactile_noise"]
    sc.stability_model_path = str(Path(__file__).parent / "data" / p["model"])
    sc.timing.hold = hold_time
    sc.drop_height = 0.05  # keep simulating a slipping object: the record's slip rule decides the loss
    m0 = get_object(p["object"]).mass
    records = []
    try:
        run_pipeline(sc.validate(), seed=p["pipeline_seed"], record=records.append, record_period=SAMPLE_PERIOD,
                     mass_schedule=lambda h: m0 + p["added_mass"] + p["mass_rate"] * max(h, 0.0))
    except DrakeGraspError:  # e.g. no reachable HFTS grasp for this draw: an episode without samples
        from drake_grasp.pipeline.hold_record import EpisodeRecord

        empty = np.zeros((0, 3))
        return EpisodeRecord(t=np.zeros(0), stiffness=empty, rest_length=empty, tactile=np.zeros((0, 57)),
                             tactile_valid=empty, phase=np.zeros(0), stability=np.zeros((0, 4)), mass=np.zeros(0),
                             displacement=np.zeros(0), contacts=np.zeros(0), hold_start=float("inf"),
                             drop_time=float("nan"), stop_time=float("nan"), switch_log=[], wall_time_s=0.0,
                             finite=False)
    return records[0]


def episode_item(config: dict, seed: int, keep: bool):
    """The batch job ``stability-episode``: episode ``config["index"]`` of ``seed`` (with
    ``hold_time`` and ``design``); its cache file's arrays (always: the file is the episode)."""
    from drake_grasp.batch import Outcome

    p, rec, impedance = _simulate(int(config["index"]), seed, float(config["hold_time"]), int(config["design"]))
    return Outcome(result={"index": int(config["index"]), "dropped": bool(rec.dropped), "finite": bool(rec.finite),
                           "samples": int(len(rec.t))},
                   timing={"simulated_wall_s": round(float(rec.wall_time_s), 3)}, arrays=_episode_arrays(p, rec, impedance))


def _simulate(index: int, seed: int, hold_time: float, design: int):
    """(parameters, EpisodeRecord, the impedance parameters it ran with) of one episode."""
    import logging

    from drake_grasp.adaptation.controller_config import ControllerConfig
    from drake_grasp.experiments.episode import run_episode
    from drake_grasp.adaptation.impedance import ImpedanceParams
    from drake_grasp.adaptation.tactile import TactileNoise
    from drake_grasp.objects import get_object
    from drake_grasp.station import Scenario
    from drake_grasp.station.scenario import apply_overrides

    logging.getLogger("drake").setLevel(logging.WARNING)
    p = episode_parameters(seed, index, design)
    impedance = ImpedanceParams(max_stiffness=p.get("max_stiffness", DESIGN2_MAX_STIFFNESS))
    if design == 5:
        return p, _run_pipeline_episode(p, hold_time), impedance
    overrides = {"object.name": p["object"], "plant.friction": p["friction"]}
    extra: dict = {}
    if design == 4:
        from drake_grasp.adaptation.gaiting import gaiting_planner_for
        from drake_grasp.adaptation.stability_model import StabilityModel

        base = Scenario()
        overrides["object.position"] = list(np.asarray(base.object.position) + np.r_[p["offset"], 0.0])
        overrides["object.yaw"] = p["yaw"]
        controller = design4_controller(p)
        impedance = controller.impedance
        extra = {"model": StabilityModel.load(Path(__file__).parent / "data" / p["model"]),
                 "adaptation": p["adaptation"], "controller": controller,
                 "planner_factory": gaiting_planner_for if p["adaptation"] == "gait" else None}
    scenario = apply_overrides(Scenario(), overrides)
    m0 = get_object(p["object"]).mass

    def mass(t):
        return m0 + p["added_mass"] + p["mass_rate"] * max(t, 0.0)

    push = None if p["push"] is None else (p["push"][0], p["push"][1], np.array(p["push"][2]))
    noise = TactileNoise(noise=p.get("tactile_noise", 0.0), seed=int(seed) * 1_000_003 + int(index))
    rec = run_episode(scenario, duration=hold_time, stiffness=p["stiffness"], mass_schedule=mass, push=push,
                      record_period=SAMPLE_PERIOD, tactile_noise=noise,
                      **{"controller": ControllerConfig(impedance=impedance), **extra})
    return p, rec, impedance


def _episode_arrays(p: dict, rec, impedance) -> dict:
    """An episode's cache file (``ep_00012.npz``) as arrays; the batch writes it atomically."""
    # K: what the controller applied (the supervisor's command, clipped by the controller's bound).
    arrays = dict(t=rec.t, K=impedance.applied_stiffness(rec.stiffness), K_commanded=rec.stiffness,
                  L=rec.rest_length, S=rec.tactile, mass=rec.mass, hold_start=rec.hold_start, drop_time=rec.drop_time,
                  finite=rec.finite, displacement=rec.displacement, contacts=rec.contacts, params=json.dumps(p),
                  stability=rec.stability, phase=rec.phase)
    return {k: np.asarray(v) for k, v in arrays.items()}


def collect(out_dir, *, grasps: int, seed: int = 0, batch=None, workers: int = 1, progress: bool = True,
            hold_time: float | None = None, design: int = DESIGN) -> Path:
    """Simulates the missing episodes ``0..grasps-1`` into ``out_dir/episodes``, on the batch
    layer (``batch``: a :class:`~drake_grasp.batch.BatchOptions`, default serial, or ``workers``
    > 1 processes; its records go to ``batch.results``, default the episode folder).

    Returns the episode folder. Existing episode files are kept (resume); a folder holds
    one seed and one hold time.
    """
    from drake_grasp.batch import BatchOptions, Item, run_batch

    if grasps < 1:
        raise InvalidInputError(f"--grasps must be >= 1, got {grasps}")
    folder = Path(out_dir) / "episodes"
    folder.mkdir(parents=True, exist_ok=True)
    meta = folder / "seed.json"
    if design not in DESIGNS:
        raise InvalidInputError(f"training design must be one of {DESIGNS}, got {design}")
    if hold_time is None:
        hold_time = {4: DESIGN4_HOLD_TIME, 5: DESIGN5_HOLD_TIME}.get(design, HOLD_TIME)
    settings = {"seed": seed, "hold_time": hold_time, "design": design}
    if meta.exists():
        stored = json.loads(meta.read_text())
        # A cache written before "design" existed had hold_time 4 s, so the hold time tells them apart.
        if {k: stored.get(k, 2 if k == "design" else None) for k in settings} != settings:
            raise InvalidInputError(f"{folder} holds episodes of {stored}, not {settings}; "
                                    "use another --out or the same --seed")
    meta.write_text(json.dumps(settings))

    def episode_file(item, key):
        return folder / f"ep_{item.config['index']:05d}.npz"

    # The episode files are the cache (a folder made before the batch layer has no records): only the missing run.
    items = [Item("stability-episode", {"index": i, "hold_time": float(hold_time), "design": int(design)}, int(seed),
                  keep=True) for i in range(grasps)]
    todo = [it for it in items if not episode_file(it, None).exists()]
    options = batch or BatchOptions("process" if workers > 1 else "serial", workers)
    options = dataclasses.replace(options, results=options.results or folder)
    report = run_batch(todo, options=options, progress=progress, desc="grasps", arrays_path=episode_file,
                       job="stability-episode")
    failures = report.failures()
    if failures:
        raise TaskFailedError(f"{len(failures)} of {len(todo)} episodes failed, e.g. episode "
                              f"{failures[0]['config']['index']}: {failures[0]['error']} (records in "
                              f"{report.store.path}; --retry-failed runs them again)")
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
    episode (N,), time_to_loss (N, s; inf if never lost), object (N, name), design (N,:
    the episode's random design, 2 for caches written before designs were recorded), and
    the episode count.
    """
    folders = [folder] if isinstance(folder, (str, Path)) else list(folder)
    keys = ("K", "L", "S", "K_lag", "L_lag", "S_lag", "L0", "y", "episode", "time_to_loss", "object", "design")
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
        out["design"].append(np.full(len(idx), int(params.get("design", 2))))

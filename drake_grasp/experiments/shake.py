"""The shaking experiment of HFTS §VI-B.2 (Figs. 19–21).

The arm motion (shaking pose, stroke profile, arm trajectory with inverse-dynamics
feedforward) is :mod:`~drake_grasp.experiments.shake_motion`.

The object (with a ``payload`` added to its mass, the paper's 10–50 g of pepper beans) is
grasped and lifted as in the weight experiment (:mod:`~drake_grasp.experiments.weight`,
same seeds, conditions and tactile noise), brought to the shaking pose, held still for
``settle`` s, and then the arm shakes it along a straight line: ``horizontal`` along the
palm normal (the paper: "the shaking direction is fixed to be perpendicular to the
palm"; our palm normal is horizontal) or ``vertical`` (up, away from the table).

**Failure.** As in the weight experiment: the object is lost (its COM moves more than
``slip_distance`` = 20 mm relative to the palm since the hold began, or fewer than two
fingertips touch it for 0.2 s), or the estimator predicts an unstable grasp for more
than 2 s — counted from the start of the shake (the test), so a grasp the estimator
already calls unstable at rest fails 2 s into the first level. The run's **max
acceleration** is the highest level all of whose cycles ended before the failure (0 if
the grasp failed before finishing the first level, 8 if it survived the test);
``failed_at`` is the level running at the failure (the paper's Fig. 20 value, which it
sets to 8 for a grasp that survived). The simulation goes on until the object is lost
(the estimator's verdict does not stop it), so each run also reports the same numbers
by the drop criterion alone (``max_acceleration_held``, ``dropped_at``) and the fraction
of the still hold before the shake that the estimator called unstable
(``unstable_at_rest``, a check of the model's calibration).

**Gaiting statistics (Fig. 21)** from the supervisor's switch log and the samples: the
duration of each gait (entering ``gait`` to leaving it), the log-likelihood improvement
(mean over the 0.2 s after the gait minus the mean over the 0.2 s before), the planner's
time and nodes explored per plan, the rest-length error |L achieved − L planned| (m)
where L planned are the rest lengths with the gaiting fingertip at the plan's p̂ and the
others where they were at the gait's last sample, L achieved those measured at the first
sample after the gait, and the number of gaits.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from drake_grasp.adaptation.stability_model import ADAPT, GAIT, StabilityModel
from drake_grasp.adaptation.supervisor import ADAPTATION_MODES
from drake_grasp.experiments.shake_motion import (ACCELERATIONS, AXES, TURN, PalmPath, ShakeProfile,
                                                 shake_arm_trajectory, shake_direction, shake_path, turn_path)
from drake_grasp.errors import InvalidInputError, UnknownNameError

__all__ = ["ACCELERATIONS", "AXES", "PAYLOADS", "PalmPath", "ShakeProfile", "ShakeRun", "gait_statistics",
           "load_runs", "run_shake_experiment", "shake_arm_trajectory", "shake_direction", "shake_item", "shake_path",
           "shake_run", "turn_path"]

PAYLOADS = (0.01, 0.02, 0.03, 0.04, 0.05)  # kg


@dataclasses.dataclass
class ShakeRun:
    """One run; accelerations in m/s², masses in kg, times in the units named."""

    object: str
    condition: str
    axis: str
    payload_kg: float
    seed: int
    max_acceleration: float  # highest level completed (0: none)
    failed_at: float | None  # level running at the failure, None if survived
    reason: str  # "dropped", "predicted unstable > 2 s", "crashed" (non-finite state) or "survived"
    max_acceleration_held: float  # the same by the drop criterion alone (the estimator ignored)
    dropped_at: float | None  # level running when the object was lost, None if never
    unstable_at_rest: float  # fraction of the still hold before the shake predicted unstable
    commanded_acc: list  # levels (started) m/s²
    achieved_acc: list  # per started level: fitted palm amplitude × ω², m/s²
    sampled_peak_acc: list  # per started level: max |sampled palm acceleration · axis|, m/s²
    gaits: int
    switches: int
    finite: bool
    wall_time_s: float
    plan_times_ms: list
    nodes_explored: list
    gait_durations_ms: list
    likelihood_improvement: list
    rest_length_error_m: list
    arm: dict
    code: str = ""  # fingerprint of drake_grasp/adaptation/*.py when the run was made

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def code_fingerprint() -> str:
    """12 hex digits of the SHA-1 of the adaptation package's sources (runs made by
    different code are told apart in a results file)."""
    import hashlib

    h = hashlib.sha1()
    for f in sorted(Path(__file__).parent.glob("*.py")):
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()[:12]


_CODE = code_fingerprint()


def _unstable_stop(rec, t0: float, window: float) -> float:
    """The first sample time after ``t0`` at which the estimator has predicted "unstable"
    (adapt or gait) without a break for more than ``window`` s; inf if never."""
    since = None
    for t, decision in zip(rec.t, rec.stability[:, 3]):
        if t < t0:
            continue
        since = (since if since is not None else t) if decision in (ADAPT, GAIT) else None
        if since is not None and t - since > window:
            return float(t)
    return float("inf")


def _outcome(end: float, starts, levels):
    """(highest level whose cycles all ended by ``end`` (0: none), level running at ``end``
    or None if ``end`` is after the last)."""
    completed = starts[1:] <= end + 1e-9
    best = float(levels[completed].max()) if completed.any() else 0.0
    if completed.all():
        return best, None
    k = int(np.clip(np.searchsorted(starts, end, side="right") - 1, 0, len(levels) - 1))
    return best, float(levels[k])


def _fit_amplitude(t, x, w) -> float:
    """Amplitude (m) of the cos/sin component at w (rad/s) of x(t), with an offset."""
    B = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    c = np.linalg.lstsq(B, x, rcond=None)[0]
    return float(np.hypot(c[1], c[2]))


def gait_statistics(record, samples: dict) -> dict:
    """Fig. 21's per-gait statistics from an EpisodeRecord and the shake's own samples
    (``t``, ``tips`` (n, 3, 3) m in H, ``gait_target`` (n, 4): the supervisor's ``gait_goal``, the engaged
    fingertip and p̂, not the lifted path's anchor); see the module docstring."""
    from drake_grasp.adaptation.virtual_frame import rest_lengths

    log = record.switch_log
    t, ll = record.t, record.stability[:, 0]
    valid = record.stability[:, 3] < 3
    st, tips, target = samples["t"], samples["tips"], samples["gait_target"]
    out = {"gait_durations_ms": [], "likelihood_improvement": [], "rest_length_error_m": []}
    start = None
    for e in log:
        if e[2] == "gait" and e[1] != "gait":
            start = e[0]
        elif e[1] == "gait" and e[2] != "gait" and start is not None:
            end = e[0]
            out["gait_durations_ms"].append(round(1000 * (end - start), 1))
            before = valid & (t >= start - 0.2) & (t < start)
            after = valid & (t > end) & (t <= end + 0.2)
            if before.any() and after.any():
                out["likelihood_improvement"].append(round(float(ll[after].mean() - ll[before].mean()), 3))
            during = np.flatnonzero((st >= start) & (st <= end) & (target[:, 0] >= 0))
            later = np.flatnonzero(st > end)
            if len(during) and len(later):
                i, j = during[-1], later[0]
                planned = tips[i].copy()
                planned[int(target[i, 0])] = target[i, 1:]
                err = np.linalg.norm(rest_lengths(tips[j]) - rest_lengths(planned))
                out["rest_length_error_m"].append(round(float(err), 5))
            start = None
    return out


def shake_run(name: str, condition: str, seed: int, *, axis: str = "horizontal", payload: float = 0.02,
              model: StabilityModel, profile: ShakeProfile | None = None, settle: float = 1.0,
              turn: float | None = None, turn_time: float = 2.0, feedforward: bool = True,
              friction: float = 1.0, slip_distance: float = 0.02, record_period: float = 0.02,
              unstable_time: float = 2.0, station=None, kinematics=None, on_start=None, record=None,
              trace: dict | None = None) -> ShakeRun:
    """One run of the shaking experiment (module docstring).

    Args:
        name, condition, seed: object, ``none``/``force``/``gait``, seed (placement and
            tactile noise, as the weight experiment).
        axis: ``horizontal`` (palm normal) or ``vertical``.
        payload: kg added to the object's mass from the lift on.
        model: the stability model (its 2 s "unstable" criterion ends a run).
        profile: the levels (default 2–8 m/s², 2 cycles, 10 cm stroke).
        turn, turn_time: after the lift the palm turns by ``turn`` rad about the vertical
            (min-jerk, ``turn_time`` s) to the shaking pose (module docstring); 0: none;
            default :data:`TURN` for ``horizontal``, 0 for ``vertical``.
        settle: still hold at the shaking pose before the shake, s.
        feedforward: add the arm's inverse dynamics to its command (module docstring).
        record_period: sample period, s (the achieved acceleration is fitted on it).
        unstable_time: the "predicted unstable for more than" window, s (counted from the
            start of the shake; the run itself goes on until the object is lost, so the
            drop-only result is reported too).
        station: a station built for this run's scenario (e.g. with Meshcat), or None.
        on_start, record: passed to run_episode / called with the EpisodeRecord.
        trace: a dict to fill with the palm samples: ``t`` (s), ``p`` (n, 3, m, W),
            ``direction`` (3), ``t0`` (the shake's start, s), ``profile``.
    """
    from drake_grasp.experiments.episode import run_episode
    from drake_grasp.experiments.weight import seeded_scenario
    from drake_grasp.adaptation.gaiting import gaiting_planner_for
    from drake_grasp.adaptation.tactile import TactileNoise
    from drake_grasp.objects import get_object

    turn = _checked_turn(condition, axis, payload, settle, turn, turn_time)
    profile = profile or ShakeProfile()
    m0 = get_object(name).mass
    scenario = seeded_scenario(name, seed, friction)
    planners, arm_info, shake = [], {}, {}

    def factory(st):
        planners.append(gaiting_planner_for(st))
        return planners[-1]

    plan_arm = _arm_planner(axis, turn, turn_time, settle, feedforward, profile, scenario, arm_info, shake)
    sampler = _PalmSampler()
    wall = time.perf_counter()
    hold = (turn_time if turn != 0 else 0.0) + settle + profile.duration + 0.1
    rec = run_episode(scenario, duration=hold, model=model, adaptation=condition,
                      mass_schedule=lambda t: m0 + payload, tactile_noise=TactileNoise(noise=0.01, seed=seed),
                      planner_factory=factory if condition == "gait" else None, unstable_stop=None,
                      slip_distance=slip_distance, record_period=record_period, station=station,
                      kinematics=kinematics, on_start=on_start, on_sample=sampler, arm_plan=plan_arm)
    wall = time.perf_counter() - wall
    if record is not None:
        record(rec)
    starts = shake["t0"] + profile.level_starts
    levels = np.asarray(profile.accelerations)
    stop_time = _unstable_stop(rec, shake["t0"], unstable_time)
    lost = rec.drop_time if rec.dropped else (rec.t[-1] if not rec.finite and len(rec.t) else np.inf)
    if rec.dropped and not rec.drop_time > stop_time:
        end, reason = rec.drop_time, "dropped"
    elif np.isfinite(stop_time):
        end, reason = stop_time, f"predicted unstable > {unstable_time:g} s"
    elif not rec.finite:
        end, reason = lost, "crashed"
    else:
        end, reason = np.inf, "survived"
    max_acc, failed_at = _outcome(end, starts, levels)
    held, dropped_at = _outcome(lost, starts, levels)
    rest = (rec.t >= shake["t0"] - settle) & (rec.t < shake["t0"])
    unstable_rest = float(np.mean(np.isin(rec.stability[rest, 3], (ADAPT, GAIT)))) if rest.any() else float("nan")
    samples = sampler.arrays()
    commanded, achieved, sampled = _achieved_levels(samples, shake["direction"], starts, levels, profile, lost)
    stats = gait_statistics(rec, samples)
    if trace is not None:
        trace.update(t=samples["t"], p=samples["p"], direction=shake["direction"], t0=shake["t0"], profile=profile)
    plans = planners[0].plans if planners else []
    return ShakeRun(object=name, condition=condition, axis=axis, payload_kg=float(payload), seed=int(seed),
                    max_acceleration=max_acc, failed_at=failed_at, reason=reason, max_acceleration_held=held,
                    dropped_at=dropped_at, unstable_at_rest=round(unstable_rest, 3), commanded_acc=commanded,
                    achieved_acc=achieved, sampled_peak_acc=sampled,
                    gaits=int(sum(1 for e in rec.switch_log if e[2] == "gait" and e[1] != "gait")),
                    switches=len(rec.switch_log), finite=bool(rec.finite), wall_time_s=round(wall, 2),
                    plan_times_ms=[round(1000 * p.plan_time, 3) for p in plans],
                    nodes_explored=[int(p.nodes_explored) for p in plans], **stats,
                    arm={k: v for k, v in arm_info.items()} | {"feedforward": bool(feedforward)}, code=_CODE)


def _checked_turn(condition, axis, payload, settle, turn, turn_time) -> float:
    """Checks :func:`shake_run`'s inputs; returns the palm turn (rad; default by axis)."""
    if condition not in ADAPTATION_MODES:
        raise UnknownNameError("condition", condition, ADAPTATION_MODES)
    if axis not in AXES:
        raise UnknownNameError("shake axis", axis, AXES)
    if not (np.isfinite(payload) and 0 <= payload <= 0.5):
        raise InvalidInputError(f"payload must be in [0, 0.5] kg, got {payload}")
    if not (np.isfinite(settle) and settle >= 0.05):
        raise InvalidInputError(f"settle must be >= 0.05 s, got {settle}")
    turn = (TURN if axis == "horizontal" else 0.0) if turn is None else float(turn)
    if not (np.isfinite(turn) and abs(turn) <= np.pi and np.isfinite(turn_time) and turn_time > 0):
        raise InvalidInputError(f"turn must be in [-pi, pi] rad and turn_time > 0 s, got {turn}, {turn_time}")
    return turn


def _arm_planner(axis, turn, turn_time, settle, feedforward, profile, scenario, arm_info: dict, shake: dict):
    """The episode's ``arm_plan``: the grasp's arm trajectory, then the turn, settle and shake;
    fills ``arm_info`` and ``shake`` (``t0``, ``direction``)."""
    from drake_grasp.adaptation.grasp import HAND_PRESHAPE

    def plan_arm(arm, timing, kin):
        q = arm.value(timing.hold_start).ravel()
        turning = turn_path(kin, q, HAND_PRESHAPE, turn) if turn != 0 else None
        if turning is not None:
            q = turning.q_knots[-1]
        direction = shake_direction(axis, kin.palm_pose(q, HAND_PRESHAPE))
        path = shake_path(kin, q, HAND_PRESHAPE, direction, profile.stroke)
        traj, t_shake, info = shake_arm_trajectory(
            arm, timing.hold_start, profile, path, kp=scenario.gains.arm_kp, kd=scenario.gains.arm_kd,
            turn=turning, turn_time=turn_time, settle=settle, feedforward=feedforward, t_end=timing.total)
        arm_info.update(info)
        shake.update(t0=t_shake, direction=direction)
        return traj
    return plan_arm


class _PalmSampler:
    """The episode's ``on_sample``: palm position and acceleration (W), fingertips and gait goal (H)."""

    def __init__(self):
        self.rows: dict = {"t": [], "p": [], "a": [], "tips": [], "gait_target": []}
        self._hand = None

    def __call__(self, t, root, ad):
        st = ad.station
        pc = st.plant_context(root)
        if self._hand is None:
            self._hand = st.plant.GetBodyByName("hand_root", st.robot.allegro)
        rows = self.rows
        rows["t"].append(t)
        rows["p"].append(self._hand.EvalPoseInWorld(pc).translation().copy())
        acc = st.plant.get_body_spatial_accelerations_output_port().Eval(pc)[int(self._hand.index())]
        rows["a"].append(acc.translational().copy())
        rows["tips"].append(ad.impedance.GetOutputPort("fingertip_positions").Eval(
            ad.impedance.GetMyContextFromRoot(root)).reshape(3, 3).copy())
        rows["gait_target"].append(ad.supervisor.GetOutputPort("gait_goal").Eval(
            ad.supervisor.GetMyContextFromRoot(root)).copy())

    def arrays(self) -> dict:
        r = self.rows
        return {"t": np.asarray(r["t"]), "p": np.asarray(r["p"]).reshape(-1, 3), "a": np.asarray(r["a"]).reshape(-1, 3),
                "tips": np.asarray(r["tips"]).reshape(-1, 3, 3), "gait_target": np.asarray(r["gait_target"]).reshape(-1, 4)}


def _achieved_levels(samples: dict, direction, starts, levels, profile, end: float):
    """(commanded, achieved, sampled peak) acceleration per level started before ``end``, m/s²:
    the fitted palm amplitude × ω² and the largest sampled palm acceleration along the axis."""
    t = samples["t"]
    x = (samples["p"] @ direction) if len(t) else np.zeros(0)
    a = (samples["a"] @ direction) if len(t) else np.zeros(0)
    commanded, achieved, sampled = [], [], []
    for k, (lo, hi) in enumerate(zip(starts[:-1], starts[1:])):
        inside = (t >= lo) & (t < min(hi, end))
        if inside.sum() < 6:
            break
        w = profile.omegas[k]
        commanded.append(float(levels[k]))
        achieved.append(round(_fit_amplitude(t[inside] - lo, x[inside], w) * w**2, 3))
        sampled.append(round(float(np.max(np.abs(a[inside]))), 3))
    return commanded, achieved, sampled


SHAKE_TIMING_FIELDS = ("wall_time_s", "plan_times_ms")  # vary from run to run: the batch's timing file
_RUN_OPTIONS = ("settle", "turn", "turn_time", "feedforward", "friction", "slip_distance", "record_period",
                "unstable_time")


def shake_item(config: dict, seed: int, keep: bool):
    """The batch job ``shake``: one :func:`shake_run` from a plain config (``object``,
    ``condition``, ``axis``, ``payload``, ``model`` path or None, ``profile`` (ShakeProfile's
    fields) and any of :func:`shake_run`'s numeric options); the EpisodeRecord's arrays if ``keep``."""
    from drake_grasp.batch import Outcome
    from drake_grasp.experiments.weight import episode_arrays

    records: list = []
    profile = ShakeProfile(**{k: tuple(v) if isinstance(v, list) else v for k, v in config["profile"].items()})
    run = shake_run(config["object"], config["condition"], seed, axis=config["axis"], payload=config["payload"],
                    model=StabilityModel.load(config["model"]), profile=profile,
                    record=records.append if keep else None, **{k: config[k] for k in _RUN_OPTIONS if k in config})
    result = run.to_json()
    timing = {k: result.pop(k) for k in SHAKE_TIMING_FIELDS}
    return Outcome(result=result, timing=timing, arrays=episode_arrays(records[0]) if records else None)


def load_runs(path) -> list[ShakeRun]:
    """The finished shake runs of a results file (``shake.jsonl``), with their timing."""
    from drake_grasp.batch import read_records

    path = Path(path)
    timings = read_records(path.with_suffix(".timing.jsonl"))
    return [ShakeRun(**r["result"], **{k: timings.get(r["key"], {}).get(k, []) for k in SHAKE_TIMING_FIELDS})
            for r in read_records(path).values() if r.get("status") == "ok"]


def run_shake_experiment(objects, *, conditions=ADAPTATION_MODES, seeds=range(5), axes=("horizontal",),
                         payloads=(0.02,), model=None, out_dir=None, progress: bool = True, batch=None,
                         profile: ShakeProfile | None = None, **options) -> list[ShakeRun]:
    """All runs, on the batch layer: one record per run in ``shake.jsonl`` of the results folder
    (``batch.results``, default ``out_dir``; a rerun skips the done ones). ``model``: the stability
    model file (None: the shipped one); ``options``: :func:`shake_run`'s numeric options."""
    from drake_grasp.batch import BatchOptions, Item, run_batch
    from drake_grasp.experiments.weight import runs_of
    from drake_grasp.objects import get_object

    for name in objects:
        get_object(name)  # raises UnknownNameError listing the valid names
    for c in conditions:
        if c not in ADAPTATION_MODES:
            raise UnknownNameError("condition", c, ADAPTATION_MODES)
    for axis in axes:
        if axis not in AXES:
            raise UnknownNameError("shake axis", axis, AXES)
    for p in payloads:
        if not (np.isfinite(p) and 0 <= p <= 0.5):
            raise InvalidInputError(f"payload must be in [0, 0.5] kg, got {p}")
    unknown = sorted(set(options) - set(_RUN_OPTIONS))
    if unknown:
        raise InvalidInputError(f"unknown shake options {unknown}; valid: {', '.join(_RUN_OPTIONS)}")
    StabilityModel.load(model)  # a missing file is an InvalidInputError now, not in every worker
    profile = profile or ShakeProfile()
    base = {"model": None if model is None else str(Path(model).resolve()),
            "profile": {"accelerations": list(profile.accelerations), "cycles": profile.cycles,
                        "amplitude": profile.amplitude}, **options}
    items = [Item("shake", {"object": o, "condition": c, "axis": ax, "payload": float(p), **base}, int(s))
             for o in objects for ax in axes for p in payloads for c in conditions for s in seeds]
    options_ = dataclasses.replace(batch or BatchOptions(), results=(batch.results if batch and batch.results
                                                                     else out_dir))
    report = run_batch(items, options=options_, progress=progress, desc="shake runs")
    return runs_of(report, ShakeRun, SHAKE_TIMING_FIELDS)

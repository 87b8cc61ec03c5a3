"""One pipeline run: build the diagram, simulate from the start to the end of the hold in
one Simulator, and report per phase (simulated time, wall and CPU time) and the outcome."""

from __future__ import annotations

import dataclasses as dc
import time
from pathlib import Path

import numpy as np

from drake_grasp.pipeline.builder import build_pipeline_diagram
from drake_grasp.pipeline.scenario import PipelineScenario
from drake_grasp.pipeline.sequencer import APPROACH, DONE, FAILED, PHASES


@dc.dataclass
class PipelineResult:
    """What happened in one run (SI units)."""

    object: str
    obstacles: list
    grasp: str  # fingertip or hfts
    grasp_record: dict  # what the grasp planner reported
    final_phase: str
    failure: str | None
    lifted_m: float
    held: bool
    obstacle_touched: bool
    min_clearance_obstacles_m: float
    palm_error_final_m: float  # measured palm point from its place at the lifted pose, at the end
    target_touched_in_reach: bool
    phase_log: list  # (t, from, to, reason)
    phases: dict  # phase -> {"sim_s", "wall_s", "cpu_s"}
    supervisor_log: list
    enclose_status: str
    enclose_message: str
    gaits: int
    classification: dict  # object -> last label (entropy)
    sim_time_s: float
    wall_time_s: float
    cpu_time_s: float
    build_time_s: float
    realtime_factor: float
    replay: str | None = None
    diagram_dot: str | None = None
    stability: dict = dc.field(default_factory=dict)  # the GMM estimator during the hold (stability_summary)

    @property
    def success(self) -> bool:
        return self.final_phase == "done" and self.held and not self.obstacle_touched

    def to_json(self) -> dict:
        return {**dc.asdict(self), "success": self.success}


def stability_summary(times, data, t_hold: float, threshold: float | None) -> dict:
    """The estimator's (score, m_d, nearest, decision) samples from the hold's start on: the
    score (:meth:`~drake_grasp.adaptation.stability_model.StabilityModel.score`: Eq. 18's log p, or
    its ratio to Θ_u for v7 on) at the first sample with data (None if none has), its min and
    median, the threshold, and the fraction of samples that were not "stable" (decision 1
    adapt or 2 gait; 3 no_data left out)."""
    if threshold is None or not np.isfinite(t_hold) or data.size == 0:
        return {}
    at = times >= t_hold - 1e-9
    if not np.any(at):
        return {}
    ll, md, decision = data[0, at], data[1, at], data[3, at]
    valid = (decision != 3) & np.isfinite(ll)
    first = int(np.argmax(valid)) if valid.any() else None  # the first sample with data
    return {"threshold": round(threshold, 3),
            "score_first": round(float(ll[first]), 3) if first is not None else None,
            "score_min": round(float(ll[valid].min()), 3) if valid.any() else None,
            "score_median": round(float(np.median(ll[valid])), 3) if valid.any() else None,
            "mahalanobis_first": round(float(md[first]), 3) if first is not None else None,
            "decision_first": int(decision[first]) if first is not None else None,
            "unstable_fraction": round(float(np.mean(decision[valid] > 0)), 3) if valid.any() else None,
            "samples": int(at.sum())}


def plant_hand(station):
    return station.plant.GetBodyByName("hand_root", station.robot.allegro)


def run_pipeline(scenario: PipelineScenario, *, seed: int = 0, replay: str | Path | None = None,
                 dot: str | Path | None = None, meshcat=None, record=None, record_period: float = 0.05,
                 mass_schedule=None, slip_distance: float = 0.02, contact_loss_time: float = 0.1) -> PipelineResult:
    """Runs the whole chain once.

    Args:
        scenario: the :class:`PipelineScenario`.
        seed: seed of the views and the IK restarts.
        replay: write a standalone Meshcat replay (HTML) here.
        dot: write the rendered diagram (Graphviz .dot, .svg where ``dot`` is installed) here.
        record: a callable that receives the run's
            :class:`~drake_grasp.pipeline.hold_record.EpisodeRecord`, sampled every
            ``record_period`` s from the start (K, L, S, decisions, mass, the object's
            displacement in the hand since the hold began, fingertips in contact), with
            ``hold_start`` the pipeline's and ``drop_time`` when the object was lost in the hold
            (displacement > ``slip_distance`` m, or fewer than two fingertips touching for
            ``contact_loss_time`` s; the rule of the adaptation episodes, so its samples can be
            labelled as theirs are).
        mass_schedule: a callable, time since the hold began (s; negative before) → object
            mass (kg), applied every ``record_period`` s; None keeps the object's mass.
    """
    from drake_grasp.station.replay import save_diagram, save_replay, start_meshcat

    if not (np.isfinite(record_period) and record_period > 0):
        from drake_grasp.errors import InvalidInputError

        raise InvalidInputError(f"record_period must be > 0 s, got {record_period}")
    build = time.perf_counter()
    if replay is not None and meshcat is None:
        meshcat = start_meshcat()
        p = np.asarray(scenario.scene.target.position, float)
        meshcat.SetCameraPose(p + [0.35, -1.0, 0.65], p + [-0.15, 0, 0.1])
    pd = build_pipeline_diagram(scenario=scenario, seed=seed, meshcat=meshcat)
    dot_path = None
    if dot is not None:
        dot_path = save_diagram(pd.diagram, dot).get("dot")
    context = pd.diagram.CreateDefaultContext()
    pd.station.set_initial_state(context, iiwa_q=pd.iiwa_q0, hand_q=pd.hand_q)
    build = time.perf_counter() - build
    sampler = None
    if record is not None or mass_schedule is not None:
        seq_ctx = pd.sequencer.GetMyContextFromRoot(context)
        sampler = _PipelineHold(pd, context, seq_ctx, mass_schedule, slip_distance, contact_loss_time)
    run = _simulate(pd, context, _horizon(scenario, pd), sampler, record_period)
    if record is not None:
        record(sampler.record(finite=run.crash is None, wall=run.wall))
    replay_path = None
    if meshcat is not None and replay is not None:
        replay_path = str(save_replay(meshcat, pd.station.visualizer, replay))
    return _result(scenario, pd, context, run, build=build, replay=replay_path, dot=dot_path)


def _horizon(scenario, pd) -> float:
    """The simulated time (s) after which the run stops whatever the phase."""
    tm = scenario.timing
    horizon = (tm.reach_timeout + tm.approach + tm.approach_settle + tm.enclose + tm.enclose_settle + tm.close
               + 1.0 + tm.grip_settle + tm.lift + tm.hold + 0.5)
    if pd.move is not None:
        horizon += pd.move.duration + pd.sequencer.config.turn_settle
    return horizon


@dc.dataclass
class _Run:
    """What :func:`_simulate` measured: the phase switches ``marks`` ((phase index, sim t,
    wall, cpu); the last one (None, end, ...)), the crash message or None, wall and CPU
    time of the simulation (s) and its end time (s)."""

    marks: list
    crash: str | None
    wall: float
    cpu: float
    t_end: float


def _simulate(pd, context, horizon: float, sampler, record_period: float) -> _Run:
    """Simulates ``pd`` from ``context`` until the sequencer is done or failed, or ``horizon``;
    with a ``sampler``, in steps of ``record_period`` s, sampling after each."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import EventStatus

    seq_ctx = pd.sequencer.GetMyContextFromRoot(context)
    marks = []  # (phase index, sim t, wall, cpu) at each switch

    def monitor(root):
        s = pd.sequencer.state(seq_ctx)
        if not marks or marks[-1][0] != s.phase:
            marks.append((s.phase, root.get_time(), time.perf_counter(), time.process_time()))
        if s.phase in (DONE, FAILED):
            return EventStatus.ReachedTermination(None, PHASES[s.phase])
        return EventStatus.Succeeded()

    simulator = Simulator(pd.diagram, context)
    simulator.set_target_realtime_rate(0)
    simulator.set_monitor(monitor)
    if pd.station.visualizer is not None:
        pd.station.visualizer.StartRecording(False)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    crash = None
    try:
        simulator.Initialize()
        if sampler is None:
            simulator.AdvanceTo(horizon)
        else:
            t = 0.0
            while t < horizon - 1e-9 and pd.sequencer.state(seq_ctx).phase not in (DONE, FAILED):
                t = min(t + record_period, horizon)
                sampler.before(t)
                simulator.AdvanceTo(t)
                sampler.sample(context.get_time())
    except RuntimeError as exc:  # a diverged or failed solve: a failed run, reported as such
        crash = f"simulation error at t = {context.get_time():.3f} s: {str(exc).splitlines()[0]}"
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    t_end = float(context.get_time())
    marks.append((None, t_end, time.perf_counter(), time.process_time()))
    marks[0] = (marks[0][0], 0.0, wall0, cpu0)
    return _Run(marks, crash, wall, cpu, t_end)


def _phase_times(marks) -> dict:
    """Per phase, the simulated, wall and CPU time spent in it (s), from the switch marks."""
    phases = {}
    for (k, t0, w0, c0), (_, t1, w1, c1) in zip(marks[:-1], marks[1:]):
        if k in (DONE, FAILED):
            continue
        p = phases.setdefault(PHASES[k], {"sim_s": 0.0, "wall_s": 0.0, "cpu_s": 0.0})
        for key, value in (("sim_s", t1 - t0), ("wall_s", w1 - w0), ("cpu_s", c1 - c0)):
            p[key] = round(p[key] + value, 3)
    return phases


def _classification(pd, context) -> dict:
    """Per scene object, the perception's last label (entropy)."""
    history = pd.perception.GetOutputPort("classification_history").Eval(pd.perception.GetMyContextFromRoot(context))
    labels = {}
    if history:
        for entry in history[-1]["objects"]:
            if "label" in entry:
                labels[f"{entry['role']}:{entry['object']}"] = f"{entry['label']} ({entry['entropy']:.2f})"
    return labels


def _result(scenario, pd, context, run: _Run, *, build: float, replay, dot) -> PipelineResult:
    """The :class:`PipelineResult` read from the final ``context`` and the logs."""
    station = pd.station
    seq_ctx = pd.sequencer.GetMyContextFromRoot(context)
    s = pd.sequencer.state(seq_ctx)
    pc = station.plant_context(context)
    X_WH = plant_hand(station).EvalPoseInWorld(pc)
    palm_final = float(np.linalg.norm(X_WH.translation() - pd.X_lift.translation()))
    rise = float(station.object_body.EvalPoseInWorld(pc).translation()[2] - scenario.scene.target.position[2] - 1e-4)
    clear_log = pd.clearance_log.FindLog(context)
    times, data = clear_log.sample_times(), clear_log.data()
    t_approach = next((t for t, f, to, _ in s.log if to == PHASES[APPROACH]), np.inf)
    t_enclose = next((t for t, f, to, _ in s.log if f == PHASES[APPROACH]), np.inf)
    obstacles_min = float(data[1:].min()) if data.shape[0] > 1 and data.size else float("inf")
    target_in_reach = bool(np.any(data[0, times <= min(t_approach, t_enclose)] <= 0.0)) if data.size else False
    sup_ctx = pd.supervisor.GetMyContextFromRoot(context)
    status = pd.enclose.GetOutputPort("plan_status").Eval(pd.enclose.GetMyContextFromRoot(context))
    crash, wall, t_end = run.crash, run.wall, run.t_end
    failure = crash or next((r for t, f, to, r in s.log if to == "failed"), None)
    stability = {}
    if pd.stability_log is not None:
        log = pd.stability_log.FindLog(context)
        stability = stability_summary(log.sample_times(), log.data(), s.hold_start, pd.stability_threshold)
    final_phase = "failed" if crash else PHASES[s.phase]
    return PipelineResult(
        object=scenario.scene.target.name, obstacles=[o.name for o in scenario.scene.obstacles],
        grasp=pd.grasp.kind, grasp_record=pd.grasp.record,
        final_phase=final_phase, failure=failure, lifted_m=round(rise, 4),
        held=bool(crash is None and s.phase == DONE and rise >= 0.8 * scenario.lift_height),
        obstacle_touched=bool(obstacles_min <= 0.0), min_clearance_obstacles_m=round(obstacles_min, 4),
        palm_error_final_m=round(palm_final, 4),
        target_touched_in_reach=target_in_reach, phase_log=[list(e) for e in s.log], phases=_phase_times(run.marks),
        supervisor_log=[list(e) for e in pd.supervisor.GetOutputPort("switch_log").Eval(sup_ctx)],
        enclose_status=status.status, enclose_message=status.message,
        gaits=int(pd.supervisor.GetOutputPort("phase").Eval(sup_ctx)[2]), classification=_classification(pd, context),
        sim_time_s=round(t_end, 3), wall_time_s=round(wall, 3), cpu_time_s=round(run.cpu, 3),
        build_time_s=round(build, 3), realtime_factor=round(t_end / wall, 3) if wall > 0 else float("inf"),
        replay=replay, diagram_dot=dot, stability=stability)


class _PipelineHold:
    """:class:`~drake_grasp.pipeline.hold_record.HoldSampler` for :func:`run_pipeline`: the
    hold begins when the sequencer says so; the mass schedule runs on the hold's clock."""

    def __init__(self, pd, root, seq_ctx, mass_schedule, slip_distance: float, contact_loss_time: float):
        from drake_grasp.pipeline.hold_record import HoldSampler

        self.pd, self.root, self.seq_ctx, self.mass_schedule = pd, root, seq_ctx, mass_schedule
        self.sampler = HoldSampler(root, pd.station, tactile=pd.tactile, impedance=pd.impedance,
                                   supervisor=pd.supervisor, estimator=pd.estimator, slip_distance=slip_distance,
                                   contact_loss_time=contact_loss_time)

    def _hold_start(self) -> float:
        return float(self.pd.sequencer.state(self.seq_ctx).hold_start)

    def before(self, t: float) -> None:
        if self.mass_schedule is not None:
            hold_t = t - self._hold_start()  # -inf before the hold
            self.pd.station.set_object_mass(self.root, max(float(self.mass_schedule(hold_t)), 1e-3))

    def sample(self, t: float) -> None:
        self.sampler.sample(t, hold=t >= self._hold_start())

    def record(self, *, finite: bool, wall: float):
        return self.sampler.record(hold_start=self._hold_start(), finite=finite, wall_time_s=wall)

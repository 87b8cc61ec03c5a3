"""One simulated grasp with adaptation: build, run, record, judge.

:func:`run_episode` grasps the scenario's object with the scripted fingertip grasp
(:mod:`~drake_grasp.adaptation.grasp`), lifts it, and holds it while an optional mass
schedule (the paper fills objects with pepper beans) and an optional external push act
on it. It samples the grasp state g = (K, L, S), the estimator's output and the
supervisor's phase every ``record_period`` s.

**Slip/drop.** The object is *lost* at the first sample where its centre of mass, in the
hand frame, has moved more than ``slip_distance`` (default 20 mm) from where it was when
the hold began, or where fewer than two fingertips touch it for ``contact_loss_time``
(0.2 s). That time is the episode's ``drop_time``.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from drake_grasp.adaptation.diagram import build_adaptation_diagram
from drake_grasp.adaptation.grasp import HAND_PRESHAPE, GraspTiming, plan_fingertip_grasp
from drake_grasp.adaptation.impedance import ImpedanceParams
from drake_grasp.adaptation.stability import ADAPT, GAIT, NO_DATA, StabilityModel
from drake_grasp.adaptation.supervisor import SupervisorConfig
from drake_grasp.adaptation.tactile import TactileNoise
from drake_grasp.errors import InvalidInputError

__all__ = ["EpisodeRecord", "HoldSampler", "loss_check", "run_episode"]


@dataclasses.dataclass
class EpisodeRecord:
    """Samples (rows) of one episode; SI units. ``drop_time`` is NaN if never lost."""

    t: np.ndarray
    stiffness: np.ndarray  # (n, 3) N/m: the grasp's K (the supervisor's grasp_stiffness; not the isotropic K of a gait)
    rest_length: np.ndarray  # (n, 3) m, measured
    tactile: np.ndarray  # (n, 57) N
    tactile_valid: np.ndarray  # (n, 3)
    phase: np.ndarray  # (n,)
    stability: np.ndarray  # (n, 4): score (StabilityModel.score), m_d, nearest, decision
    mass: np.ndarray  # (n,) kg
    displacement: np.ndarray  # (n,) m, object in hand since the hold began
    contacts: np.ndarray  # (n,) fingertips touching
    hold_start: float
    drop_time: float
    stop_time: float  # when "unstable for more than unstable_stop s" ended the run, else NaN
    switch_log: list
    wall_time_s: float
    finite: bool

    @property
    def dropped(self) -> bool:
        return bool(np.isfinite(self.drop_time))


def loss_check(t: float, displacement: float, contacts: int, lost_since, slip_distance: float,
               contact_loss_time: float):
    """The episodes' loss rule for one hold sample: (lost_since, lost). The object is lost
    once it has moved more than ``slip_distance`` m in the hand since the hold began, or
    fewer than two fingertips have touched it for ``contact_loss_time`` s (``lost_since``:
    when that began, or None)."""
    lost_since = (lost_since if lost_since is not None else t) if contacts < 2 else None
    lost = displacement > slip_distance or (lost_since is not None and t - lost_since >= contact_loss_time)
    return lost_since, bool(lost)


class HoldSampler:
    """The per-sample rows of an :class:`EpisodeRecord` and the loss rule, read from the
    adaptation systems of a diagram: used by :func:`run_episode` and by
    :func:`~drake_grasp.pipeline.run_pipeline` (``record=``), so the two record the same
    thing the same way.

    Args:
        root: the diagram's root context; station: the station in it (object pose and mass).
        tactile, impedance, supervisor: the TactileSensor, VirtualFrameImpedanceController
            and supervisor systems; estimator: the GmmStabilityEstimator or None (the
            decision is then recorded as NO_DATA).
        slip_distance (m), contact_loss_time (s): :func:`loss_check`.
    """

    KEYS = ("t", "K", "L", "S", "valid", "phase", "stab", "mass", "disp", "n")

    def __init__(self, root, station, *, tactile, impedance, supervisor, estimator=None,
                 slip_distance: float = 0.02, contact_loss_time: float = 0.2):
        self.root, self.station = root, station
        self.pc = station.plant_context(root)
        self.hand = station.plant.GetBodyByName("hand_root", station.robot.allegro)
        self.com = np.asarray(station.grasp_object.com, float)
        self.tactile, self.impedance, self.supervisor = tactile, impedance, supervisor
        self.ctx = {name: sys.GetMyContextFromRoot(root) for name, sys in
                    (("tactile", tactile), ("impedance", impedance), ("supervisor", supervisor))}
        self.estimator = estimator
        self.est_ctx = estimator.GetMyContextFromRoot(root) if estimator is not None else None
        self.slip, self.loss_time = float(slip_distance), float(contact_loss_time)
        self.rows: dict[str, list] = {k: [] for k in self.KEYS}
        self.p_hold, self.drop_time, self.lost_since = None, np.nan, None

    @property
    def decision(self) -> int:
        """The estimator's decision at the last sample."""
        return int(self.rows["stab"][-1][3])

    def object_in_hand(self) -> np.ndarray:
        """The object's COM in the hand frame (m): the COM, not the body origin (a small
        tilt swings the bottom face far)."""
        return (self.hand.EvalPoseInWorld(self.pc).inverse()
                @ self.station.object_body.EvalPoseInWorld(self.pc)).multiply(self.com)

    def sample(self, t: float, hold: bool, p_rel=None) -> bool:
        """Appends one row; ``hold`` whether the hold has begun (the displacement counts
        from its first sample), ``p_rel`` :meth:`object_in_hand` if already computed.
        Returns True at the sample where the object is first lost."""
        p_rel = self.object_in_hand() if p_rel is None else p_rel
        r, c = self.rows, self.ctx
        if hold and self.p_hold is None:
            self.p_hold = np.asarray(p_rel, float)
        disp = float(np.linalg.norm(np.asarray(p_rel, float) - self.p_hold)) if self.p_hold is not None else 0.0
        forces = self.tactile.GetOutputPort("fingertip_forces").Eval(c["tactile"])
        n = int(np.sum(forces > 0.05))
        r["t"].append(t)
        # the grasp's K (what the estimator sees; during an isotropic gait the pre-gait K)
        r["K"].append(self.supervisor.GetOutputPort("grasp_stiffness").Eval(c["supervisor"]).copy())
        r["L"].append(self.impedance.GetOutputPort("rest_length_measured").Eval(c["impedance"]).copy())
        r["S"].append(self.tactile.GetOutputPort("tactile").Eval(c["tactile"]).copy())
        r["valid"].append(self.tactile.GetOutputPort("tactile_valid").Eval(c["tactile"]).copy())
        r["phase"].append(self.supervisor.GetOutputPort("phase").Eval(c["supervisor"])[0])
        r["stab"].append(self.estimator.GetOutputPort("stability").Eval(self.est_ctx).copy()
                         if self.est_ctx is not None else np.array([0.0, 0.0, -1.0, float(NO_DATA)]))
        r["mass"].append(float(self.station.object_mass(self.root)))
        r["disp"].append(disp)
        r["n"].append(n)
        if hold and np.isnan(self.drop_time):
            self.lost_since, lost = loss_check(t, disp, n, self.lost_since, self.slip, self.loss_time)
            if lost:
                self.drop_time = t
                return True
        return False

    def record(self, *, hold_start: float, stop_time: float = float("nan"), finite: bool = True,
               wall_time_s: float = 0.0) -> EpisodeRecord:
        """The :class:`EpisodeRecord` of the rows so far. ``finite`` is also False if a
        state row (K, L, phase, mass, displacement) is not finite; tactile readings may be
        NaN by design (dropout)."""
        a = {k: np.array(v, float) for k, v in self.rows.items()}
        finite = bool(finite and all(np.all(np.isfinite(a[k])) for k in ("K", "L", "phase", "mass", "disp")))
        log = list(self.supervisor.GetOutputPort("switch_log").Eval(self.ctx["supervisor"]))
        return EpisodeRecord(t=a["t"], stiffness=a["K"].reshape(-1, 3), rest_length=a["L"].reshape(-1, 3),
                             tactile=a["S"].reshape(-1, 57), tactile_valid=a["valid"].reshape(-1, 3),
                             phase=a["phase"], stability=a["stab"].reshape(-1, 4), mass=a["mass"],
                             displacement=a["disp"], contacts=a["n"].astype(int), hold_start=float(hold_start),
                             drop_time=float(self.drop_time), stop_time=float(stop_time), switch_log=log,
                             wall_time_s=float(wall_time_s), finite=finite)


def run_episode(scenario, *, duration: float, stiffness=None, model: StabilityModel | None = None,
                adaptation: str = "none", mass_schedule: Callable[[float], float] | None = None,
                push: tuple[float, float, np.ndarray] | None = None, tactile_noise: TactileNoise | None = None,
                planner_factory: Callable | None = None, approach: float = 0.0, record_period: float = 0.05,
                slip_distance: float = 0.02, contact_loss_time: float = 0.2, stop_after_drop: float = 0.0,
                station=None, kinematics=None, impedance: ImpedanceParams | None = None,
                unstable_stop: float | None = None, on_start: Callable | None = None,
                on_sample: Callable | None = None, arm_plan: Callable | None = None,
                supervisor: dict | None = None) -> EpisodeRecord:
    """Runs one grasp for ``duration`` s of hold (after close and lift) and records it.

    Args:
        scenario: the station scenario (object, friction...).
        duration: hold time after the lift, s.
        stiffness: K0 (3, N/m); default the supervisor's.
        model: the stability model, or None (no estimator).
        adaptation: ``none``, ``force`` or ``gait`` (see the supervisor).
        mass_schedule: t (s since the hold began; negative during the lift) → object mass
            (kg), applied every sample from the start of the lift.
        push: (start s after hold, duration s, force (3, N, world)) on the object's COM.
        planner_factory: station → GaitingPlanner system (gait mode).
        approach: arm approach time (s); 0 starts at the grasp pose.
        stop_after_drop: stop this many s after the object is lost (default at once).
        station: a station built for ``scenario`` and not yet used in a diagram (e.g. with
            Meshcat); default a new one. kinematics: a RobotKinematics to reuse.
        unstable_stop: end the run once the estimator has predicted "unstable" (adapt or
            gait) without a break for this many s of hold (the paper's 2 s criterion).
        on_start: called as on_start(root_context, adaptation_diagram) before simulating.
        on_sample: called as on_sample(t, root_context, adaptation_diagram) after every sample.
        arm_plan: called as arm_plan(arm, timing, kinematics) with the grasp's arm trajectory
            and :class:`GraspTiming`; returns the arm trajectory to follow instead (the
            shaking experiment appends its shake to the hold).
        supervisor: :class:`SupervisorConfig` fields to override (e.g. ``{"escalate": False}``).
            By default the estimator's decisions count from the end of the lift
            (``monitor_start``).
    """
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce
    from pydrake.systems.analysis import Simulator

    from drake_grasp.station import make_station
    from drake_grasp.station.kinematics import RobotKinematics

    timing = GraspTiming(approach=approach, hold=duration)
    cfg = SupervisorConfig(close_start=timing.close_start, close_duration=timing.close, adaptation=adaptation)
    cfg.monitor_start = timing.hold_start
    cfg.centre_stiffness = (impedance or ImpedanceParams()).centre_stiffness  # its load estimate
    if stiffness is not None:
        cfg.stiffness = tuple(float(k) for k in stiffness)
    for name, value in (supervisor or {}).items():
        if not hasattr(cfg, name):
            raise InvalidInputError(f"unknown supervisor setting {name!r}")
        setattr(cfg, name, value)
    bound = (impedance or ImpedanceParams()).max_stiffness
    if adaptation != "none" and cfg.max_stiffness != bound:
        raise InvalidInputError(f"the supervisor's max_stiffness ({cfg.max_stiffness:g} N/m) differs from the impedance "
                                f"controller's ({bound:g} N/m): the controller would clip K below what the supervisor "
                                "commands and records; give both the same bound (experiments.weight_controller does)")
    cfg.validate()  # bad settings fail here, before the station is built
    if model is None and unstable_stop is not None:
        raise InvalidInputError("unstable_stop needs a stability model")
    station = station or make_station(scenario=scenario)
    kin = kinematics or RobotKinematics(scenario.models)
    arm = plan_fingertip_grasp(scenario, station.grasp_object, kin, timing)
    if arm_plan is not None:
        arm = arm_plan(arm, timing, kin)
    planner = planner_factory(station) if planner_factory is not None else None
    ad = build_adaptation_diagram(station, arm, model=model, config=cfg, tactile_noise=tactile_noise,
                                  impedance=impedance, planner=planner)
    root = ad.diagram.CreateDefaultContext()
    station.set_initial_state(root, iiwa_q=arm.value(0).ravel(), hand_q=HAND_PRESHAPE)
    base_mass = station.object_mass(root)
    st_ctx = station.diagram.GetMyContextFromRoot(root)
    push_port = station.diagram.GetInputPort("applied_spatial_force")
    simulator = Simulator(ad.diagram, root)
    if on_start is not None:
        on_start(root, ad)
    simulator.Initialize()
    sampler = HoldSampler(root, station, tactile=ad.tactile, impedance=ad.impedance, supervisor=ad.supervisor,
                          estimator=ad.estimator, slip_distance=slip_distance, contact_loss_time=contact_loss_time)
    finite = True
    unstable_since, stop_time = None, np.nan
    wall = time.perf_counter()
    end = timing.total
    t = 0.0
    while t < end - 1e-9:
        t = min(t + record_period, end)
        hold_t = t - timing.hold_start
        if mass_schedule is not None and t >= timing.lift_start:
            station.set_object_mass(root, max(float(mass_schedule(hold_t)), 1e-3))
        if push is not None:
            start, length, force = push
            on = 0 <= hold_t - start < length
            f = ExternallyAppliedSpatialForce()
            f.body_index = station.object_body.index()
            f.p_BoBq_B = station.object_body.default_com()
            f.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force, float) if on else np.zeros(3))
            push_port.FixValue(st_ctx, [f])
        try:
            simulator.AdvanceTo(t)
        except RuntimeError:  # a solver failure: record it as a crash, not an exception
            finite = False
            break
        p_rel = sampler.object_in_hand()
        if not np.all(np.isfinite(p_rel)):
            finite = False
            break
        if sampler.sample(t, hold_t >= 0, p_rel):
            end = min(end, t + stop_after_drop)
        if on_sample is not None:
            on_sample(t, root, ad)
        if unstable_stop is not None and hold_t >= 0 and np.isnan(stop_time):
            unstable = sampler.decision in (ADAPT, GAIT)
            unstable_since = (unstable_since if unstable_since is not None else t) if unstable else None
            if unstable_since is not None and t - unstable_since > unstable_stop:
                stop_time = t
                end = min(end, t)
    station.set_object_mass(root, base_mass)
    return sampler.record(hold_start=timing.hold_start, stop_time=stop_time, finite=finite,
                          wall_time_s=time.perf_counter() - wall)

"""One simulated grasp with adaptation: build, run, record, judge.

:func:`run_episode` grasps the scenario's object with the scripted fingertip grasp
(:mod:`~drake_grasp.adaptation.grasp`), lifts it, and holds it while an optional mass
schedule (the paper fills objects with pepper beans) and an optional external push act
on it. It samples the grasp state g = (K, L, S), the estimator's output and the
supervisor's phase every ``record_period`` s.

The samples and the loss rule are :mod:`drake_grasp.pipeline.hold_record`'s.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from drake_grasp.adaptation.diagram import build_adaptation_diagram
from drake_grasp.adaptation.grasp import HAND_PRESHAPE, GraspTiming, plan_fingertip_grasp
from drake_grasp.adaptation.impedance import ImpedanceParams
from drake_grasp.adaptation.stability_model import ADAPT, GAIT, StabilityModel
from drake_grasp.adaptation.supervisor import SupervisorConfig
from drake_grasp.adaptation.tactile import TactileNoise
from drake_grasp.errors import InvalidInputError

from drake_grasp.pipeline.hold_record import EpisodeRecord, HoldSampler

__all__ = ["run_episode"]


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

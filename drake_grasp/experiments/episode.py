"""One simulated grasp with adaptation: build, run, record, judge.

:func:`run_episode` grasps the scenario's object with the scripted fingertip grasp
(:mod:`~drake_grasp.adaptation.grasp`), lifts it, and holds it while an optional mass
schedule (the paper fills objects with pepper beans) and an optional external push act
on it. It samples the grasp state g = (K, L, S), the estimator's output and the
supervisor's phase every ``record_period`` s.

The samples and the loss rule are :mod:`drake_grasp.pipeline.hold_record`'s.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from drake_grasp.adaptation.controller_config import ControllerConfig
from drake_grasp.adaptation.diagram import build_adaptation_diagram
from drake_grasp.adaptation.grasp import HAND_PRESHAPE, GraspTiming, plan_fingertip_grasp
from drake_grasp.adaptation.stability_model import ADAPT, GAIT, StabilityModel
from drake_grasp.adaptation.tactile import TactileNoise
from drake_grasp.errors import InvalidInputError
from drake_grasp.pipeline.hold_record import EpisodeRecord, HoldSampler

__all__ = ["episode_controller", "run_episode"]


def episode_controller(controller: ControllerConfig | None, timing: GraspTiming, adaptation: str,
                       stiffness=None) -> ControllerConfig:
    """``controller`` (default the package's) with the episode's timing in its supervisor:
    ``close_start``, ``close_duration``, ``monitor_start`` (the end of the lift: decisions count
    from there), the ``adaptation`` condition and, if given, K0 ``stiffness`` (3, N/m); validated."""
    c = controller or ControllerConfig()
    supervisor = dataclasses.replace(c.supervisor, close_start=timing.close_start, close_duration=timing.close,
                                     adaptation=adaptation, monitor_start=timing.hold_start)
    if stiffness is not None:
        supervisor.stiffness = [float(k) for k in stiffness]
    return ControllerConfig(impedance=c.impedance, supervisor=supervisor, gait_search=c.gait_search).validate()


def run_episode(scenario, *, duration: float, stiffness=None, model: StabilityModel | None = None,
                adaptation: str = "none", mass_schedule: Callable[[float], float] | None = None,
                push: tuple[float, float, np.ndarray] | None = None, tactile_noise: TactileNoise | None = None,
                planner_factory: Callable | None = None, approach: float = 0.0, record_period: float = 0.05,
                slip_distance: float = 0.02, contact_loss_time: float = 0.2, stop_after_drop: float = 0.0,
                station=None, kinematics=None, controller: ControllerConfig | None = None,
                unstable_stop: float | None = None, on_start: Callable | None = None,
                on_sample: Callable | None = None, arm_plan: Callable | None = None) -> EpisodeRecord:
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
        controller: the controller's gains and bounds (default the package's); the episode
            sets its supervisor's timing and condition (:func:`episode_controller`).
        unstable_stop: end the run once the estimator has predicted "unstable" (adapt or
            gait) without a break for this many s of hold (the paper's 2 s criterion).
        on_start: called as on_start(root_context, adaptation_diagram) before simulating.
        on_sample: called as on_sample(t, root_context, adaptation_diagram) after every sample.
        arm_plan: called as arm_plan(arm, timing, kinematics) with the grasp's arm trajectory
            and :class:`GraspTiming`; returns the arm trajectory to follow instead (the
            shaking experiment appends its shake to the hold).
    """
    from drake_grasp.station import make_station
    from drake_grasp.station.kinematics import RobotKinematics

    timing = GraspTiming(approach=approach, hold=duration)
    config = episode_controller(controller, timing, adaptation, stiffness)  # bad settings fail before the station
    if model is None and unstable_stop is not None:
        raise InvalidInputError("unstable_stop needs a stability model")
    station = station or make_station(scenario=scenario)
    kin = kinematics or RobotKinematics(scenario.models)
    arm = plan_fingertip_grasp(scenario, station.grasp_object, kin, timing)
    if arm_plan is not None:
        arm = arm_plan(arm, timing, kin)
    planner = planner_factory(station) if planner_factory is not None else None
    ad = build_adaptation_diagram(station, arm, model=model, config=config.supervisor, tactile_noise=tactile_noise,
                                  impedance=config.impedance, planner=planner)
    root = ad.diagram.CreateDefaultContext()
    station.set_initial_state(root, iiwa_q=arm.value(0).ravel(), hand_q=HAND_PRESHAPE)
    base_mass = station.object_mass(root)
    record = _simulate(ad, root, timing, mass_schedule=mass_schedule, push=push, record_period=record_period,
                       slip_distance=slip_distance, contact_loss_time=contact_loss_time,
                       stop_after_drop=stop_after_drop, unstable_stop=unstable_stop, on_start=on_start,
                       on_sample=on_sample)
    station.set_object_mass(root, base_mass)
    return record


def _apply_push(station, root, push, hold_t: float) -> None:
    """The external push on the object's COM at hold time ``hold_t`` (s): (start, length, force) or off."""
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce

    start, length, force = push
    on = 0 <= hold_t - start < length
    f = ExternallyAppliedSpatialForce()
    f.body_index = station.object_body.index()
    f.p_BoBq_B = station.object_body.default_com()
    f.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force, float) if on else np.zeros(3))
    station.diagram.GetInputPort("applied_spatial_force").FixValue(station.diagram.GetMyContextFromRoot(root), [f])


def _simulate(ad, root, timing: GraspTiming, *, mass_schedule, push, record_period, slip_distance,
              contact_loss_time, stop_after_drop, unstable_stop, on_start, on_sample) -> EpisodeRecord:
    """Advances the episode sample by sample, applying the load and recording (:func:`run_episode`)."""
    from pydrake.systems.analysis import Simulator

    station = ad.station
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
            _apply_push(station, root, push, hold_t)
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
    return sampler.record(hold_start=timing.hold_start, stop_time=stop_time, finite=finite,
                          wall_time_s=time.perf_counter() - wall)

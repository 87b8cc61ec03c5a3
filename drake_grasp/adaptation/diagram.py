"""Wires the adaptation systems around the station (HFTS Fig. 1's post-grasp loop).

station ─contact_results, body_poses→ TactileSensor ─tactile→ GmmStabilityEstimator
   │                                                     │ stability, K*, L*
   └─hand_state_measured→ VirtualFrameImpedanceController ←─ Supervisor ←┘
                               │ hand_torque_ff          │ hand_state_desired, gait_request
                               ↓                         ↓
                            station               GaitingPlanner ─gait_plan→ Supervisor

The arm follows a trajectory (a TrajectorySource); everything on the hand is closed
loop. Without a stability model the estimator is replaced by a constant "stable"
decision (data collection, or the ``none`` condition); without a planner by a constant
"no plan".
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_grasp.adaptation.impedance import ImpedanceParams, VirtualFrameImpedanceController
from drake_grasp.adaptation.stability_model import StabilityModel
from drake_grasp.adaptation.stability_system import GmmStabilityEstimator
from drake_grasp.adaptation.supervisor import Supervisor, SupervisorConfig
from drake_grasp.adaptation.tactile import TactileNoise, TactileSensor

__all__ = ["AdaptationDiagram", "AdaptationSystems", "build_adaptation_diagram", "wire_adaptation"]


@dataclasses.dataclass
class AdaptationDiagram:
    diagram: object
    station: object
    tactile: object
    impedance: object
    supervisor: object
    estimator: object | None
    planner: object | None

    def context_of(self, system, root_context):
        return system.GetMyContextFromRoot(root_context)


@dataclasses.dataclass
class AdaptationSystems:
    """The systems :func:`wire_adaptation` added (estimator/planner None when replaced by constants)."""

    tactile: object
    impedance: object
    supervisor: object
    estimator: object | None
    planner: object | None


def wire_adaptation(builder, station_system, station, supervisor, *, model: StabilityModel | None = None,
                    tactile_noise: TactileNoise | None = None, impedance: ImpedanceParams | None = None,
                    planner=None) -> AdaptationSystems:
    """Adds the post-grasp loop to ``builder`` around ``station_system`` (the station's
    diagram already in the builder): tactile sensor, impedance controller, ``supervisor``
    (a :class:`Supervisor` system, added here), the estimator for ``model`` (or constant
    "stable"), the gaiting ``planner`` (or constant "no plan"). Every port between them and
    to the station is connected except the supervisor's ``hand_state_desired`` (the caller
    routes the hand command: the adaptation diagram straight to the station, the pipeline
    through its phase-dependent selector).
    """
    from pydrake.systems.primitives import ConstantVectorSource

    b, st = builder, station_system
    tactile = b.AddNamedSystem("tactile", TactileSensor(station.plant, station.robot.allegro, noise=tactile_noise))
    b.Connect(st.GetOutputPort("contact_results"), tactile.GetInputPort("contact_results"))
    b.Connect(st.GetOutputPort("body_poses"), tactile.GetInputPort("body_poses"))
    imp = b.AddNamedSystem("impedance", VirtualFrameImpedanceController(
        model_set=station.scenario.models, params=impedance))
    sup = b.AddNamedSystem("supervisor", supervisor)
    b.Connect(st.GetOutputPort("hand_state_measured"), imp.GetInputPort("hand_state"))
    b.Connect(imp.GetOutputPort("hand_torque_ff"), st.GetInputPort("hand_torque_ff"))
    for name in ("stiffness", "rest_length", "gait_target", "grasp_centre"):
        b.Connect(sup.GetOutputPort(name), imp.GetInputPort(name))
    b.Connect(sup.GetOutputPort("impedance_enabled"), imp.GetInputPort("enabled"))
    b.Connect(st.GetOutputPort("hand_state_measured"), sup.GetInputPort("hand_state"))
    b.Connect(tactile.GetOutputPort("tactile"), sup.GetInputPort("tactile"))
    b.Connect(tactile.GetOutputPort("tactile_valid"), sup.GetInputPort("tactile_valid"))
    b.Connect(imp.GetOutputPort("rest_length_measured"), sup.GetInputPort("rest_length_measured"))
    b.Connect(imp.GetOutputPort("fingertip_positions"), sup.GetInputPort("fingertip_positions"))

    estimator = None
    if model is not None:
        estimator = b.AddNamedSystem("stability", GmmStabilityEstimator(model))
        b.Connect(sup.GetOutputPort("grasp_stiffness"), estimator.GetInputPort("stiffness"))
        b.Connect(imp.GetOutputPort("rest_length_measured"), estimator.GetInputPort("rest_length"))
        b.Connect(tactile.GetOutputPort("tactile"), estimator.GetInputPort("tactile"))
        b.Connect(tactile.GetOutputPort("tactile_valid"), estimator.GetInputPort("tactile_valid"))
        for name in ("stability", "stiffness_adapted", "rest_length_target"):
            b.Connect(estimator.GetOutputPort(name), sup.GetInputPort(name))
    else:
        stable = b.AddNamedSystem("always_stable", ConstantVectorSource(np.zeros(4)))
        b.Connect(stable.get_output_port(), sup.GetInputPort("stability"))
        zeros = b.AddNamedSystem("no_estimate", ConstantVectorSource(np.zeros(3)))
        b.Connect(zeros.get_output_port(), sup.GetInputPort("stiffness_adapted"))
        b.Connect(zeros.get_output_port(), sup.GetInputPort("rest_length_target"))
    if planner is not None:
        planner = b.AddNamedSystem("gaiting", planner)
        b.Connect(sup.GetOutputPort("gait_request"), planner.GetInputPort("gait_request"))
        b.Connect(imp.GetOutputPort("fingertip_positions"), planner.GetInputPort("fingertip_positions"))
        b.Connect(st.GetOutputPort("body_poses"), planner.GetInputPort("body_poses"))
        b.Connect(planner.GetOutputPort("gait_plan"), sup.GetInputPort("gait_plan"))
    else:
        none = b.AddNamedSystem("no_plan", ConstantVectorSource(np.r_[0.0, -1.0, np.zeros(6)]))
        b.Connect(none.get_output_port(), sup.GetInputPort("gait_plan"))
    return AdaptationSystems(tactile=tactile, impedance=imp, supervisor=sup, estimator=estimator, planner=planner)


def build_adaptation_diagram(station, arm_trajectory, *, model: StabilityModel | None = None,
                             config: SupervisorConfig | None = None, tactile_noise: TactileNoise | None = None,
                             impedance: ImpedanceParams | None = None, planner=None) -> AdaptationDiagram:
    """The station with tactile sensing, impedance control, supervisor, estimator, planner
    (:func:`wire_adaptation`), the arm following ``arm_trajectory``.

    Args:
        station: a :class:`~drake_grasp.station.Station`.
        arm_trajectory: iiwa joint trajectory (7, rad), e.g. from
            :func:`~drake_grasp.adaptation.grasp.plan_fingertip_grasp`.
        model: the stability model Θ; None → always "stable".
        config: supervisor constants (close timing, K0, adaptation mode).
        tactile_noise: sensor faults.
        impedance: impedance constants (also the supervisor's bound on K and its load estimate).
        planner: a :class:`~drake_grasp.adaptation.gaiting.GaitingPlanner` system or None.
    """
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import TrajectorySource

    b = DiagramBuilder()
    st = b.AddNamedSystem("station", station.diagram)
    arm = b.AddNamedSystem("arm_trajectory", TrajectorySource(arm_trajectory, output_derivative_order=1))
    b.Connect(arm.get_output_port(), st.GetInputPort("iiwa_state_desired"))
    systems = wire_adaptation(b, st, station, Supervisor(config, impedance=impedance), model=model,
                              tactile_noise=tactile_noise,
                              impedance=impedance, planner=planner)
    b.Connect(systems.supervisor.GetOutputPort("hand_state_desired"), st.GetInputPort("hand_state_desired"))
    diagram = b.Build()
    diagram.set_name("adaptation")
    return AdaptationDiagram(diagram=diagram, station=station, tactile=systems.tactile, impedance=systems.impedance,
                             supervisor=systems.supervisor, estimator=systems.estimator, planner=systems.planner)

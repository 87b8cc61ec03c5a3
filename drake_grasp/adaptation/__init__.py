"""In-hand grasp adaptation (HFTS §IV–V): tactile sensing → virtual-frame impedance
grip → GMM stability monitoring → force adaptation or finger gaiting in the HFTS.

Modules, in data-flow order: :mod:`tactile`, :mod:`virtual_frame`, :mod:`impedance`,
:mod:`stability`, :mod:`gaiting`, :mod:`supervisor`; :mod:`grasp` scripts the grasp to
adapt, :mod:`diagram` wires everything around the station, :mod:`training` and
:mod:`experiments` run the simulations.
"""

from drake_grasp.adaptation.gaiting import (
    FingertipWorkspace,
    GaitingPlanner,
    GaitPlan,
    GaitSearch,
    fingertip_workspace,
    gait_search_for,
    gaiting_planner_for,
)
from drake_grasp.adaptation.impedance import (
    DEFAULT_STIFFNESS,
    HandJacobians,
    ImpedanceParams,
    VirtualFrameImpedanceController,
    impedance_forces,
    joint_torques,
)
from drake_grasp.adaptation.mixture import gmr
from drake_grasp.adaptation.stability_model import StabilityModel
from drake_grasp.adaptation.stability_system import GmmStabilityEstimator
from drake_grasp.adaptation.supervisor import PHASES, Supervisor, SupervisorConfig
from drake_grasp.adaptation.tactile import TactileNoise, TactileSensor, electrode_directions, electrode_readings
from drake_grasp.adaptation.virtual_frame import DegenerateFrameError, VirtualFrame, rest_lengths, virtual_frame

__all__ = [
    "DEFAULT_STIFFNESS",
    "FingertipWorkspace",
    "GaitPlan",
    "GaitSearch",
    "GaitingPlanner",
    "fingertip_workspace",
    "gait_search_for",
    "gaiting_planner_for",
    "PHASES",
    "DegenerateFrameError",
    "GmmStabilityEstimator",
    "HandJacobians",
    "ImpedanceParams",
    "StabilityModel",
    "Supervisor",
    "SupervisorConfig",
    "TactileNoise",
    "TactileSensor",
    "VirtualFrame",
    "VirtualFrameImpedanceController",
    "electrode_directions",
    "electrode_readings",
    "gmr",
    "impedance_forces",
    "joint_torques",
    "rest_lengths",
    "virtual_frame",
]

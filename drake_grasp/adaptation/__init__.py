"""In-hand grasp adaptation (HFTS §IV–V): tactile sensing → virtual-frame impedance
grip → GMM stability monitoring → force adaptation or finger gaiting in the HFTS.

Modules, in data-flow order: :mod:`tactile`, :mod:`virtual_frame`, :mod:`impedance`,
:mod:`stability_model` / :mod:`stability_system`, :mod:`gaiting` (with :mod:`workspace`,
:mod:`load_capacity`, :mod:`gait_search_config`), the supervisor (:mod:`supervisor_config`,
:mod:`supervisor_state`, :mod:`supervisor_step`, :mod:`gait_phase`, :mod:`supervisor`);
:mod:`controller_config` is the controller's one typed configuration; :mod:`grasp` scripts
the grasp to adapt and :mod:`diagram` wires everything around the station.
"""

from drake_grasp.adaptation.controller_config import ControllerConfig, load_controller_config
from drake_grasp.adaptation.gaiting import (
    FingertipWorkspace,
    GaitingPlanner,
    GaitPlan,
    GaitSearch,
    GaitSearchConfig,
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
    "ControllerConfig",
    "DEFAULT_STIFFNESS",
    "FingertipWorkspace",
    "GaitPlan",
    "GaitSearch",
    "GaitSearchConfig",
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
    "load_controller_config",
    "rest_lengths",
    "virtual_frame",
]

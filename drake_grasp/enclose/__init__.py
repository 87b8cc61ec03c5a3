"""Enclose phase: minimum-momentum finger closing with Preshape Jacobians.

Pure numpy core (no Drake types). Reading order: :mod:`.momentum` (finger momentum and
the knot velocity), :mod:`.knots` (Newton knot iteration), :mod:`.trajectory` (time
parametrisation, baselines), :mod:`.preshape` (couplings, Preshape Jacobian),
:mod:`.preshape_fields` (hand flux and curl), :mod:`.preshape2d` / :mod:`.preshape3d`
(the papers' preshapes, limit grasps), :mod:`.master_slave` (all fingers' knots,
collision check). Finger models: :mod:`.chain`, :mod:`.planar_finger` and
:mod:`.allegro_kinematics`. Derivations: ``docs/enclose.md``.
"""

from drake_grasp.enclose.allegro_kinematics import (
    FINGER_JOINTS,
    FINGER_NAMES,
    LINK_RADIUS,
    TIP_RADIUS,
    allegro_finger,
    fingertip_jacobian,
    fingertip_position,
)
from drake_grasp.enclose.chain import SerialChain
from drake_grasp.enclose.knots import (
    ConvergenceRate,
    KnotResult,
    KnotStatus,
    default_model,
    estimate_convergence,
    plan_knots,
    time_plan,
)
from drake_grasp.enclose.master_slave import (
    GraspPlan,
    finger_clearance,
    plan_clearance,
    plan_grasp,
    solve_ik,
)
from drake_grasp.enclose.momentum import (
    PLANAR,
    SPATIAL,
    MomentumModel,
    finger_momentum,
    finger_momentum_jacobian,
)
from drake_grasp.enclose.planar_finger import PlanarFinger
from drake_grasp.enclose.preshape import Coupling, Preshape, curl, divergence, preshape_jacobian
from drake_grasp.enclose.preshape_fields import (
    FieldGradients,
    HandFluxCurl,
    field_gradients,
    hand_flux_curl,
    preshape_gradients,
)
from drake_grasp.enclose.trajectory import (
    JointTrajectory,
    linear_joint_trajectory,
    min_momentum_trajectory,
    minimum_jerk_trajectory,
)
from drake_grasp.enclose.preshape2d import hook, pinch, planar_hand, unilateral_pinch
from drake_grasp.enclose.preshape3d import (
    HandMotion,
    LimitGrasp,
    capping_rotation,
    classify_limit_grasp,
    cylindrical_grasp,
    fingertip_grasp,
    hand_motion,
    hook_grasp,
)

__all__ = [
    "FINGER_JOINTS", "FINGER_NAMES", "LINK_RADIUS", "TIP_RADIUS", "allegro_finger",
    "fingertip_jacobian", "fingertip_position", "PlanarFinger", "SerialChain",
    "ConvergenceRate", "JointTrajectory", "KnotResult", "KnotStatus", "default_model",
    "estimate_convergence", "linear_joint_trajectory", "min_momentum_trajectory",
    "minimum_jerk_trajectory", "plan_knots", "time_plan", "GraspPlan", "finger_clearance",
    "plan_clearance", "plan_grasp", "solve_ik", "PLANAR", "SPATIAL", "MomentumModel",
    "finger_momentum", "finger_momentum_jacobian", "Coupling", "FieldGradients",
    "HandFluxCurl", "Preshape", "curl", "divergence", "field_gradients", "hand_flux_curl",
    "preshape_gradients", "preshape_jacobian", "hook", "pinch", "planar_hand",
    "unilateral_pinch", "HandMotion", "LimitGrasp", "capping_rotation",
    "classify_limit_grasp", "cylindrical_grasp", "fingertip_grasp", "hand_motion", "hook_grasp",
]

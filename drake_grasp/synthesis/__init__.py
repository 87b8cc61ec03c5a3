"""Grasp synthesis with the Hierarchical Fingertip Space (HFTS, §III).

Data flow: an object mesh -> :func:`fingertip_space` (fingertip units, Eqs. 1–2) ->
:func:`build_hierarchy` (surrogate levels and sibling edges, Eqs. 3–5) ->
:class:`HFTSGraph` (the lazily explored product graph over three fingertips,
Eqs. 6–9), scored with the Ferrari–Canny :func:`epsilon` (§III-C.1); the reachability
table (:func:`load_or_build_table`, Eqs. 10–12, on a numpy Allegro FK) and
:class:`HFTSPlanner` (Alg. 1, Eqs. 13–16; its realisation step, :class:`Realiser`, does the
palm pose, finger refinement, the hand-vs-object/table and finger-crossing checks, screened
cheaply inside the climb with a :class:`DepthGrid`
and the arm map :class:`ArmReach` of the object placement, whose batched numpy iiwa IK
(:class:`ArmChain`) is also the arm check); :class:`RandomContactPlanner` is the benchmark
baseline.
"""

from drake_grasp.synthesis.arm_ik import ArmChain
from drake_grasp.synthesis.arm_reach import ArmReach
from drake_grasp.synthesis.fingertip_space import (
    FingertipSpace,
    fingertip_space,
    logistic_penalty,
    sample_surface,
    surface_curvature,
)
from drake_grasp.synthesis.hfts_graph import FINGERS, HFTSGraph, HFTSNode
from drake_grasp.synthesis.hfts_planner import GraspCandidate, HFTSPlanner, PlannerSettings, SynthesisResult
from drake_grasp.synthesis.hierarchy import Hierarchy, build_hierarchy
from drake_grasp.synthesis.occupancy import DepthGrid
from drake_grasp.synthesis.realise import Realiser
from drake_grasp.synthesis.quality import (
    contact_wrenches,
    epsilon,
    epsilon_exact,
    force_closure,
    tangent_frames,
)
from drake_grasp.synthesis.random_planner import RandomContactPlanner
from drake_grasp.synthesis.reachability import (
    ReachabilityTable,
    build_reachability_table,
    encode_contacts,
    load_or_build_table,
)

__all__ = [
    "ArmChain",
    "ArmReach",
    "DepthGrid",
    "FINGERS",
    "FingertipSpace",
    "GraspCandidate",
    "HFTSPlanner",
    "PlannerSettings",
    "RandomContactPlanner",
    "ReachabilityTable",
    "Realiser",
    "SynthesisResult",
    "build_reachability_table",
    "encode_contacts",
    "load_or_build_table",
    "HFTSGraph",
    "HFTSNode",
    "Hierarchy",
    "build_hierarchy",
    "contact_wrenches",
    "epsilon",
    "epsilon_exact",
    "fingertip_space",
    "force_closure",
    "logistic_penalty",
    "sample_surface",
    "surface_curvature",
    "tangent_frames",
]

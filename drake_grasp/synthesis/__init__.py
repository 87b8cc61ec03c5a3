"""Grasp synthesis with the Hierarchical Fingertip Space (HFTS, §III).

Data flow: an object mesh -> :func:`fingertip_space` (fingertip units, Eqs. 1–2) ->
:func:`build_hierarchy` (surrogate levels and sibling edges, Eqs. 3–5) ->
:class:`HFTSGraph` (the lazily explored product graph over three fingertips,
Eqs. 6–9), scored with the Ferrari–Canny :func:`epsilon` (§III-C.1).
"""

from drake_grasp.synthesis.fingertip_space import (
    FINGERTIP_RADIUS,
    FingertipSpace,
    fingertip_space,
    logistic_penalty,
    sample_surface,
    surface_curvature,
)
from drake_grasp.synthesis.hfts_graph import FINGERS, HFTSGraph, HFTSNode
from drake_grasp.synthesis.hierarchy import Hierarchy, build_hierarchy
from drake_grasp.synthesis.quality import (
    contact_wrenches,
    epsilon,
    epsilon_exact,
    force_closure,
    tangent_frames,
)

__all__ = [
    "FINGERS",
    "FINGERTIP_RADIUS",
    "FingertipSpace",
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

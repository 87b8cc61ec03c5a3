"""What is on the table: graspable objects with a planner surface and convex collision parts.

Object frame: origin at the centre of the bottom face, z up; SI units (m, kg).
"""

from drake_grasp.objects.catalog import (
    JUG_HANDLE_HOLE_CENTRE,
    PAPER_MASSES,
    PAPER_OBJECTS,
    get_object,
    object_names,
)
from drake_grasp.objects.decompose import (
    CollisionError,
    collision_protrusion,
    collision_surface_error,
    convex_decomposition,
    inside_convex_parts,
)
from drake_grasp.objects.mesh_object import GraspObject, load_mesh_object

__all__ = [
    "JUG_HANDLE_HOLE_CENTRE",
    "PAPER_MASSES",
    "PAPER_OBJECTS",
    "CollisionError",
    "GraspObject",
    "collision_protrusion",
    "collision_surface_error",
    "convex_decomposition",
    "get_object",
    "inside_convex_parts",
    "load_mesh_object",
    "object_names",
]

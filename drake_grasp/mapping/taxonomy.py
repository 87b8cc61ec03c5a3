"""The grasp taxonomy of Kang & Ikeuchi Figs. 2–4 as data: the class names and the path of each
from the root of the classification tree.

Fig. 2 splits grasps into volar (the palm touches the object) and non-volar; Fig. 3 splits
non-volar grasps into fingertip grasps (only the fingertips touch; by the number of fingers and
the shape of their contacts: pinch, tripod, disc, prismatic) and composite grasps (more
proximal segments too: lateral pinch, hook, other composites); Fig. 4 splits volar grasps by the
grasp cohesive index (cylindrical vs spherical power grasp) and the thumb's abduction.
"""

from __future__ import annotations

from drake_grasp.errors import UnknownNameError

__all__ = ["GRASP_CLASSES", "TAXONOMY", "is_volar", "taxonomy_path"]

TAXONOMY = {
    "volar": {
        "cylindrical_power": "high cohesive index, thumb abducted",
        "cylindrical_power_adducted": "high cohesive index, thumb adducted",
        "spherical_power": "low cohesive index",
    },
    "nonvolar": {
        "fingertip": {
            "pinch": "thumb and one finger",
            "tripod": "thumb and two fingers around the object",
            "disc": "thumb and three or four fingers around the object",
            "prismatic": "thumb opposing fingers in a row (high cohesive index)",
        },
        "composite": {
            "lateral_pinch": "thumb against the side of the index finger",
            "hook": "fingers hooked, no thumb",
            "composite": "fingertips and proximal segments, thumb opposing",
        },
    },
}
"""Level by level: group -> ... -> class -> what characterises it."""


def _leaves(tree, path=()):
    for key, value in tree.items():
        if isinstance(value, dict):
            yield from _leaves(value, path + (key,))
        else:
            yield key, path + (key,)


_PATHS = dict(_leaves(TAXONOMY))
GRASP_CLASSES = tuple(_PATHS)
"""Every leaf class of :data:`TAXONOMY`."""


def taxonomy_path(grasp_class: str) -> tuple[str, ...]:
    """The groups from the root to ``grasp_class`` (e.g. ``('nonvolar', 'fingertip', 'tripod')``)."""
    if grasp_class not in _PATHS:
        raise UnknownNameError("grasp class", grasp_class, GRASP_CLASSES)
    return _PATHS[grasp_class]


def is_volar(grasp_class: str) -> bool:
    return taxonomy_path(grasp_class)[0] == "volar"

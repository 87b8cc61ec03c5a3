"""The Allegro right hand as every phase sees it: finger order, joint slices, fingertip radius.

Hand joint vectors (16,) use the plant's order: index j0-3, middle j4-7, ring j8-11,
thumb j12-15 (rad). The grasp planners and the adaptation controller use three fingers,
``thumb, index, middle`` (:data:`GRASP_FINGERS`), in that order.
"""

from __future__ import annotations

TIP_RADIUS = 0.012
"""Fingertip sphere radius (m)."""

FINGER_ORDER = ("index", "middle", "ring", "thumb")
"""The fingers in the plant's joint order."""

JOINT_SLICES = {name: slice(4 * i, 4 * i + 4) for i, name in enumerate(FINGER_ORDER)}
"""Finger name -> its four joints in a hand joint vector (16,)."""

GRASP_FINGERS = ("thumb", "index", "middle")
"""The three grasping fingers, in the order of the planners and the adaptation controller."""

GRASP_JOINT_SLICES = tuple(JOINT_SLICES[name] for name in GRASP_FINGERS)
"""Grasp finger index (0 thumb, 1 index, 2 middle) -> its joints in a hand joint vector."""

"""The Allegro right hand as every phase sees it: finger order, joint slices, fingertip radius,
and the published numbers of its chains, palm and actuators (SI units: m, kg, rad).

Hand joint vectors (16,) use the plant's order: index j0-3, middle j4-7, ring j8-11,
thumb j12-15 (rad). The grasp planners and the adaptation controller use three fingers,
``thumb, index, middle`` (:data:`GRASP_FINGERS`), in that order.

Frames (SDF semantics): the hand frame H is ``hand_root`` at the palm base (x out of the
palm, toward which the fingers curl; y from ring to index; z along the straight fingers).
A finger's first link sits at ``base_xyz``, ``base_rpy`` in H (``R = Rz(yaw) Ry(pitch)
Rx(roll)``); link k+1 at ``offsets[k]`` in link k with no rotation; every joint turns its
child link about ``axes[k]`` (child frame); the fingertip frame ``<finger>_tip`` is the
tip-sphere centre at ``offsets[3]`` in the distal link. Joints are ``joint_0`` ...
``joint_15``. The sources of the numbers: ``drake_grasp/models/allegro_right/README.md``.
:mod:`drake_grasp.models.allegro_fk` is the numpy kinematics of these chains and
:mod:`drake_grasp.models.sdf` writes the SDF from them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


@dataclass(frozen=True)
class FingerSpec:
    """One finger's published chain (module docstring for the frames)."""

    name: str
    first_joint: int
    base_xyz: tuple
    base_rpy: tuple
    # joint i+1 offset in link i frame (i = 0..2); last entry = tip centre offset
    offsets: tuple
    axes: tuple
    limits: tuple
    masses: tuple


PI = np.pi
FINGER_LIMITS = ((-0.47, 0.47), (-0.196, 1.61), (-0.174, 1.709), (-0.227, 1.618))
THUMB_LIMITS = ((0.263, 1.396), (-0.105, 1.163), (-0.189, 1.644), (-0.162, 1.719))
FINGER_OFFSETS = ((0, 0, 0.0164), (0, 0, 0.054), (0, 0, 0.0384), (0, 0, 0.0267))
THUMB_OFFSETS = ((-0.027, 0.005, 0.0399), (0, 0, 0.0177), (0, 0, 0.0514), (0, 0, 0.0423))
FINGER_AXES = ((0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0))
THUMB_AXES = ((-1, 0, 0), (0, 0, 1), (0, 1, 0), (0, 1, 0))
FINGER_MASSES = (0.0119, 0.065, 0.0355, 0.0264)
THUMB_MASSES = (0.0176, 0.0119, 0.038, 0.0556)
DEG5 = np.deg2rad(5.0)
FINGERS = (
    FingerSpec("index", 0, (0, 0.0435, 0.093458), (-DEG5, 0, 0), FINGER_OFFSETS, FINGER_AXES, FINGER_LIMITS, FINGER_MASSES),
    FingerSpec("middle", 4, (0, 0, 0.0957), (0, 0, 0), FINGER_OFFSETS, FINGER_AXES, FINGER_LIMITS, FINGER_MASSES),
    FingerSpec("ring", 8, (0, -0.0435, 0.093458), (DEG5, 0, 0), FINGER_OFFSETS, FINGER_AXES, FINGER_LIMITS, FINGER_MASSES),
    FingerSpec("thumb", 12, (-0.0182, 0.019333, 0.049013), (PI, -1.48353, PI / 2), THUMB_OFFSETS, THUMB_AXES, THUMB_LIMITS, THUMB_MASSES),
)
"""The four chains in the plant's order (:data:`FINGER_ORDER`)."""

PALM_MASS = 0.4154  # kg
PALM_BOX = ((0.0408, 0.113, 0.095), (-0.0093, 0, 0.0475))  # (size, centre in H), m
SEGMENT_SECTION = (0.0196, 0.0275)  # m, cross-section of the finger segment boxes
THUMB_BRACKET = (0.03, 0.03, 0.04)  # m, box of the thumb's first link (joint 12 to joint 13)
HAND_EFFORT = 0.7  # N·m
HAND_DAMPING = 0.015  # N·m·s/rad
HAND_VELOCITY = 6.0  # rad/s; not published, a generous bound for the simulated servos
ADAPTER = dict(radius=0.045, length=0.02, mass=0.15)  # flange-to-palm adapter plate (m, kg)

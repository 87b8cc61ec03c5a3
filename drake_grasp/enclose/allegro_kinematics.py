"""Numpy forward kinematics of the right Allegro hand's four fingers.

The working convention (the lead's ``models/allegro_right/allegro_right.sdf`` follows
these numbers; a test compares the two once the SDF exists):

* The **hand frame** H is at the palm base. Fingers extend along +z of H, flexion
  moves the fingertips toward +x of H (the palm side); +y points from ring to index.
* Each finger base is placed in H by ``base_xyz`` and ``base_rpy``
  (``R = Rz(yaw) Ry(pitch) Rx(roll)``, the URDF/SDF and Drake ``RollPitchYaw`` convention):
  index (0, 0.0435, 0.093458) roll −5°, middle (0, 0, 0.0957), ring
  (0, −0.0435, 0.093458) roll +5°, thumb (−0.0182, 0.019333, 0.049013) rpy
  (π, −1.48353, π/2).
* Every joint is revolute. Joint k's origin is a pure translation ``xyz`` in the frame
  of joint k−1 *after* its rotation (joint 0: in the base frame); ``axis`` is in the
  joint's own frame. There are no fixed rotations inside a finger. This is the
  upstream Allegro URDF (SimLab ``allegro_hand_description``) convention:

  ============ ======================= ========= =======================
  finger joint  origin xyz (m)          axis      role
  ============ ======================= ========= =======================
  j0            (0, 0, 0)               +z        abduction
  j1            (0, 0, 0.0164)          +y        proximal flexion
  j2            (0, 0, 0.054)           +y        middle flexion
  j3            (0, 0, 0.0384)          +y        distal flexion
  tip           (0, 0, 0.0267)          —         tip-sphere centre
  thumb j12     (0, 0, 0)               −x        rotation (opposition)
  thumb j13     (−0.027, 0.005, 0.0399) +z        abduction
  thumb j14     (0, 0, 0.0177)          +y        flexion
  thumb j15     (0, 0, 0.0514)          +y        flexion
  thumb tip     (0, 0, 0.0423)          —         tip-sphere centre
  ============ ======================= ========= =======================

* Joint limits (rad): index/middle/ring j0 ±0.47, j1 [−0.196, 1.61], j2 [−0.174, 1.709],
  j3 [−0.227, 1.618]; thumb j12 [0.263, 1.396], j13 [−0.105, 1.163],
  j14 [−0.189, 1.644], j15 [−0.162, 1.719].
* Joint names are ``joint_0`` … ``joint_15`` (index 0–3, middle 4–7, ring 8–11,
  thumb 12–15), as in Drake's ``allegro_hand_description``.

Positions are in metres in the hand frame; Jacobians are ``3 x 4`` (m/rad).
"""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.enclose.chain import SerialChain, rpy_matrix
from drake_grasp.errors import UnknownNameError

FINGER_NAMES = ("index", "middle", "ring", "thumb")

TIP_RADIUS = 0.012  # m, fingertip sphere used for collision checks
LINK_RADIUS = 0.0095  # m, capsule radius of the finger links (links are ~19.6 mm wide)

_FINGER_LIMITS = ((-0.47, 0.47), (-0.196, 1.61), (-0.174, 1.709), (-0.227, 1.618))
_THUMB_LIMITS = ((0.263, 1.396), (-0.105, 1.163), (-0.189, 1.644), (-0.162, 1.719))


def _finger_joints(first: int, limits) -> list[dict]:
    spec = (((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
            ((0.0, 0.0, 0.0164), (0.0, 1.0, 0.0)),
            ((0.0, 0.0, 0.054), (0.0, 1.0, 0.0)),
            ((0.0, 0.0, 0.0384), (0.0, 1.0, 0.0)))
    return [{"name": f"joint_{first + k}", "xyz": xyz, "axis": axis, "limits": limits[k]}
            for k, (xyz, axis) in enumerate(spec)]


FINGER_JOINTS: dict[str, dict] = {
    "index": {"base_xyz": (0.0, 0.0435, 0.093458), "base_rpy": (math.radians(-5.0), 0.0, 0.0),
              "joints": _finger_joints(0, _FINGER_LIMITS), "tip_xyz": (0.0, 0.0, 0.0267)},
    "middle": {"base_xyz": (0.0, 0.0, 0.0957), "base_rpy": (0.0, 0.0, 0.0),
               "joints": _finger_joints(4, _FINGER_LIMITS), "tip_xyz": (0.0, 0.0, 0.0267)},
    "ring": {"base_xyz": (0.0, -0.0435, 0.093458), "base_rpy": (math.radians(5.0), 0.0, 0.0),
             "joints": _finger_joints(8, _FINGER_LIMITS), "tip_xyz": (0.0, 0.0, 0.0267)},
    "thumb": {"base_xyz": (-0.0182, 0.019333, 0.049013), "base_rpy": (math.pi, -1.48353, math.pi / 2),
              "joints": [
                  {"name": "joint_12", "xyz": (0.0, 0.0, 0.0), "axis": (-1.0, 0.0, 0.0),
                   "limits": _THUMB_LIMITS[0]},
                  {"name": "joint_13", "xyz": (-0.027, 0.005, 0.0399), "axis": (0.0, 0.0, 1.0),
                   "limits": _THUMB_LIMITS[1]},
                  {"name": "joint_14", "xyz": (0.0, 0.0, 0.0177), "axis": (0.0, 1.0, 0.0),
                   "limits": _THUMB_LIMITS[2]},
                  {"name": "joint_15", "xyz": (0.0, 0.0, 0.0514), "axis": (0.0, 1.0, 0.0),
                   "limits": _THUMB_LIMITS[3]}],
              "tip_xyz": (0.0, 0.0, 0.0423)},
}

_CHAINS: dict[str, SerialChain] = {}


def allegro_finger(name: str) -> SerialChain:
    """The :class:`SerialChain` of one Allegro finger (``index``, ``middle``, ``ring``, ``thumb``)."""
    if name not in FINGER_JOINTS:
        raise UnknownNameError("Allegro finger", name, FINGER_NAMES)
    if name not in _CHAINS:
        spec = FINGER_JOINTS[name]
        joints = spec["joints"]
        _CHAINS[name] = SerialChain(
            spec["base_xyz"], rpy_matrix(spec["base_rpy"]),
            [j["xyz"] for j in joints], [j["axis"] for j in joints], spec["tip_xyz"],
            [j["limits"][0] for j in joints], [j["limits"][1] for j in joints], name=name)
    return _CHAINS[name]


def fingertip_position(name: str, q) -> np.ndarray:
    """Tip-sphere centre of finger ``name`` at joint angles ``q`` (4,), in the hand frame (m)."""
    chain = allegro_finger(name)
    return chain.point(np.asarray(q, dtype=float))


def fingertip_jacobian(name: str, q) -> np.ndarray:
    """Analytic ``3 x 4`` Jacobian of :func:`fingertip_position` (m/rad)."""
    chain = allegro_finger(name)
    return chain.point_jacobian(np.asarray(q, dtype=float))

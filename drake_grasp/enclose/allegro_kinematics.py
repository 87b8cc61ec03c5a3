"""The right Allegro hand's four fingers as :class:`~drake_grasp.enclose.chain.SerialChain`
models for the enclose planner (positions in m in the hand frame H, Jacobians ``3 x 4``, m/rad).

The numbers are the package's one description of the hand,
:data:`drake_grasp.models.allegro.FINGERS` (frames and sources there). This module only
rearranges them into the chain's convention: joint k's origin is a pure translation in
the frame of joint k−1 *after* its rotation (joint 0 at the finger base, placed by
``base_xyz`` and ``base_rpy``), its axis in its own frame, and the tip-sphere centre a
translation in the distal frame. Joint names are ``joint_0`` … ``joint_15`` (index 0–3,
middle 4–7, ring 8–11, thumb 12–15). ``tests/enclose/test_enclose_allegro_sdf.py``
compares these chains with the SDF the station loads.
"""

from __future__ import annotations

import numpy as np

from drake_grasp.enclose.chain import SerialChain, rpy_matrix
from drake_grasp.errors import UnknownNameError
from drake_grasp.models.allegro import FINGER_ORDER as FINGER_NAMES
from drake_grasp.models.allegro import FINGERS, TIP_RADIUS

__all__ = ["FINGER_JOINTS", "FINGER_NAMES", "LINK_RADIUS", "TIP_RADIUS", "allegro_finger", "fingertip_jacobian",
           "fingertip_position"]

LINK_RADIUS = 0.0095  # m, capsule radius of the finger links (links are ~19.6 mm wide)


def _as_floats(xs) -> tuple:
    return tuple(float(x) for x in xs)


def _chain_spec(spec) -> dict:
    """One finger of :data:`~drake_grasp.models.allegro.FINGERS` in the chain's convention."""
    origins = [(0.0, 0.0, 0.0)] + [_as_floats(o) for o in spec.offsets[:3]]
    joints = [{"name": f"joint_{spec.first_joint + k}", "xyz": origins[k], "axis": _as_floats(spec.axes[k]),
               "limits": spec.limits[k]} for k in range(4)]
    return {"base_xyz": _as_floats(spec.base_xyz), "base_rpy": _as_floats(spec.base_rpy), "joints": joints,
            "tip_xyz": _as_floats(spec.offsets[3])}


FINGER_JOINTS: dict[str, dict] = {spec.name: _chain_spec(spec) for spec in FINGERS}
"""Finger name -> ``base_xyz``, ``base_rpy``, ``tip_xyz`` and its ``joints`` (name, ``xyz``, ``axis``, ``limits``)."""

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

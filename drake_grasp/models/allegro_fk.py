"""Vectorised forward kinematics of the Allegro fingers in the hand frame H (numpy only).

The one numpy FK and Jacobian of the hand, built from the chains of
:data:`drake_grasp.models.allegro.FINGERS` (the numbers the SDF is written from, so this
chain and the plant agree by construction; ``tests/models/test_allegro_fk.py`` checks it
against the plant). Frames: :mod:`drake_grasp.models.allegro`.

Fingertip **pad direction** d: the unit vector along which the tip centre moves when
the distal joint flexes, ``axis_3 × z_3`` in H (it is +x of the distal link for every
finger, thumb included, since all distal axes are +y). It is the direction the pad
faces: a contact on an object with outward normal n is made with the sphere point
c + r d, and a well-placed fingertip has d ≈ -n.

Batched functions over three fingers (:func:`fingers_state`, :func:`hand_q_from_fingers`)
use :data:`~drake_grasp.models.allegro.GRASP_FINGERS` order (thumb, index, middle); the
ring finger then stays at :data:`RING_OPEN`. Hand joint vectors (16,) use the plant's
order (:data:`~drake_grasp.models.allegro.JOINT_SLICES`).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.models.allegro import FINGERS, GRASP_FINGERS, JOINT_SLICES

__all__ = ["RING_OPEN", "Finger", "allegro_fingers", "axis_rotations", "cross", "finger_chain", "finger_fk",
           "finger_jacobian", "finger_link_points", "finger_state", "fingers_state", "hand_q_from_fingers"]

RING_OPEN = np.zeros(4)  # rad; the straight ring finger of the three-finger grasps


@dataclasses.dataclass(frozen=True)
class Finger:
    """One finger's chain: base pose in H, joint offsets and axes, limits (rad)."""

    name: str
    R_base: np.ndarray  # (3, 3) rotation of link 0 in H
    p_base: np.ndarray  # (3,) m
    offsets: np.ndarray  # (4, 3) m: joint k+1 (k < 3) / tip centre (k = 3) in link k
    axes: np.ndarray  # (4, 3) unit joint axes in the child link frames
    lower: np.ndarray  # (4,) rad
    upper: np.ndarray  # (4,) rad


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """SDF roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@functools.lru_cache(maxsize=1)
def allegro_fingers() -> dict[str, Finger]:
    """The four finger chains keyed by name, in the plant's order (built once)."""
    out = {}
    for spec in FINGERS:
        out[spec.name] = Finger(
            name=spec.name,
            R_base=_rpy(*spec.base_rpy),
            p_base=np.asarray(spec.base_xyz, float),
            offsets=np.asarray(spec.offsets, float),
            axes=np.asarray(spec.axes, float),
            lower=np.array([lo for lo, _ in spec.limits], float),
            upper=np.array([hi for _, hi in spec.limits], float),
        )
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the last axis; several times faster than ``np.cross`` on small arrays."""
    a, b = np.asarray(a), np.asarray(b)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def axis_rotations(axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rodrigues: (N, 3, 3) rotations by angles q (N,) about one unit axis."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def finger_chain(finger: Finger, q: np.ndarray):
    """The chain at (N, 4) joint angles q (rad), unchecked: the four link rotations in H
    (each (N, 3, 3)), the four joint origins in H (each (N, 3), m) and the tip centre (N, 3)."""
    n = len(q)
    R = np.broadcast_to(finger.R_base, (n, 3, 3))
    p = np.broadcast_to(finger.p_base, (n, 3))
    rotations, origins = [], []
    for k in range(4):
        origins.append(p)
        R = R @ axis_rotations(finger.axes[k], q[:, k])
        rotations.append(R)
        p = p + R @ finger.offsets[k]
    return rotations, origins, p


def _check_q(q, name: str) -> tuple[np.ndarray, bool]:
    q = np.asarray(q, float)
    single = q.ndim == 1
    q = np.atleast_2d(q)
    if q.shape[1] != 4 or q.ndim != 2:
        raise InvalidInputError(f"{name} joint angles must have shape (4,) or (N, 4); got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidInputError(f"{name} joint angles must be finite")
    return q, single


def finger_fk(name: str, q) -> tuple[np.ndarray, np.ndarray]:
    """Fingertip sphere centre (m) and pad direction in H for joint angles q (rad).

    Args:
        name: ``thumb``, ``index``, ``middle`` or ``ring``.
        q: (4,) or (N, 4) joint angles of that finger (rad).

    Returns:
        centres (N, 3) and unit pad directions (N, 3) (or (3,) each for a single q).
    """
    finger = _finger(name)
    q, single = _check_q(q, name)
    rotations, _, tip = finger_chain(finger, q)
    pad = rotations[3] @ np.cross(finger.axes[3], [0.0, 0.0, 1.0])
    return (tip[0], pad[0]) if single else (tip, pad)


def finger_jacobian(name: str, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fingertip centre, pad direction and the (N, 3, 4) translational Jacobian d centre / d q (m/rad)."""
    tip, pad, jac, _ = finger_state(name, q)
    return tip, pad, jac


def finger_state(name: str, q):
    """Like :func:`finger_jacobian`, plus the (N, 4, 3) joint axes in H (rad-free unit vectors)."""
    finger = _finger(name)
    q, single = _check_q(q, name)
    rotations, origins, tip = finger_chain(finger, q)
    axes = np.stack([rotations[k] @ finger.axes[k] for k in range(4)], axis=1)
    jac = np.stack([cross(axes[:, k], tip - origins[k]) for k in range(4)], axis=2)
    pad = rotations[3] @ np.cross(finger.axes[3], [0.0, 0.0, 1.0])
    return (tip[0], pad[0], jac[0], axes[0]) if single else (tip, pad, jac, axes)


@functools.lru_cache(maxsize=1)
def _stacked():
    """The thumb, index and middle chains stacked on a (finger, joint) axis (for :func:`fingers_state`):
    base rotations (3, 3, 3), base positions (3, 3), link offsets (3, 4, 3, 1), joint axes (3, 4, 3, 1),
    their cross-product matrices K and K² (3, 4, 3, 3) and the pad directions of the distal links (3, 3, 1)."""
    fs = [allegro_fingers()[f] for f in GRASP_FINGERS]
    ax = np.stack([f.axes for f in fs])  # (finger, joint, 3)
    K = np.zeros((3, 4, 3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -ax[..., 2], ax[..., 1], -ax[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = ax[..., 2], -ax[..., 1], ax[..., 0]
    return (np.stack([f.R_base for f in fs]), np.stack([f.p_base for f in fs]),
            np.stack([f.offsets for f in fs])[..., None], ax[..., None], K, K @ K,
            np.stack([np.cross(f.axes[3], [0.0, 0.0, 1.0]) for f in fs])[..., None])


def fingers_state(q12: np.ndarray):
    """:func:`finger_state` of thumb, index and middle at once, batched over configurations.

    All twelve joint rotations (Rodrigues) in one pass, the four link rotations by four
    matrix products, the joint origins by one cumulative sum (few numpy calls: this runs
    inside the realisation's Gauss–Newton loops).

    Args:
        q12: (…, 12) rad, thumb/index/middle (4 each), not checked (internal, hot loop).

    Returns:
        centres (…, 3, 3), pads (…, 3, 3), Jacobians (…, 3, 3, 4) (m/rad) and joint axes in H
        (…, 3, 4, 3), the finger axis second to last but one.
    """
    R_base, p_base, offsets, axes0, K, KK, pad_local = _stacked()
    q = np.asarray(q12, float).reshape(q12.shape[:-1] + (3, 4))
    s, c = np.sin(q)[..., None, None], np.cos(q)[..., None, None]
    Rj = np.eye(3) + s * K + (1 - c) * KK  # (…, 3, 4, 3, 3): joint k's rotation about its axis
    R1 = R_base @ Rj[..., 0, :, :]
    R2 = R1 @ Rj[..., 1, :, :]
    R3 = R2 @ Rj[..., 2, :, :]
    R4 = R3 @ Rj[..., 3, :, :]
    Rs = np.stack([R1, R2, R3, R4], axis=-3)  # (…, 3, 4, 3, 3) link rotations in H
    axes = (Rs @ axes0)[..., 0]  # (…, 3, 4, 3)
    links = (Rs @ offsets)[..., 0]
    start = np.broadcast_to(p_base[:, None, :], links.shape[:-2] + (1, 3))
    points = np.cumsum(np.concatenate([start, links], axis=-2), axis=-2)  # joint origins, then the tip
    tip = points[..., 4, :]
    jac = np.swapaxes(cross(axes, tip[..., None, :] - points[..., :4, :]), -1, -2)
    pad = (R4 @ pad_local)[..., 0]
    return tip, pad, jac, axes


def finger_link_points(finger: Finger, q: np.ndarray) -> np.ndarray:
    """(N, 6, 3) joint origins 1–3 and segment midpoints of one finger in H (m) at (N, 4) q (rad)."""
    _, origins, tip = finger_chain(finger, q)
    o1, o2, o3 = origins[1], origins[2], origins[3]
    return np.stack([o1, o2, o3, (o1 + o2) / 2, (o2 + o3) / 2, (o3 + tip) / 2], axis=1)


def hand_q_from_fingers(q_fingers, ring=RING_OPEN) -> np.ndarray:
    """A 16-joint Allegro vector from (…, 12) angles ordered thumb, index, middle (4 each)."""
    q_fingers = np.asarray(q_fingers, float)
    out = np.zeros(q_fingers.shape[:-1] + (16,))
    for k, name in enumerate(GRASP_FINGERS):
        out[..., JOINT_SLICES[name]] = q_fingers[..., 4 * k:4 * k + 4]
    out[..., JOINT_SLICES["ring"]] = ring
    return out


def _finger(name: str) -> Finger:
    fingers = allegro_fingers()
    if name not in fingers:
        raise UnknownNameError("finger", name, fingers)
    return fingers[name]

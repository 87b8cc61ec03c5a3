"""The human hand model: glove joint angles ↔ 21 MediaPipe-order keypoints, and the finger
segments and palm as capsules for contact detection (numpy only; SI units: m, rad).

Segment lengths are Buchholz et al. (1992) ratios to the hand length L (wrist crease to the
middle fingertip); joint ranges are the AAOS active ranges; the palm layout, finger radii and
the thumb's axes are our estimates. Sources and numbers: ``drake_grasp/mapping/README.md``.

Hand frame H (the Allegro hand frame's convention, so the mapping needs no re-labelling):
origin at the wrist keypoint 0, z toward the middle-finger MCP (keypoint 9), x out of the palm
(the side toward which the fingers curl), y = z × x (toward the thumb for a right hand, toward
the little finger for a left hand). A left hand is the mirror image (y → −y) of the right.

Glove vector (20,) rad, five fingers of four angles each, :data:`GLOVE_NAMES` order: thumb
(CMC palmar abduction, CMC flexion, MCP, IP), then index, middle, ring, little (MCP abduction,
MCP, PIP, DIP flexion). Keypoints (…, 21, 3): MediaPipe hand-landmark order (0 wrist; thumb
1–4 CMC, MCP, IP, tip; index 5–8 MCP, PIP, DIP, tip; middle 9–12; ring 13–16; little 17–20).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from drake_grasp.errors import InvalidInputError

FINGER_NAMES = ("thumb", "index", "middle", "ring", "little")
GLOVE_NAMES = tuple(f"{f}_{j}" for f, js in zip(FINGER_NAMES, [("cmc_abd", "cmc_flex", "mcp", "ip")]
                                                 + [("mcp_abd", "mcp", "pip", "dip")] * 4) for j in js)
FINGER_KEYPOINTS = {name: tuple(range(1 + 4 * i, 5 + 4 * i)) for i, name in enumerate(FINGER_NAMES)}
"""Finger -> its four keypoints (base, two joints, tip) in MediaPipe order."""
TIP_KEYPOINTS = (4, 8, 12, 16, 20)
DEFAULT_HAND_LENGTH = 0.19  # m; adult hand length (wrist crease to middle tip), README

# Buchholz et al. 1992, Table 2: segment length / hand length. Thumb: metacarpal, proximal,
# distal; fingers: proximal, middle, distal phalanx (their metacarpals below).
SEGMENT_RATIOS = {
    "thumb": (0.251, 0.196, 0.158),
    "index": (0.265, 0.143, 0.097),
    "middle": (0.277, 0.170, 0.108),
    "ring": (0.259, 0.165, 0.107),
    "little": (0.206, 0.117, 0.093),
}
METACARPAL_RATIOS = {"index": 0.374, "middle": 0.373, "ring": 0.336, "little": 0.295}  # Buchholz 1992
# Our palm layout (README): finger CMC positions (y, z) / L and metacarpal directions (deg from z,
# toward +y), chosen so that the MCP row spans the palm breadth of about 0.45 L.
CMC_YZ = {"index": (0.060, 0.060), "middle": (0.0, 0.060), "ring": (-0.020, 0.060), "little": (-0.050, 0.060)}
METACARPAL_DEG = {"index": 14.0, "middle": 0.0, "ring": -7.0, "little": -16.0}
THUMB_CMC = (0.0, 0.10, 0.09)  # x, y, z / L
THUMB_BASE_DEG = 45.0  # rest direction of the thumb metacarpal in the palm plane, from z toward +y
THUMB_PAD_DEG = 30.0  # tilt of the thumb's MCP/IP flexion axis toward the palm (pronation), ours

# Active ranges (rad), AAOS 1965 (README); abduction ranges from Hume et al. 1990.
_D = np.deg2rad
THUMB_RANGES = ((_D(0), _D(70)), (_D(-15), _D(50)), (_D(0), _D(50)), (_D(-10), _D(80)))
FINGER_RANGES = ((_D(-20), _D(20)), (_D(-20), _D(90)), (_D(0), _D(100)), (_D(0), _D(90)))

FINGER_RADII = {"thumb": (0.012, 0.0105, 0.0095), "index": (0.0100, 0.0090, 0.0080),
                "middle": (0.0100, 0.0090, 0.0080), "ring": (0.0095, 0.0085, 0.0078),
                "little": (0.0085, 0.0078, 0.0072)}
"""Capsule radii (m) of each finger's three segments (proximal to distal)."""
PALM_RADIUS = 0.012  # m, half the palm thickness at the metacarpals (README)
SEGMENT_NAMES = tuple(f"{f}_{k}" for f in FINGER_NAMES for k in range(3)) + ("palm",)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def _axis_rotation(axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(…, 3, 3) Rodrigues rotations by angles q (…) about one unit axis."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(q)[..., None, None], np.cos(q)[..., None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


@dataclasses.dataclass(frozen=True)
class Chain:
    """One finger: base point and rotation in H, four joint axes (local), link lengths after each joint."""

    name: str
    p0: np.ndarray
    R0: np.ndarray
    axes: np.ndarray  # (4, 3)
    lengths: np.ndarray  # (4,) m; link along local z after joint k
    lower: np.ndarray
    upper: np.ndarray


@functools.lru_cache(maxsize=16)
def hand_chains(length: float = DEFAULT_HAND_LENGTH) -> tuple[Chain, ...]:
    """The five chains (thumb first) of a right hand of hand length ``length`` (m)."""
    if not (isinstance(length, (int, float)) and 0.10 <= length <= 0.30):
        raise InvalidInputError(f"hand length must be in [0.10, 0.30] m; got {length!r}")
    L = float(length)
    t = _D(THUMB_PAD_DEG)
    pad_axis = np.array([np.cos(t), np.sin(t), 0.0])
    thumb = Chain("thumb", L * np.array(THUMB_CMC), _rx(np.array(-_D(THUMB_BASE_DEG))),
                  np.array([[0, 1, 0], [1, 0, 0], pad_axis, pad_axis], float),
                  L * np.array((0.0,) + SEGMENT_RATIOS["thumb"]),
                  np.array([r[0] for r in THUMB_RANGES]), np.array([r[1] for r in THUMB_RANGES]))
    chains = [thumb]
    for name in FINGER_NAMES[1:]:
        # the metacarpals fan out; the straight, unabducted fingers are parallel to z
        cmc = L * np.array((0.0,) + CMC_YZ[name])
        mcp = cmc + _rx(np.array(-_D(METACARPAL_DEG[name]))) @ np.array([0, 0, L * METACARPAL_RATIOS[name]])
        chains.append(Chain(name, mcp, np.eye(3), np.array([[1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0]], float),
                            L * np.array((0.0,) + SEGMENT_RATIOS[name]),
                            np.array([r[0] for r in FINGER_RANGES]), np.array([r[1] for r in FINGER_RANGES])))
    return tuple(chains)


def glove_limits(length: float = DEFAULT_HAND_LENGTH) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) glove angle limits (20,) rad."""
    ch = hand_chains(length)
    return np.concatenate([c.lower for c in ch]), np.concatenate([c.upper for c in ch])


def chain_points(chain: Chain, q: np.ndarray) -> np.ndarray:
    """(…, 4, 3) base, two joints and tip of one chain in H at angles q (…, 4) rad."""
    R = np.broadcast_to(chain.R0, q.shape[:-1] + (3, 3))
    p = np.broadcast_to(chain.p0, q.shape[:-1] + (3,))
    pts = [p]
    for k in range(4):
        R = R @ _axis_rotation(chain.axes[k], q[..., k])
        if chain.lengths[k] > 0:
            p = p + R[..., :, 2] * chain.lengths[k]
            pts.append(p)
    return np.stack(pts, axis=-2)


def _check_glove(glove) -> np.ndarray:
    glove = np.asarray(glove, float)
    if glove.shape[-1:] != (20,):
        raise InvalidInputError(f"glove angles must have shape (..., 20); got {glove.shape}")
    return glove


def keypoints_in_hand(glove, *, length: float = DEFAULT_HAND_LENGTH, hand: str = "right") -> np.ndarray:
    """(…, 21, 3) keypoints in H (m) for glove angles (…, 20) rad."""
    glove = _check_glove(glove)
    out = np.zeros(glove.shape[:-1] + (21, 3))
    for i, chain in enumerate(hand_chains(length)):
        out[..., 1 + 4 * i:5 + 4 * i, :] = chain_points(chain, glove[..., 4 * i:4 * i + 4])
    if hand == "left":
        out[..., 1] *= -1.0
    elif hand != "right":
        raise InvalidInputError(f"hand must be 'right' or 'left'; got {hand!r}")
    return out


def forward_keypoints(glove, X_WH, *, length: float = DEFAULT_HAND_LENGTH, hand: str = "right") -> np.ndarray:
    """Keypoints in the world (…, 21, 3) m from glove angles (…, 20) rad and wrist poses X_WH (…, 4, 4)."""
    kp = keypoints_in_hand(glove, length=length, hand=hand)
    X = np.asarray(X_WH, float)
    return kp @ np.swapaxes(X[..., :3, :3], -1, -2) + X[..., None, :3, 3]


def hand_frame(keypoints, *, hand: str = "right") -> np.ndarray:
    """(…, 4, 4) X_WH from keypoints (…, 21, 3): z wrist → middle MCP, x the palm normal."""
    kp = np.asarray(keypoints, float)
    z = kp[..., 9, :] - kp[..., 0, :]
    z = z / np.linalg.norm(z, axis=-1, keepdims=True)
    across = kp[..., 5, :] - kp[..., 17, :]  # little → index MCP
    if hand == "left":
        across = -across
    x = np.cross(across, z)
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    X = np.zeros(kp.shape[:-2] + (4, 4))
    X[..., :3, 0], X[..., :3, 1], X[..., :3, 2], X[..., :3, 3] = x, y, z, kp[..., 0, :]
    X[..., 3, 3] = 1.0
    return X


def estimate_hand_length(keypoints) -> float:
    """Hand length (m) from the median middle-finger bone lengths of keypoints (T, 21, 3) (NaN frames skipped)."""
    kp = np.asarray(keypoints, float)
    bones = np.linalg.norm(np.diff(kp[:, 9:13], axis=1), axis=-1).sum(axis=1)
    bones = bones[np.isfinite(bones)]
    if not len(bones):
        raise InvalidInputError("keypoints: no frame with a finite middle finger to estimate the hand length")
    length = float(np.median(bones)) / sum(SEGMENT_RATIOS["middle"])
    return float(np.clip(length, 0.10, 0.30))

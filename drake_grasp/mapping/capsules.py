"""The hand as capsules for contact detection: three segments per finger and the palm.

Each capsule is a segment a–b with a radius (m); the palm is a set of spheres (capsules with
a = b) on the palm polygon wrist–thumb CMC–index MCP–little MCP, their radius half the palm's
thickness. Capsules are built from keypoints alone, so they work for
keypoint-only demonstrations as well as glove ones. The distal capsule ends one radius short of
the tip keypoint (MediaPipe's tip landmark is the end of the finger, not a joint centre).
"""

from __future__ import annotations

import functools

import numpy as np

from drake_grasp.mapping.hand_model import FINGER_KEYPOINTS, FINGER_NAMES, FINGER_RADII, PALM_RADIUS

__all__ = ["CAPSULE_FINGER", "CAPSULE_SEGMENT", "PAD_FRACTION", "capsule_names", "hand_capsules", "pad_capsules"]

_PALM_GRID = 4  # palm spheres per triangle edge
PAD_FRACTION = 0.8
"""Contact span of a proximal or middle segment, from its proximal joint: the last fifth is the
joint it shares with the next segment, where a fingertip grasp's middle phalanx comes near the
surface without bearing a contact."""


@functools.lru_cache(maxsize=1)
def _palm_weights() -> np.ndarray:
    """(P, 21) barycentric weights of the palm spheres over the keypoints."""
    tris = [(0, 5, 17), (0, 1, 5), (5, 9, 17)]
    rows = []
    g = _PALM_GRID
    for a, b, c in tris:
        for i in range(g + 1):
            for j in range(g + 1 - i):
                w = np.zeros(21)
                u, v = (i + 0.5) / (g + 1.5), (j + 0.5) / (g + 1.5)
                w[a] += 1 - u - v
                w[b] += u
                w[c] += v
                rows.append(w)
    return np.unique(np.round(np.array(rows), 6), axis=0)


@functools.lru_cache(maxsize=1)
def capsule_names() -> tuple[str, ...]:
    """Per capsule: ``<finger>_<k>`` (k = 0 proximal … 2 distal) or ``palm``."""
    return tuple(f"{f}_{k}" for f in FINGER_NAMES for k in range(3)) + ("palm",) * len(_palm_weights())


CAPSULE_FINGER = np.array([i for i in range(5) for _ in range(3)] + [5] * len(_palm_weights()))
"""Per capsule: finger index 0 thumb … 4 little, 5 palm."""
CAPSULE_SEGMENT = np.array([k for _ in range(5) for k in range(3)] + [-1] * len(_palm_weights()))
"""Per capsule: segment 0 proximal, 1 middle, 2 distal; −1 palm."""


def hand_capsules(keypoints) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Capsules of the hand at keypoints (…, 21, 3) m.

    Returns:
        a (…, C, 3), b (…, C, 3) segment ends (m) and radii (C,) m, in :func:`capsule_names` order.
    """
    kp = np.asarray(keypoints, float)
    a, b, r = [], [], []
    for name in FINGER_NAMES:
        idx = FINGER_KEYPOINTS[name]
        for k in range(3):
            p, q = kp[..., idx[k], :], kp[..., idx[k + 1], :]
            if k == 2:
                u = q - p
                q = q - FINGER_RADII[name][k] * u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-9)
            a.append(p)
            b.append(q)
            r.append(FINGER_RADII[name][k])
    palm = np.einsum("pk,...kj->...pj", _palm_weights(), kp)
    a = np.concatenate([np.stack(a, axis=-2), palm], axis=-2)
    b = np.concatenate([np.stack(b, axis=-2), palm], axis=-2)
    return a, b, np.array(r + [PALM_RADIUS] * len(_palm_weights()))


def pad_capsules(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The contact spans of capsules (…, C, 3): proximal and middle segments shortened to
    :data:`PAD_FRACTION`, distal segments and the palm unchanged."""
    short = (CAPSULE_SEGMENT == 0) | (CAPSULE_SEGMENT == 1)
    b = b.copy()
    b[..., short, :] = a[..., short, :] + PAD_FRACTION * (b[..., short, :] - a[..., short, :])
    return a, b

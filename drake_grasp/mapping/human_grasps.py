"""Grasp configurations of the human hand model on an object, for generated demonstrations.

Two constructions, both in the object frame O:

* :func:`wrap_fingers`: the hand placed at X_OH, each listed finger flexed joint by joint
  (proximal first) until that joint's distal segments touch the surface — the wrapping
  behaviour of Kang & Ikeuchi §IV.E.3 applied to the human model;
* :func:`fit_contacts`: hand pose and finger angles fitted (scipy least squares) so that given
  capsules touch given surface points, the other capsules kept clear of the surface.

:func:`contact_distances` reports every capsule's signed distance, which the generator checks
against the intended contact set.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from drake_grasp.errors import PlanningError
from drake_grasp.mapping.capsules import hand_capsules, pad_capsules
from drake_grasp.mapping.hand_model import FINGER_NAMES, glove_limits, keypoints_in_hand

__all__ = ["contact_distances", "fit_contacts", "oppose_thumb", "pose_from_axes", "pull_until_contact", "wrap_fingers"]

STEP = np.deg2rad(1.0)


def pose_from_axes(x_O, z_O, p_H, c_O) -> np.ndarray:
    """X_OH with the palm normal x_H along ``x_O``, the fingers z_H along ``z_O`` (orthogonalised)
    and the hand-frame point ``p_H`` (m) at the object point ``c_O`` (m)."""
    x = np.asarray(x_O, float) / np.linalg.norm(x_O)
    z = np.asarray(z_O, float) - np.dot(z_O, x) * x
    z /= np.linalg.norm(z)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = np.asarray(c_O, float) - X[:3, :3] @ np.asarray(p_H, float)
    return X


def _capsules_O(glove, X_OH, length, hand):
    kp = keypoints_in_hand(glove, length=length, hand=hand) @ X_OH[:3, :3].T + X_OH[:3, 3]
    return hand_capsules(kp)


def contact_distances(surface, glove, X_OH, *, length: float, hand: str = "right") -> np.ndarray:
    """Signed distance (m) of every capsule's contact span (capsule_names order) to the surface."""
    a, b, r = _capsules_O(glove, X_OH, length, hand)
    return surface.capsule_distance(*pad_capsules(a, b), r)[0]


def wrap_fingers(surface, glove, X_OH, fingers, *, length: float, hand: str = "right",
                 thumb_abduction: bool = True) -> np.ndarray:
    """Glove angles after flexing each of ``fingers`` (names) joint by joint until contact.

    Joints 1–3 of each finger (MCP, PIP, DIP flexion) are flexed in 1° steps, proximal first;
    joint k stops when a segment it moves touches (signed distance ≤ 0), and the contact is
    refined by bisection. The thumb starts with its palmar abduction (joint 0), then CMC
    flexion, MCP and IP; its metacarpal lies in the thenar eminence, which conforms to the
    object (it counts as palm), so only its two phalanges stop it; with ``thumb_abduction``
    False the thumb keeps its preshape abduction. The finger abductions keep their preshape
    values.
    """
    g = np.array(glove, float)
    lo, hi = glove_limits(length)
    for name in fingers:
        f = FINGER_NAMES.index(name)
        for k in ((0, 1, 2, 3) if f == 0 and thumb_abduction else (1, 2, 3)):
            j = 4 * f + k
            moved = slice(3 * f + max(k - 1, 0 if f else 1), 3 * f + 3)  # the segments joint k moves

            def touching(angle):
                trial = g.copy()
                trial[j] = angle
                a, b, r = _capsules_O(trial, X_OH, length, hand)
                return surface.capsule_distance(a, b, r)[0][moved].min() <= 0.0

            if touching(g[j]):
                continue
            angle = g[j]
            while angle < hi[j] and not touching(min(angle + STEP, hi[j])):
                angle = min(angle + STEP, hi[j])
            if angle < hi[j]:
                a, b = angle, min(angle + STEP, hi[j])
                for _ in range(8):
                    m = 0.5 * (a + b)
                    a, b = (a, m) if touching(m) else (m, b)
                angle = b
            g[j] = angle
    return g


def fit_contacts(surface, glove, X_OH, targets, *, length: float, hand: str = "right", clearance: float = 0.012,
                 free_fingers=None, fixed_pose: bool = False) -> tuple[np.ndarray, np.ndarray, float]:
    """Hand pose and finger angles putting capsules on surface points.

    Args:
        targets: ``[(capsule index, s in [0, 1] along it, c_O (3,), n_O (3,))]``: the capsule
            point at s goes to c_O + radius · n_O (it then touches c_O from outside).
        free_fingers: names of the fingers whose angles are fitted (default: the targets').
        clearance: the other capsules are pushed at least this far (m) from the surface
            (not the thumb metacarpal: it lies in the thenar eminence, which conforms).
        fixed_pose: keep X_OH; fit the finger angles only.

    Returns:
        glove (20,), X_OH (4, 4) and the largest target error (m).

    Raises:
        PlanningError: a target is missed by more than 3 mm.
    """
    g0, lo, hi = np.array(glove, float), *glove_limits(length)
    caps = [t[0] for t in targets]
    if free_fingers is None:
        free_fingers = sorted({c // 3 for c in caps if c < 15})
    else:
        free_fingers = [FINGER_NAMES.index(f) for f in free_fingers]
    idx = np.array([4 * f + k for f in free_fingers for k in range(4)], int)
    others = np.array([c for c in range(1, 15) if c not in caps], int)
    # segments of a touching finger only stay out of the surface; other fingers keep ``clearance``
    margin = np.where(np.isin(others // 3, [c // 3 for c in caps]), 0.006, clearance)

    def unpack(x):
        g = g0.copy()
        g[idx] = np.clip(x[6:], lo[idx], hi[idx])
        X = X_OH.copy()
        if fixed_pose:
            return g, X
        X[:3, :3] = Rotation.from_rotvec(x[:3]).as_matrix() @ X_OH[:3, :3]
        X[:3, 3] = X_OH[:3, 3] + x[3:6]
        return g, X

    def residual(x):
        g, X = unpack(x)
        a, b, r = _capsules_O(g, X, length, hand)
        res = []
        for c, s, p, n in targets:
            res.append(10.0 * ((a[c] + s * (b[c] - a[c])) - (np.asarray(p) + (r[c] - 0.001) * np.asarray(n))))
        sd = surface.capsule_distance(*pad_capsules(a, b), r)[0]
        res.append(3.0 * np.maximum(0.0, margin * scale[0] - sd[others]))
        res.append(3.0 * np.maximum(0.0, -sd[15:]))  # the palm stays out of the object
        res.append(0.01 * (g[idx] - g0[idx]))
        return np.concatenate([np.ravel(v) for v in res])

    x = np.concatenate([np.zeros(6), g0[idx]])
    scale = [0.0]
    for scale[0] in (0.0, 1.0):  # reach the targets first, then clear the other segments
        x = least_squares(residual, x, method="trf", diff_step=1e-4, max_nfev=400).x
    g, X = unpack(x)
    a, b, r = _capsules_O(g, X, length, hand)
    err = max(float(np.linalg.norm((a[c] + s * (b[c] - a[c])) - (np.asarray(p) + (r[c] - 0.001) * np.asarray(n))))
              for c, s, p, n in targets)
    if err > 0.003:
        raise PlanningError(f"human fingertip fit missed a target by {1000 * err:.1f} mm")
    return g, X, err


def oppose_thumb(surface, glove, X_OH, *, length: float, hand: str = "right", min_abduction_deg: float = 30.0,
                 steps: int = 9) -> np.ndarray:
    """Glove angles with the thumb abducted and its tip on the surface: of a grid over the thumb's
    four joints (abduction at least ``min_abduction_deg``), the configuration whose distal segment
    touches (−2 mm ≤ signed distance ≤ 0) with the proximal phalanx outside, most abducted first.

    Raises:
        PlanningError: no grid configuration touches.
    """
    lo, hi = glove_limits(length)
    axes = [np.linspace(max(lo[0], np.deg2rad(min_abduction_deg)), hi[0], steps)]
    axes += [np.linspace(lo[k], hi[k], steps) for k in (1, 2, 3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 4)
    g = np.tile(np.asarray(glove, float), (len(grid), 1))
    g[:, 0:4] = grid
    kp = keypoints_in_hand(g, length=length, hand=hand) @ X_OH[:3, :3].T + X_OH[:3, 3]
    a, b, r = hand_capsules(kp)
    sd = surface.capsule_distance(a[:, 1:3], b[:, 1:3], r[1:3])[0]
    ok = (sd[:, 1] <= 0.0) & (sd[:, 1] >= -0.002) & (sd[:, 0] >= 0.0)
    if not ok.any():
        raise PlanningError("no abducted thumb configuration touches the object")
    best = np.flatnonzero(ok)[np.lexsort((sd[ok, 1], -grid[ok, 0]))[0]]
    return g[best]


def pull_until_contact(surface, glove, X_OH, direction_O, fingers, *, length: float, hand: str = "right",
                       travel: float = 0.05) -> np.ndarray:
    """X_OH translated along ``direction_O`` (at most ``travel`` m, bisection to 0.1 mm) until a
    segment of one of ``fingers`` touches: a hooked hand pulled onto a handle.

    Raises:
        PlanningError: nothing touches within ``travel``.
    """
    u = np.asarray(direction_O, float) / np.linalg.norm(direction_O)
    rows = np.concatenate([np.arange(3 * FINGER_NAMES.index(f), 3 * FINGER_NAMES.index(f) + 3) for f in fingers])

    def gap(t):
        X = X_OH.copy()
        X[:3, 3] += t * u
        a, b, r = _capsules_O(glove, X, length, hand)
        return surface.capsule_distance(a, b, r)[0][rows].min()

    if gap(travel) > 0.0:
        raise PlanningError(f"the hooked fingers touch nothing within {travel} m")
    lo, hi = 0.0, travel
    while hi - lo > 1e-4:
        m = 0.5 * (lo + hi)
        lo, hi = (m, hi) if gap(m) > 0.0 else (lo, m)
    X = X_OH.copy()
    X[:3, 3] += hi * u
    return X

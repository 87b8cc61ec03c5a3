"""From three object contacts and a table configuration to a hand pose that realises them.

* :func:`kabsch` — the palm pose X_OH (object frame O, hand frame H = ``hand_root``)
  that best aligns the table's fingertip centres c_f (in H) onto the targets
  t_f = p_f + r n_f (in O), the least-squares rigid fit (Kabsch/Umeyama, no scaling).
* :func:`refine_fingers` — the "local optimisation of the joint configuration" that
  Alg. 1 needs when R ≠ 0 (HFTS §III-C, after Alg. 1): per finger, a damped Gauss–Newton
  on its four joints (within limits) that puts the sphere centre exactly on t_f (in H)
  and, with the remaining freedom, turns the pad towards −n_f (weight ``pad_weight`` m).
  A centre on t_f means the sphere touches the surface at p_f with normal n_f.
* :func:`refine_grasp` — the same with the palm pose free too (18 unknowns), so the
  pads can also be turned towards −n_f (the contact is made on the pad, not the side of
  the fingertip, where the distal box corners stand out of the sphere).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from drake_grasp.models.allegro import GRASP_FINGERS, TIP_RADIUS
from drake_grasp.models.allegro_fk import allegro_fingers, cross, fingers_state

__all__ = ["FingerFit", "GraspFit", "contact_targets", "kabsch", "refine_fingers", "refine_grasp", "transform"]


def kabsch(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation R (…, 3, 3) and translation t (…, 3) minimising Σ |R s_i + t − t_i|².

    Args:
        source: (…, n, 3) points (here: fingertip centres in H).
        target: (…, n, 3) points (here: fingertip targets in O).
    """
    s = np.asarray(source, float)
    t = np.asarray(target, float)
    sc, tc = s.mean(-2), t.mean(-2)
    h = np.swapaxes(s - sc[..., None, :], -1, -2) @ (t - tc[..., None, :])
    u, _, vt = np.linalg.svd(h)
    v, ut = np.swapaxes(vt, -1, -2), np.swapaxes(u, -1, -2)
    d = np.sign(np.linalg.det(v @ ut))
    fix = np.ones(d.shape + (3,))
    fix[..., 2] = d
    rot = (v * fix[..., None, :]) @ ut
    return rot, tc - np.einsum("...ij,...j->...i", rot, sc)


def transform(rot: np.ndarray, trans: np.ndarray, points: np.ndarray) -> np.ndarray:
    return np.asarray(points) @ rot.T + trans


@dataclasses.dataclass(frozen=True)
class FingerFit:
    """Result of :func:`refine_fingers`.

    Attributes:
        q: (12,) joint angles thumb, index, middle (rad).
        centres: (3, 3) sphere centres in H (m); pads: (3, 3) pad directions in H.
        position_error: (3,) |centre − target| per finger (m).
        pad_angle: (3,) angle between the pad and −n per finger (rad).
    """

    q: np.ndarray
    centres: np.ndarray
    pads: np.ndarray
    position_error: np.ndarray
    pad_angle: np.ndarray


def refine_fingers(q0: np.ndarray, targets_H: np.ndarray, inward_H: np.ndarray, *, iterations: int = 12,
                   damping: float = 1e-3, pad_weight: float = 0.005) -> FingerFit:
    """Per finger, joints that put the tip centre on its target (see the module doc).

    The three fingers (and, with targets of shape (B, 3, 3), B target sets from the same
    start) are solved at once, vectorised; each finger's Gauss–Newton is independent.

    Args:
        q0: (12,) start (the table's configuration), thumb/index/middle, rad.
        targets_H: (3, 3) or (B, 3, 3) required sphere centres in H (m).
        inward_H: same shape, unit vectors −n_f in H, the pad direction wanted.
        iterations: Gauss–Newton steps per finger.
        damping: Levenberg damping (m²).
        pad_weight: metres one unit of pad-direction error weighs against position.
    """
    targets_H, inward_H = np.asarray(targets_H, float), np.asarray(inward_H, float)
    lower, upper = _limits()
    q = np.broadcast_to(np.array(q0, float), targets_H.shape[:-2] + (12,)).copy()
    for _ in range(iterations):
        c, d, jac, axes = fingers_state(q)
        jd = np.swapaxes(cross(axes, d[..., None, :]), -1, -2)  # d(pad)/dq: every joint turns the distal link
        res = np.concatenate([targets_H - c, pad_weight * (inward_H - d)], axis=-1)
        jj = np.concatenate([jac, pad_weight * jd], axis=-2)  # (…, 3, 6, 4)
        jt = np.swapaxes(jj, -1, -2)
        step = np.linalg.solve(jt @ jj + damping * np.eye(4), (jt @ res[..., None]))[..., 0]
        q = np.clip(q + step.reshape(q.shape), lower, upper)
        if np.abs(step).max() < 1e-7:
            break
    centres, pads, _, _ = fingers_state(q)
    err = np.linalg.norm(centres - targets_H, axis=-1)
    angle = np.arccos(np.clip(np.einsum("...ij,...ij->...i", pads, inward_H), -1.0, 1.0))
    return FingerFit(q=q, centres=centres, pads=pads, position_error=err, pad_angle=angle)


@functools.lru_cache(maxsize=1)
def _limits() -> tuple[np.ndarray, np.ndarray]:
    fingers = allegro_fingers()
    return (np.concatenate([fingers[f].lower for f in GRASP_FINGERS]),
            np.concatenate([fingers[f].upper for f in GRASP_FINGERS]))


@dataclasses.dataclass(frozen=True)
class GraspFit:
    """Result of :func:`refine_grasp`: palm pose X_OH, joints, residual errors (m, rad)."""

    R_OH: np.ndarray
    p_OH: np.ndarray
    q: np.ndarray  # (12,) thumb, index, middle
    position_error: np.ndarray  # (3,)
    pad_angle: np.ndarray  # (3,)


def refine_grasp(q0: np.ndarray, R_OH: np.ndarray, p_OH: np.ndarray, targets_O: np.ndarray,
                 inward_O: np.ndarray, *, iterations: int = 12, polish: int = 8, damping: float = 1e-5,
                 pad_weight: float = 0.005, tol: float = 1e-7) -> GraspFit:
    """Palm pose and finger joints together (6 + 12 unknowns): tip centres on the targets,
    pads turned towards −n with weight ``pad_weight`` (m per unit vector), damped Gauss–Newton
    from the Kabsch pose and the table's configuration, joints kept within limits. Up to
    ``iterations`` steps with the pad term, then up to ``polish`` without it, so the
    positions (the contacts) come first; a stage ends early once a step moves less than ``tol``.

    A joint at a limit whose step would push it further out is held there (its column is
    removed and the step solved again: an active set), so the other unknowns take up the
    motion. Clipping the full step instead stalled the solver against the limit with the
    tips millimetres off (bottle2, T_p = 10: 30 of 78 recorded calls ended 1.7–5.4 mm off;
    with the active set all 78 reach the contacts, docs/synthesis.md).

    Args:
        q0: (12,) thumb/index/middle start angles (rad).
        R_OH, p_OH: start palm pose in the object frame.
        targets_O: (3, 3) required sphere centres (m); inward_O: (3, 3) the −n wanted.
    """
    lower, upper = _limits()
    q = np.array(q0, float).copy()
    R, p = np.array(R_OH, float), np.array(p_OH, float)
    tiled_eye, reg = np.tile(np.eye(3), (3, 1)), damping * np.eye(18)
    for w, steps in ((pad_weight, iterations), (0.0, polish)):
        for _ in range(steps):
            c, d, jq, axes = fingers_state(q)
            c_rel, d_O = c @ R.T, d @ R.T
            res = np.concatenate([(targets_O - (c_rel + p)).ravel(), (w * (inward_O - d_O)).ravel()])
            jd = np.swapaxes(cross(axes, d[:, None, :]), -1, -2)  # (3, 3, 4) d(pad)/dq in H
            # rows: 3 tip positions, then 3 pad directions; columns: ω, translation, 12 joints
            jac = np.zeros((18, 18))
            jac[:9, 0:3] = -_skews(c_rel).reshape(9, 3)  # d(ω × c)/dω
            jac[:9, 3:6] = tiled_eye
            jac[9:, 0:3] = -w * _skews(d_O).reshape(9, 3)
            jac[_JOINT_ROWS, _JOINT_COLS] = R @ jq  # finger k's rows, its own four joint columns
            jac[_JOINT_ROWS + 9, _JOINT_COLS] = w * (R @ jd)
            step = np.linalg.solve(jac.T @ jac + reg, jac.T @ res)
            dq = step[6:]
            held = ((q <= lower) & (dq < 0)) | ((q >= upper) & (dq > 0))
            if held.any():  # active set: the joints at a limit that the step pushes outwards stay
                jac[:, 6:][:, held] = 0.0
                step = np.linalg.solve(jac.T @ jac + reg, jac.T @ res)
                step[6:][held] = 0.0
            q_new = np.clip(q + step[6:], lower, upper)
            moved = math.sqrt(float(step[:6] @ step[:6]) + float((q_new - q) @ (q_new - q)))
            R = _rotation(step[:3]) @ R
            p = p + step[3:6]
            q = q_new
            if moved < tol:
                break
    c, d, _, _ = fingers_state(q)
    centres, pads = c @ R.T + p, d @ R.T
    err = np.linalg.norm(centres - targets_O, axis=1)
    angle = np.arccos(np.clip(np.einsum("ij,ij->i", pads, inward_O), -1.0, 1.0))
    return GraspFit(R_OH=R, p_OH=p, q=q, position_error=err, pad_angle=angle)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


_SKEW_SIGN = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 1.0, 0.0]])
_SKEW_INDEX = np.array([[0, 2, 1], [2, 0, 0], [1, 0, 0]])
# refine_grasp's Jacobian: entry (3 k + i, 6 + 4 k + j) is finger k's coordinate i, joint j
_JOINT_ROWS = 3 * np.arange(3)[:, None, None] + np.arange(3)[None, :, None] + np.zeros((1, 1, 4), int)
_JOINT_COLS = 6 + 4 * np.arange(3)[:, None, None] + np.arange(4)[None, None, :] + np.zeros((1, 3, 1), int)


def _skews(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices (n, 3, 3) of vectors (n, 3) (:func:`_skew` batched)."""
    return v[:, _SKEW_INDEX] * _SKEW_SIGN


def _rotation(w: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    k = _skew(w / angle)
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)


def contact_targets(points: np.ndarray, normals: np.ndarray, radius: float = TIP_RADIUS) -> np.ndarray:
    """Sphere centres (3, 3) that touch the contacts: p + r n (object frame)."""
    n = np.asarray(normals, float)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return np.asarray(points, float) + radius * n

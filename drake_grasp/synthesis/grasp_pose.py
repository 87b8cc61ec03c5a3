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

import numpy as np

from drake_grasp.synthesis.allegro_fk import SYNTHESIS_FINGERS, TIP_RADIUS, allegro_fingers, cross, fingers_state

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
    return (np.concatenate([fingers[f].lower for f in SYNTHESIS_FINGERS]),
            np.concatenate([fingers[f].upper for f in SYNTHESIS_FINGERS]))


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
                 pad_weight: float = 0.005) -> GraspFit:
    """Palm pose and finger joints together (6 + 12 unknowns): tip centres on the targets,
    pads turned towards −n with weight ``pad_weight`` (m per unit vector), damped Gauss–Newton
    from the Kabsch pose and the table's configuration, joints kept within limits. The last
    ``polish`` steps drop the pad term, so the positions (the contacts) come first.

    Args:
        q0: (12,) thumb/index/middle start angles (rad).
        R_OH, p_OH: start palm pose in the object frame.
        targets_O: (3, 3) required sphere centres (m); inward_O: (3, 3) the −n wanted.
    """
    lower, upper = _limits()
    q = np.array(q0, float).copy()
    R, p = np.array(R_OH, float), np.array(p_OH, float)
    eye3 = np.eye(3)
    for it in range(iterations + polish):
        w = pad_weight if it < iterations else 0.0
        c, d, jq, axes = fingers_state(q)
        c_rel, d_O = c @ R.T, d @ R.T
        jac = np.zeros((18, 18))
        res = np.concatenate([(targets_O - (c_rel + p)).ravel(), (w * (inward_O - d_O)).ravel()])
        jd = np.swapaxes(cross(axes, d[:, None, :]), -1, -2)  # (3, 3, 4) d(pad)/dq in H
        for k in range(3):
            rows_p, rows_d = slice(3 * k, 3 * k + 3), slice(9 + 3 * k, 12 + 3 * k)
            jac[rows_p, 0:3] = -_skew(c_rel[k])  # d(ω × c)/dω
            jac[rows_p, 3:6] = eye3
            jac[rows_p, 6 + 4 * k:10 + 4 * k] = R @ jq[k]
            jac[rows_d, 0:3] = -w * _skew(d_O[k])
            jac[rows_d, 6 + 4 * k:10 + 4 * k] = w * (R @ jd[k])
        step = np.linalg.solve(jac.T @ jac + damping * np.eye(18), jac.T @ res)
        R = _rotation(step[:3]) @ R
        p = p + step[3:6]
        q = np.clip(q + step[6:], lower, upper)
        if np.linalg.norm(step) < 1e-8 and it >= iterations:
            break
    c, d, _, _ = fingers_state(q)
    centres, pads = c @ R.T + p, d @ R.T
    err = np.linalg.norm(centres - targets_O, axis=1)
    angle = np.arccos(np.clip(np.einsum("ij,ij->i", pads, inward_O), -1.0, 1.0))
    return GraspFit(R_OH=R, p_OH=p, q=q, position_error=err, pad_angle=angle)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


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

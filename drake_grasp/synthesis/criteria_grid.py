"""The object surface grid and each finger's accessible grid points (Hester et al. §3.4).

* **Grid**: the fingertip units of :func:`~drake_grasp.synthesis.fingertip_space.fingertip_space`
  (surface points flat enough for a fingertip) thinned to one point per ``spacing`` (m, default
  the fingertip radius: the contact patch of the 12 mm sphere), greedily in a seeded order; two
  kept points are never closer than ``spacing``.
* **Accessible points** of a finger for a fixed palm pose X_OH (assumption 4): its tip sphere
  centre must reach c = p + r n with the pad facing -n. The finger IK is
  :func:`~drake_grasp.synthesis.grasp_pose.refine_fingers` (damped Gauss–Newton within the joint
  limits) from the nearest reachability-table configurations; a point is accessible when the
  centre error is <= ``max_position_error``, the pad angle <= ``max_pad_angle``, the finger's
  collision boxes (:func:`~drake_grasp.synthesis.hand_collision.hand_boxes`, same rule near the
  tip as :class:`~drake_grasp.synthesis.hand_collision.HandCollisionChecker`) and tip sphere are
  clear of the object and the table.
* **Pairs**: two fingers' configurations are compatible when their tip spheres are 2 r + 2 mm
  apart and their link centre lines (joint 1 to the tip) keep a segment's width apart; the
  realisation step checks the assembled hand on the station's collision geometry.
* **Contact Jacobian** (in O, m/rad): column k is a_k × (p − o_k) for the contact point p on the
  sphere, i.e. the centre's column plus a_k × (p − c).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree

from drake_grasp.errors import InvalidInputError
from drake_grasp.models.allegro import GRASP_FINGERS, SEGMENT_SECTION, TIP_RADIUS
from drake_grasp.models.allegro_fk import allegro_fingers, cross, finger_chain, finger_state, hand_q_from_fingers
from drake_grasp.synthesis.fingertip_space import fingertip_space
from drake_grasp.synthesis.grasp_pose import contact_targets, refine_fingers
from drake_grasp.synthesis.hand_collision import hand_boxes

__all__ = ["FingerAccess", "SurfaceGrid", "accessible_points", "contact_jacobians", "pair_clear", "surface_grid"]

TIP_GAP = 2 * TIP_RADIUS + 0.002  # m, tip sphere centres at least this far apart (as the reachability table)
LINK_GAP = SEGMENT_SECTION[0]  # m, link centre lines of two fingers at least one segment width apart


@dataclasses.dataclass(frozen=True)
class SurfaceGrid:
    """Grid points (n, 3) m and outward unit normals (n, 3) in O, their spacing (m) and penalty weights."""

    points: np.ndarray
    normals: np.ndarray
    spacing: float

    def __len__(self) -> int:
        return len(self.points)


@dataclasses.dataclass(frozen=True)
class FingerAccess:
    """One finger's accessible grid points at one palm pose.

    Attributes:
        finger: ``thumb``, ``index`` or ``middle``.
        index: (k,) grid indices.
        q: (k, 4) joint angles (rad) at contact.
        jacobian: (k, 3, 4) contact-point Jacobians in O (m/rad).
        links: (k, 4, 3) joint origin 1–3 and the tip centre in O (m), the centre line for pair checks.
        position_error: (k,) m; pad_angle: (k,) rad.
    """

    finger: str
    index: np.ndarray
    q: np.ndarray
    jacobian: np.ndarray
    links: np.ndarray
    position_error: np.ndarray
    pad_angle: np.ndarray

    def __len__(self) -> int:
        return len(self.index)


def surface_grid(mesh, *, spacing: float = TIP_RADIUS, num_samples: int = 4000, seed: int = 0,
                 space=None) -> SurfaceGrid:
    """The grid of §3.4 on the fingertip units of ``mesh`` (module doc); ``space``: a
    :class:`~drake_grasp.synthesis.fingertip_space.FingertipSpace` already sampled from it."""
    if not (np.isfinite(spacing) and spacing > 0):
        raise InvalidInputError(f"grid spacing must be finite and > 0 (m); got {spacing}")
    space = fingertip_space(mesh, num_samples=num_samples, seed=seed) if space is None else space
    order = np.random.default_rng(seed).permutation(space.num_units)
    tree = cKDTree(space.points)
    taken = np.zeros(space.num_units, bool)
    blocked = np.zeros(space.num_units, bool)
    for i in order:
        if blocked[i]:
            continue
        taken[i] = True
        blocked[tree.query_ball_point(space.points[i], spacing - 1e-12)] = True
    return SurfaceGrid(space.points[taken], space.normals[taken], float(spacing))


def contact_jacobians(finger: str, q: np.ndarray, R_OH: np.ndarray, normals_O: np.ndarray) -> tuple:
    """Contact points (k, 3) in H and contact-point Jacobians (k, 3, 4) in O for (k, 4) joint angles."""
    tip, pad, jac, axes = finger_state(finger, np.atleast_2d(q))
    contact_H = tip - TIP_RADIUS * (np.asarray(normals_O) @ R_OH)  # the sphere point facing -n
    jac_c = jac + np.swapaxes(cross(axes, (contact_H - tip)[:, None, :]), -1, -2)
    return contact_H, R_OH @ jac_c


def _ik_starts(table, finger: str, targets_H: np.ndarray, count: int) -> np.ndarray:
    """(count, k, 4) starts: the finger joints of the table entries whose tip is nearest each target."""
    f = GRASP_FINGERS.index(finger)
    sub = slice(None, min(len(table.q), 50_000))
    tree = cKDTree(table.centres[sub, f])
    _, near = tree.query(targets_H, k=count)
    return table.q[sub][np.atleast_2d(near.T)][..., 4 * f:4 * f + 4]


def _finger_clear(finger: str, q: np.ndarray, R_OH, p_OH, surface: np.ndarray, tolerance: float,
                  table_clearance: float) -> np.ndarray:
    """(k,) whether finger's boxes and tip sphere at joints q (k, 4) are clear of object and table."""
    pts_H = (surface - p_OH) @ R_OH
    out = np.zeros(len(q), bool)
    slot = GRASP_FINGERS.index(finger)
    for j, qj in enumerate(q):
        q12 = np.zeros(12)
        q12[4 * slot:4 * slot + 4] = qj
        boxes = hand_boxes(hand_q_from_fingers(q12))
        mine = [b for b, owner in enumerate(boxes.finger) if owner == finger]
        tip = boxes.tips[finger]
        near_tip = np.linalg.norm(pts_H - tip, axis=1) < 1.5 * TIP_RADIUS
        ok = True
        for b in mine:
            local = (pts_H - boxes.centres[b]) @ boxes.rotations[b]
            depth = (boxes.half[b] - np.abs(local)).min(axis=1)
            inside = depth > tolerance
            if boxes.distal[b]:
                inside &= ~near_tip
            if np.any(inside):
                ok = False
                break
        if ok and np.linalg.norm(pts_H - tip, axis=1).min() < TIP_RADIUS - tolerance:
            ok = False
        if ok:
            ok = _lowest_point(boxes, mine, tip, R_OH, p_OH) >= table_clearance
        out[j] = ok
    return out


def _lowest_point(boxes, mine, tip, R_OH, p_OH) -> float:
    """Lowest box corner / tip sphere point of the listed boxes above the table plane z_O = 0 (m)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    verts = boxes.centres[mine][:, None, :] + np.einsum("kij,kcj->kci", boxes.rotations[mine],
                                                        signs[None] * boxes.half[mine][:, None, :])
    low = min(float((verts.reshape(-1, 3) @ R_OH.T + p_OH)[:, 2].min()), float((R_OH @ tip + p_OH)[2]) - TIP_RADIUS)
    return low


def accessible_points(grid: SurfaceGrid, table, R_OH: np.ndarray, p_OH: np.ndarray, checker, *,
                      max_position_error: float = 0.0015, max_pad_angle: float = 0.8, starts: int = 3,
                      fingers=GRASP_FINGERS) -> dict[str, FingerAccess]:
    """Per finger, the grid points it can touch at palm pose X_OH = (R_OH, p_OH) (module doc).

    Args:
        grid: the surface grid; table: the reachability table (IK starts).
        checker: the object's :class:`~drake_grasp.synthesis.hand_collision.HandCollisionChecker`
            (its surface samples, tolerance and table clearance are used).
    """
    R_OH, p_OH = np.asarray(R_OH, float), np.asarray(p_OH, float)
    targets_H = (contact_targets(grid.points, grid.normals) - p_OH) @ R_OH
    inward_H = -grid.normals @ R_OH
    # only points within a finger's reach of the palm are worth an IK
    cand = np.flatnonzero(np.linalg.norm(targets_H, axis=1) < 0.25)
    best_q = np.zeros((3, len(cand), 4))
    best_err = np.full((3, len(cand)), np.inf)
    best_pad = np.full((3, len(cand)), np.inf)
    if len(cand):
        q0 = np.concatenate([_ik_starts(table, f, targets_H[cand], starts) for f in GRASP_FINGERS], axis=-1)
        for q12 in q0:  # one batch per start: every row solves all three fingers towards its point
            fit = refine_fingers(q12, np.repeat(targets_H[cand][:, None], 3, 1), np.repeat(inward_H[cand][:, None], 3, 1))
            err, pad = fit.position_error.T, fit.pad_angle.T  # (3, k)
            q = fit.q.reshape(len(cand), 3, 4).transpose(1, 0, 2)
            # an accurate fit with the better pad wins; while none is accurate, the smaller error
            good, best_good = err <= max_position_error, best_err <= max_position_error
            better = (good & (~best_good | (pad < best_pad))) | (~good & ~best_good & (err < best_err))
            best_q[better], best_err[better], best_pad[better] = q[better], err[better], pad[better]
    out = {}
    for finger in fingers:
        f = GRASP_FINGERS.index(finger)
        ok = (best_err[f] <= max_position_error) & (best_pad[f] <= max_pad_angle)
        idx = cand[ok]
        q = best_q[f][ok]
        ok2 = _finger_clear(finger, q, R_OH, p_OH, checker.surface, checker.tolerance, checker.table_clearance)
        idx, q = idx[ok2], q[ok2]
        _, jac = contact_jacobians(finger, q, R_OH, grid.normals[idx]) if len(q) else (None, np.zeros((0, 3, 4)))
        _, origins, tip = finger_chain(allegro_fingers()[finger], q) if len(q) else (None, [np.zeros((0, 3))] * 4,
                                                                                     np.zeros((0, 3)))
        links_H = np.stack([origins[1], origins[2], origins[3], tip], axis=1)
        out[finger] = FingerAccess(finger, idx, q, jac, links_H @ R_OH.T + p_OH,
                                   best_err[f][ok][ok2], best_pad[f][ok][ok2])
    return out


def _segment_distances(a0, a1, b0, b1) -> np.ndarray:
    """Distances between segments a0–a1 and b0–b1 (…, 3), broadcast (closest points clamped to both)."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a, e = (d1 * d1).sum(-1), (d2 * d2).sum(-1)
    b, c, f = (d1 * d2).sum(-1), (d1 * r).sum(-1), (d2 * r).sum(-1)
    denom = a * e - b * b
    s = np.where(denom > 1e-18, np.clip((b * f - c * e) / np.where(denom > 1e-18, denom, 1.0), 0, 1), 0.0)
    t = (b * s + f) / np.where(e > 1e-18, e, 1.0)
    t_c = np.clip(t, 0, 1)
    s = np.where((t < 0) | (t > 1), np.clip((b * t_c - c) / np.where(a > 1e-18, a, 1.0), 0, 1), s)
    diff = a0 + s[..., None] * d1 - b0 - t_c[..., None] * d2
    return np.linalg.norm(diff, axis=-1)


def pair_clear(a: FingerAccess, b: FingerAccess, grid: SurfaceGrid) -> np.ndarray:
    """(len a, len b) whether each pair of configurations of two fingers is compatible (module doc)."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)), bool)
    la, lb = a.links[:, None, :, None, :], b.links[None, :, None, :, :]  # (ka, 1, 4, 1, 3), (1, kb, 1, 4, 3)
    d = _segment_distances(la[:, :, :-1], la[:, :, 1:], lb[:, :, :, :-1], lb[:, :, :, 1:])
    tips = np.linalg.norm(a.links[:, None, -1] - b.links[None, :, -1], axis=-1)
    return (d.reshape(len(a), len(b), -1).min(-1) >= LINK_GAP) & (tips >= TIP_GAP) & (
        a.index[:, None] != b.index[None, :])

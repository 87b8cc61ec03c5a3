"""Finger- and hand-level transmission criteria of the criteria-based planner (Hester et al. §3.1–3.2).

Conventions (object frame O; a contact's position r is measured from the torque centre c):

* A twist is (v, L ω) and a wrench (f, τ / L): every length is divided by the
  characteristic length L (m) before the criteria are computed, so that all criteria are
  unitless and the paper's sums of translational and rotational terms (Eqs. 11, 21) do not
  depend on the choice of units. The contact map of contact i is G_i = [I; [r_i / L]×] (6 x 3):
  a contact force f gives the object wrench G_i f, and the object twist V moves the contact
  point with G_iᵀ V (rigid contact, assumption 5).
* J_i (3 x k) is finger i's translational Jacobian of the contact point (not the fingertip
  sphere centre), in O, divided by L.

Equations (numbers as printed in the paper):

* Eq. 9  velocity transmission ratio  α = (eᵀ (J Jᵀ)⁻¹ e)^(-1/2)
* Eq. 10 per twist direction U_j      A_j = (U_jᵀ G_i (J_i J_iᵀ)⁻¹ G_iᵀ U_j)^(-1/2)
* Eq. 11 finger                        η_vtr,i = Σ_j δ_j A_j²  (j = 1..6, δ the ellipsoid's importance ratios)
* Eq. 12 hand                          η_vtr = Σ_i w_i η_vtr,i
* Eq. 13 force transmission ratio     β = (eᵀ J Jᵀ e)^(-1/2)
* Eq. 14 per pyramid edge U_fc,j       B_j = (U_fc,jᵀ J_i J_iᵀ U_fc,j)^(-1/2)
* Eq. 15 finger                        η_ftr,i = Σ_j B_j²  (j = 1..4: the printed upper limit 6 is
  the twist count carried over from Eq. 11; the linearised pyramid has four edges)
* Eq. 16 hand                          η_ftr = Σ_i w_i η_ftr,i

The twist ellipsoid (Eq. 1) is B = U Δ Uᵀ, Δ = diag(δ), U orthonormal (6 x 6); its columns are
the task directions, and the one with the largest δ is U_major (Eq. 20).
"""

from __future__ import annotations

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = [
    "DEFAULT_DELTA",
    "contact_maps",
    "finger_criteria",
    "force_ratios",
    "hand_criterion",
    "pyramid_edges",
    "transmission_ratio",
    "twist_ellipsoid",
    "velocity_ratios",
]

DEFAULT_DELTA = (1.0, 10.0, 1.0, 1.0, 1.0, 1.0)  # the paper's cylinder study: y translation most important


def _skew(v: np.ndarray) -> np.ndarray:
    """(…, 3, 3) cross-product matrices [v]×."""
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def twist_ellipsoid(delta=DEFAULT_DELTA, directions=None) -> tuple[np.ndarray, np.ndarray]:
    """(U, δ) of the task twist ellipsoid (Eq. 1); U defaults to the object-frame axes.

    Args:
        delta: six importance ratios δ_j >= 0 (not all 0).
        directions: optional (6, 6) matrix whose columns are the task directions (orthonormal).

    Raises:
        InvalidInputError: δ not six finite non-negative numbers, or U not orthonormal.
    """
    d = np.asarray(delta, float)
    if d.shape != (6,) or not np.all(np.isfinite(d)) or np.any(d < 0) or not d.sum() > 0:
        raise InvalidInputError(f"delta must be six finite ratios >= 0, not all 0; got {delta}")
    U = np.eye(6) if directions is None else np.asarray(directions, float)
    if U.shape != (6, 6) or not np.all(np.isfinite(U)) or not np.allclose(U.T @ U, np.eye(6), atol=1e-6):
        raise InvalidInputError("the twist directions U must be an orthonormal (6, 6) matrix (columns U_j)")
    return U, d


def _regularised(M: np.ndarray) -> np.ndarray:
    """M + 1e-12 tr(M) I: a singular J Jᵀ (a finger at a singularity) stays solvable; a direction
    outside the range of J then gets a huge eᵀ (J Jᵀ)⁻¹ e, i.e. a ratio ~0 (it cannot be moved)."""
    tr = np.trace(M, axis1=-2, axis2=-1)[..., None, None]
    return M + (1e-12 * tr + 1e-300) * np.eye(M.shape[-1])


def transmission_ratio(J: np.ndarray, e: np.ndarray, kind: str) -> np.ndarray:
    """Eq. 9 (``kind="velocity"``, α) or Eq. 13 (``kind="force"``, β) of direction(s) e.

    Args:
        J: (…, m, k) Jacobians.
        e: (…, m) directions, broadcast against J's batch axes (any length; the ratio
            scales as 1/|e|).

    Returns:
        (…) ratios; 0 where J Jᵀ is singular (velocity), inf where Jᵀ e = 0 (force).
    """
    J, e = np.asarray(J, float), np.asarray(e, float)
    M = J @ np.swapaxes(J, -1, -2)
    if kind == "velocity":
        x = np.linalg.solve(_regularised(M), e[..., None])[..., 0]
        q = np.einsum("...i,...i->...", e, x)
    elif kind == "force":
        q = np.einsum("...i,...ij,...j->...", e, M, e)
    else:
        raise InvalidInputError(f"kind must be 'velocity' or 'force'; got {kind!r}")
    with np.errstate(divide="ignore", invalid="ignore"):
        out = 1.0 / np.sqrt(q)
    return np.where(np.isfinite(out) & (q > 0), out, 0.0 if kind == "velocity" else np.inf)


def contact_maps(points: np.ndarray, center, length: float) -> np.ndarray:
    """(…, 6, 3) contact maps G_i = [I; [(p_i - c) / L]×] of contacts ``points`` (…, 3), m."""
    r = (np.asarray(points, float) - np.asarray(center, float)) / float(length)
    eye = np.broadcast_to(np.eye(3), r.shape[:-1] + (3, 3))
    return np.concatenate([eye, _skew(r)], axis=-2)


def velocity_ratios(J: np.ndarray, G: np.ndarray, U: np.ndarray) -> np.ndarray:
    """A_j of Eq. 10 for every twist direction: (…, 6).

    Args:
        J: (…, 3, k) contact-point Jacobians (unitless, see the module doc).
        G: (…, 6, 3) contact maps.
        U: (6, 6) task directions (columns).
    """
    u = np.swapaxes(G, -1, -2) @ U  # (…, 3, 6): contact velocity of each U_j
    M = J @ np.swapaxes(J, -1, -2)
    x = np.linalg.solve(_regularised(M), u)
    q = np.einsum("...ij,...ij->...j", u, x)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = 1.0 / np.sqrt(q)
    return np.where(np.isfinite(out) & (q > 0), out, 0.0)


def pyramid_edges(normals: np.ndarray, t1: np.ndarray, t2: np.ndarray, mu: float) -> np.ndarray:
    """(…, 4, 3) unit directions U_fc,j of the four edges of the linearised pyramid (Eq. 8).

    The pyramid |f_1|, |f_2| <= (μ/√2) f_3 has its edges at f_3 (n_in ± μ/√2 t1 ± μ/√2 t2) with
    n_in = -normal the inward normal (its corners lie on the cone: the largest inscribed pyramid).
    """
    n_in = -np.asarray(normals, float)
    k = float(mu) / np.sqrt(2.0)
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], float)
    e = n_in[..., None, :] + k * (signs[:, 0, None] * t1[..., None, :] + signs[:, 1, None] * t2[..., None, :])
    return e / np.linalg.norm(e, axis=-1, keepdims=True)


def force_ratios(J: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """B_j of Eq. 14 for every edge: (…, 4); J (…, 3, k), edges (…, 4, 3) unit vectors."""
    JJ = J @ np.swapaxes(J, -1, -2)
    q = np.einsum("...ji,...ik,...jk->...j", edges, JJ, edges)
    with np.errstate(divide="ignore"):
        return np.where(q > 0, 1.0 / np.sqrt(np.where(q > 0, q, 1.0)), np.inf)


def finger_criteria(J: np.ndarray, points: np.ndarray, normals: np.ndarray, t1: np.ndarray, t2: np.ndarray, *,
                    center, length: float, mu: float, delta=DEFAULT_DELTA, directions=None):
    """η_ftr,i (Eq. 15) and η_vtr,i (Eq. 11) of finger configurations, batched.

    Args:
        J: (…, 3, k) contact-point Jacobians in O, m/rad (divided by ``length`` here).
        points, normals: (…, 3) contact positions (m) and outward unit normals.
        t1, t2: (…, 3) tangent directions at the contacts (t1 × t2 = -normal).
        center: (3,) torque centre c (m); length: L (m); mu: friction coefficient.
        delta, directions: the twist ellipsoid (:func:`twist_ellipsoid`).

    Returns:
        (eta_ftr, eta_vtr, A (…, 6), B (…, 4)).
    """
    if not (np.isfinite(length) and length > 0):
        raise InvalidInputError(f"length scale L must be finite and > 0 (m); got {length}")
    U, d = twist_ellipsoid(delta, directions)
    Jn = np.asarray(J, float) / length
    A = velocity_ratios(Jn, contact_maps(points, center, length), U)
    B = force_ratios(Jn, pyramid_edges(normals, t1, t2, mu))
    return (B ** 2).sum(-1), (d * A ** 2).sum(-1), A, B


def hand_criterion(finger_values: np.ndarray, weights=None) -> np.ndarray:
    """Eqs. 12 and 16: Σ_i w_i η_i over the last axis (n fingers); default w_i = 1/n."""
    v = np.asarray(finger_values, float)
    n = v.shape[-1]
    w = np.full(n, 1.0 / n) if weights is None else np.asarray(weights, float)
    if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise InvalidInputError(f"finger weights must be {n} finite numbers >= 0; got {weights}")
    return v @ w

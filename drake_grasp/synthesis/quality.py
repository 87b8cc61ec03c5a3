"""Grasp quality: linearised friction cones and the Ferrari–Canny epsilon (L1 GWS).

Conventions (all SI; positions in m, expressed in the object frame O):

* ``points`` (B, m, 3) are contact positions p_OC, ``normals`` (B, m, 3) are the
  **outward** unit surface normals at those points, as sampled from a mesh. The
  contact force pushes *into* the object, along ``-normal``.
* Each contact's friction cone (coefficient ``mu``) is replaced by ``num_edges`` edge
  forces ``f_k = -n + mu (cos θ_k t1 + sin θ_k t2)``, θ_k = 2πk/num_edges: the
  **normal component of every edge force is 1** (the L1 bound "sum of normal forces
  ≤ 1" of Ferrari & Canny). The wrench of an edge force is ``(f_k, λ (p - c) × f_k)``
  with centre ``c`` and torque scale λ (1/m), so wrenches are unitless.
* The tangent t1 is the tangential part of ``p - centroid(contacts)``, which rotates
  and permutes with the contacts, so epsilon is invariant to rotating all contacts
  about the centre and to reordering them. Where that is undefined (the contact sits
  on the line through the centroid along its normal) t1 falls back to ``n × e_a``
  with ``e_a`` the object axis least aligned with ``n``; the value then depends on the
  object orientation by up to the polygon's inscribed-radius factor cos(π/num_edges).
* Default centre: the object-frame origin. The ``drake_grasp.objects`` frame has its
  origin at the bottom face, so pass ``center=GraspObject.com``. Default torque scale:
  λ = 1 / max_i |p_i - c| per grasp; pass one λ (e.g. 1 / object radius) to compare
  grasps on one object on a common scale.

The L1 grasp wrench space is the convex hull of the union of all contacts' edge
wrenches; epsilon is the distance from the origin to its nearest facet, 0 unless the
origin is strictly inside (HFTS §III-C.1, Q(λ_g)).

Known answer: six contacts at ±x, ±y, ±z (unit distance, normals through the centre)
have epsilon = mu·sqrt(2/3) in the limit of many edges (0.40825 for mu = 0.5; the
nearest facet is the pure torque about (1, 1, 1)/√3). With 8 edges the value lies in
[0.37717, 0.40825] depending on the phase of the edges about each normal.

``epsilon`` has an exact, vectorised path for three contacts (the case the HFTS planner
uses; :mod:`drake_grasp.synthesis.wrench_facets` enumerates the candidate facets by
their combinatorial type); other contact counts use :func:`epsilon_exact` (a loop over
``scipy.spatial.ConvexHull``). ``benchmarks/quality.py`` measures both.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis.wrench_facets import ZERO_OFFSET, edge_dirs, epsilon3

__all__ = [
    "contact_wrenches",
    "epsilon",
    "epsilon_exact",
    "force_closure",
    "tangent_frames",
]

# Tilt axes of the three contacts for ``epsilon(..., tilt=...)``: fixed, pairwise different, so
# that no two tilted normals stay parallel (unit vectors).
TILT_AXES = np.array([[0.0, 0.6, 0.8], [0.8, 0.0, 0.6], [0.6, 0.8, 0.0]])
_CHUNK = 256  # grasps per vectorised block: arrays of ~1 MB stay in cache (8 edges)


# --------------------------------------------------------------------------- input


def _as_contacts(points, normals) -> tuple[np.ndarray, np.ndarray, bool]:
    """Validate and return (points, unit normals) as (B, m, 3), and whether batched."""
    p = np.asarray(points, dtype=float)
    n = np.asarray(normals, dtype=float)
    if p.shape != n.shape:
        raise InvalidInputError(
            f"points {p.shape} and normals {n.shape} must have the same shape (B, m, 3) or (m, 3)"
        )
    if p.ndim not in (2, 3) or p.shape[-1] != 3:
        raise InvalidInputError(f"points must have shape (B, m, 3) or (m, 3); got {p.shape}")
    batched = p.ndim == 3
    if not batched:
        p, n = p[None], n[None]
    if p.shape[1] == 0:
        raise InvalidInputError("a grasp needs at least one contact; got m = 0")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(n))):
        raise InvalidInputError("points and normals must be finite (no NaN or inf)")
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    if np.any(length < 1e-9):
        raise InvalidInputError("every normal must be a non-zero vector (outward surface normal)")
    return p, n / length, batched


def _check_params(mu: float, num_edges: int) -> tuple[float, int]:
    mu = float(mu)
    if not np.isfinite(mu) or mu < 0:
        raise InvalidInputError(f"friction coefficient mu must be finite and >= 0; got {mu}")
    if int(num_edges) != num_edges or num_edges < 3:
        raise InvalidInputError(f"num_edges must be an integer >= 3; got {num_edges}")
    return mu, int(num_edges)


def _centre_and_scale(p: np.ndarray, center, torque_scale) -> tuple[np.ndarray, np.ndarray]:
    """Return the contacts relative to the centre (B, m, 3) and λ per grasp (B,)."""
    B = p.shape[0]
    c = np.zeros(3) if center is None else np.asarray(center, dtype=float)
    if c.shape not in ((3,), (B, 3)) or not np.all(np.isfinite(c)):
        raise InvalidInputError(f"center must be a finite (3,) or (B, 3) array; got shape {c.shape}")
    r = p - (c if c.ndim == 1 else c[:, None, :])
    if torque_scale is None:
        reach = np.linalg.norm(r, axis=-1).max(axis=1)
        # All contacts at the centre: torques vanish whatever λ is; pick 1.
        lam = np.where(reach > 1e-12, 1.0 / np.where(reach > 1e-12, reach, 1.0), 1.0)
    else:
        lam = np.broadcast_to(np.asarray(torque_scale, dtype=float), (B,)).copy()
        if not np.all(np.isfinite(lam)) or np.any(lam <= 0):
            raise InvalidInputError(f"torque_scale must be finite and > 0 (1/m); got {torque_scale}")
    return r, lam


# ------------------------------------------------------------------------ wrenches


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of 3-vectors (…, 3), broadcast; the same products and differences, so the
    same bits, at ~2.5x its speed on small batches (``np.cross`` moves axes on every call)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def tangent_frames(r: np.ndarray, force_dir: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent basis (t1, t2) per contact, each (B, m, 3); t1 × t2 = force_dir.

    Args:
        r: contact positions (B, m, 3).
        force_dir: unit inward force directions (B, m, 3).
    """
    d = r - r.mean(axis=1, keepdims=True)
    t1 = d - np.sum(d * force_dir, -1, keepdims=True) * force_dir
    size = np.linalg.norm(t1, axis=-1)
    scale = np.maximum(np.linalg.norm(d, axis=-1).max(axis=1, keepdims=True), 1e-300)
    bad = size <= 1e-6 * scale
    if np.any(bad):
        f = force_dir[bad]
        axis = np.eye(3)[np.argmin(np.abs(f), axis=-1)]
        t1[bad] = cross3(f, axis)
        size[bad] = np.linalg.norm(t1[bad], axis=-1)
    t1 = t1 / size[..., None]
    return t1, cross3(force_dir, t1)


def _cone_parts(p, n, mu, center, torque_scale):
    """Affine parametrisation of every contact's edge wrenches: w_k = a + Bt @ e_k.

    Returns a (B, m, 6) and Bt (B, m, 6, 2).
    """
    r, lam = _centre_and_scale(p, center, torque_scale)
    f0 = -n
    t1, t2 = tangent_frames(r, f0)
    lam = lam[:, None, None]
    a = np.concatenate([f0, lam * cross3(r, f0)], axis=-1)
    b1 = mu * np.concatenate([t1, lam * cross3(r, t1)], axis=-1)
    b2 = mu * np.concatenate([t2, lam * cross3(r, t2)], axis=-1)
    return a, np.stack([b1, b2], axis=-1)


def contact_wrenches(points, normals, *, mu, num_edges=8, torque_scale=None, center=None):
    """Edge wrenches of the linearised friction cones.

    Args:
        points: contact positions (B, m, 3) or (m, 3), m, object frame.
        normals: outward unit surface normals, same shape (re-normalised here).
        mu: Coulomb friction coefficient (>= 0).
        num_edges: edges per cone (>= 3).
        torque_scale: λ in 1/m, scalar or (B,); default 1 / max contact distance from
            ``center`` per grasp.
        center: torque reference point (3,) or (B, 3), m; default the frame origin.

    Returns:
        (B, m, num_edges, 6) unitless wrenches ``(f, λ (p - c) × f)`` (no batch axis for
        (m, 3) input).
    """
    mu, num_edges = _check_params(mu, num_edges)
    p, n, batched = _as_contacts(points, normals)
    a, Bt = _cone_parts(p, n, mu, center, torque_scale)
    w = a[:, :, None, :] + np.einsum("bmij,kj->bmki", Bt, edge_dirs(num_edges))
    return w if batched else w[0]


# --------------------------------------------------------------------- exact (qhull)


def _hull_epsilon(w: np.ndarray) -> float:
    """Distance from the origin to the nearest facet of conv(w), 0 if not strictly inside."""
    sv = np.linalg.svd(w - w.mean(axis=0), compute_uv=False)
    if sv[-1] <= 1e-10 * sv[0]:
        return 0.0  # flat: the hull has no interior
    try:
        eq = ConvexHull(w).equations
    except QhullError:  # full-dimensional but nearly degenerate: joggle
        eq = ConvexHull(w, qhull_options="QJ").equations
    eps = -eq[:, -1].max()
    return float(eps) if eps > ZERO_OFFSET else 0.0


def epsilon_exact(points, normals, *, mu, num_edges=8, torque_scale=None, center=None):
    """Ferrari–Canny epsilon by ``scipy.spatial.ConvexHull`` on each grasp (the reference).

    Same arguments and conventions as :func:`epsilon`; returns (B,) or a float.
    """
    w = contact_wrenches(points, normals, mu=mu, num_edges=num_edges,
                         torque_scale=torque_scale, center=center)
    if w.ndim == 3:
        return _hull_epsilon(w.reshape(-1, 6))
    return np.array([_hull_epsilon(g.reshape(-1, 6)) for g in w])


def epsilon(points, normals, *, mu, num_edges=8, torque_scale=None, center=None, signed=False, tilt=0.0):
    """Ferrari–Canny epsilon of the L1 grasp wrench space, batched (HFTS Q(λ_g)).

    Args:
        points: contact positions (B, m, 3) or (m, 3) in the object frame, m.
        normals: outward unit surface normals at the contacts, same shape; the contact
            force points along ``-normal`` (into the object).
        mu: Coulomb friction coefficient (>= 0).
        num_edges: edges of each linearised friction cone (>= 3).
        torque_scale: λ (1/m) multiplying torques, scalar or (B,). Default
            1 / max_i |p_i - center| per grasp (unitless, scale-invariant wrenches).
            Pass one value, e.g. 1 / object radius, to compare grasps on one object
            with a common scale.
        center: torque reference (3,) or (B, 3), m; default the object-frame origin.
            Pass the centre of mass (``GraspObject.com``).
        signed: three contacts only: a grasp that is not force closure gets the
            (negative) offset of its most violated facet instead of 0, a slope towards
            force closure for an optimiser (grasps that drop to the exact hull get 0).
        tilt: three contacts only, rad. > 0: a grasp whose tangent wrenches are linearly
            dependent (any two contacts with parallel normals, e.g. two fingers on one face
            of a box, or on opposite faces) is evaluated once more with every normal tilted
            by ``tilt`` about a fixed axis of its own (:data:`TILT_AXES`) before it drops to
            the exact hull: an approximation (at 1e-4 rad, within 2.2e-5 of the exact
            epsilon on 600 such triples of the milk carton) ~100x cheaper than qhull.
            0 (default): exact.

    Returns:
        (B,) epsilon >= 0 (a float for (m, 3) input); 0 when the origin is not strictly
        inside the wrench space (no force closure). Distances below 1e-12 count as 0:
        they are round-off of a facet through the origin.

    Three contacts use an exact vectorised facet enumeration (agrees with
    :func:`epsilon_exact` to round-off; grasps whose tangent wrenches are linearly
    dependent drop to the exact hull). One or two contacts always give 0 (their
    wrenches span at most 5 dimensions); four or more use :func:`epsilon_exact`.
    """
    mu, num_edges = _check_params(mu, num_edges)
    p, n, batched = _as_contacts(points, normals)
    B, m = p.shape[:2]
    _centre_and_scale(p, center, torque_scale)  # validate even where the answer is 0
    if m <= 2 or mu == 0.0 and m < 7:
        # m <= 2: at most 2·2 + 1 = 5 affine dimensions. mu = 0: m points in 6-D.
        eps = np.zeros(B)
    elif m == 3:
        a, Bt = _cone_parts(p, n, mu, center, torque_scale)
        eps = np.empty(B)
        for s in range(0, B, _CHUNK):
            eps[s:s + _CHUNK] = epsilon3(a[s:s + _CHUNK], Bt[s:s + _CHUNK], num_edges, signed=signed)
        redo = np.flatnonzero(np.isnan(eps))
        if redo.size and tilt > 0:
            nt = n[redo] + tilt * cross3(TILT_AXES[None], n[redo])
            c = center if center is None or np.ndim(center) == 1 else np.asarray(center)[redo]
            ts = (torque_scale if torque_scale is None or np.ndim(torque_scale) == 0
                  else np.asarray(torque_scale)[redo])
            a2, B2 = _cone_parts(p[redo], nt / np.linalg.norm(nt, axis=-1, keepdims=True), mu, c, ts)
            for s in range(0, redo.size, _CHUNK):
                eps[redo[s:s + _CHUNK]] = epsilon3(a2[s:s + _CHUNK], B2[s:s + _CHUNK], num_edges, signed=signed)
            redo = redo[np.isnan(eps[redo])]
        if redo.size:
            c = center if center is None or np.ndim(center) == 1 else np.asarray(center)[redo]
            ts = (torque_scale if torque_scale is None or np.ndim(torque_scale) == 0
                  else np.asarray(torque_scale)[redo])
            eps[redo] = epsilon_exact(p[redo], n[redo], mu=mu, num_edges=num_edges,
                                      torque_scale=ts, center=c)
    else:
        eps = epsilon_exact(p, n, mu=mu, num_edges=num_edges,
                            torque_scale=torque_scale, center=center)
    return eps if batched else float(eps[0])


def force_closure(points, normals, *, mu, num_edges=8, torque_scale=None, center=None,
                  tol=1e-9):
    """Whether each grasp is force closure: epsilon > ``tol`` (same arguments as epsilon)."""
    eps = epsilon(points, normals, mu=mu, num_edges=num_edges,
                  torque_scale=torque_scale, center=center)
    return np.asarray(eps) > tol

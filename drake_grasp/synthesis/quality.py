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
* Default centre: the object-frame origin (put it at the centre of mass). Default
  torque scale: λ = 1 / max_i |p_i - c| per grasp.

The L1 grasp wrench space is the convex hull of the union of all contacts' edge
wrenches; epsilon is the distance from the origin to its nearest facet, 0 unless the
origin is strictly inside (HFTS §III-C.1, Q(λ_g)).

Known answer: six contacts at ±x, ±y, ±z (unit distance, normals through the centre)
have epsilon = mu·sqrt(2/3) in the limit of many edges (0.40825 for mu = 0.5; the
nearest facet is the pure torque about (1, 1, 1)/√3). With 8 edges the value lies in
[0.37717, 0.40825] depending on the phase of the edges about each normal.

``epsilon`` has an exact, vectorised path for three contacts (the case the HFTS planner
uses) which enumerates the candidate facets by their combinatorial type; other contact
counts use :func:`epsilon_exact` (a loop over ``scipy.spatial.ConvexHull``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from drake_grasp.errors import InvalidInputError

__all__ = [
    "contact_wrenches",
    "epsilon",
    "epsilon_exact",
    "force_closure",
    "tangent_frames",
]

_CHUNK = 256  # grasps per vectorised block: arrays of ~1 MB stay in cache (8 edges)
# Offsets below this are round-off of facets through the origin: not strictly inside.
_ZERO = 1e-12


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
        t1[bad] = np.cross(f, axis)
        size[bad] = np.linalg.norm(t1[bad], axis=-1)
    t1 = t1 / size[..., None]
    return t1, np.cross(force_dir, t1)


def _cone_parts(p, n, mu, center, torque_scale):
    """Affine parametrisation of every contact's edge wrenches: w_k = a + Bt @ e_k.

    Returns a (B, m, 6) and Bt (B, m, 6, 2).
    """
    r, lam = _centre_and_scale(p, center, torque_scale)
    f0 = -n
    t1, t2 = tangent_frames(r, f0)
    lam = lam[:, None, None]
    a = np.concatenate([f0, lam * np.cross(r, f0)], axis=-1)
    b1 = mu * np.concatenate([t1, lam * np.cross(r, t1)], axis=-1)
    b2 = mu * np.concatenate([t2, lam * np.cross(r, t2)], axis=-1)
    return a, np.stack([b1, b2], axis=-1)


def _edge_dirs(num_edges: int) -> np.ndarray:
    theta = 2.0 * np.pi * np.arange(num_edges) / num_edges
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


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
    w = a[:, :, None, :] + np.einsum("bmij,kj->bmki", Bt, _edge_dirs(num_edges))
    return w if batched else w[0]


# --------------------------------------------------------------------- exact (qhull)


def _hull_epsilon(w: np.ndarray) -> float:
    """Distance from the origin to the nearest facet of conv(w), 0 if not strictly inside."""
    try:
        eq = ConvexHull(w).equations
    except QhullError:
        try:  # nearly degenerate but full-dimensional inputs: joggle
            eq = ConvexHull(w, qhull_options="QJ").equations
        except QhullError:
            return 0.0  # flat: the hull has no interior
    eps = -eq[:, -1].max()
    return float(eps) if eps > _ZERO else 0.0


def epsilon_exact(points, normals, *, mu, num_edges=8, torque_scale=None, center=None):
    """Ferrari–Canny epsilon by ``scipy.spatial.ConvexHull`` on each grasp (the reference).

    Same arguments and conventions as :func:`epsilon`; returns (B,) or a float.
    """
    w = contact_wrenches(points, normals, mu=mu, num_edges=num_edges,
                         torque_scale=torque_scale, center=center)
    if w.ndim == 3:
        return _hull_epsilon(w.reshape(-1, 6))
    return np.array([_hull_epsilon(g.reshape(-1, 6)) for g in w])


# ------------------------------------------------------- exact, vectorised, m = 3
#
# A facet is {w : u·w = b} with u·w <= b on every edge wrench; its distance from the
# origin is b/|u| (negative: the origin is outside). With C = [B_0 B_1 B_2] (6x6, the
# tangent wrench directions) invertible, write z = Cᵀu = (v_0, v_1, v_2), v_i ∈ R²:
# contact i's support is u·a_i + max_k v_i·e_k, with u·a_i = z·α_i, α_i = C⁻¹a_i, and
# |u|² = zᵀ(CᵀC)⁻¹z. The facet meets each contact's edge polygon in a face (nothing, a
# vertex, an edge, the whole polygon; dimension d_i) and spans 5-D only if
# Σ(d_i + 1) >= 6, so in general position every facet has one of three types:
#   (edge, edge, edge)        v_i = s_i m_{k_i}, all s_i >= 0              E³ candidates
#   (polygon, edge, vertex)   v_i = 0, v_j = s_j m_{k_j}, v_l in cone(q)  6E² candidates
#   (polygon, polygon, -)     v_i = v_j = 0, contact l below the plane     3 candidates
# Each type's equal-support conditions are a 3x3 (2x2) linear system M x = b·1, solved
# homogeneously as x = adj(M)·1, b = det(M), which also covers facets through the
# origin (b = 0: a pair of contacts squeezing along their joining line). A candidate
# whose sign conditions hold with x reversed is the same facet seen from -u.

_SIGN_TOL = 1e-9
_NULL_TOL = 1e-12


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _epsilon3_block(a, Bt, num_edges):
    """Exact epsilon for a block of three-contact grasps; NaN where C is singular."""
    nb = a.shape[0]
    C = Bt.transpose(0, 2, 1, 3).reshape(nb, 6, 6)  # columns (contact, tangent)
    U, S, Vt = np.linalg.svd(C)
    ok = S[:, -1] > 1e-9 * np.maximum(S[:, 0], 1e-300)
    out = np.full(nb, np.nan)
    if not np.any(ok):
        return out
    U, S, Vt, a = U[ok], S[ok], Vt[ok], a[ok]
    V = Vt.transpose(0, 2, 1)
    Cinv = (V / S[:, None, :]) @ U.transpose(0, 2, 1)
    G = (V / S[:, None, :] ** 2) @ Vt  # (CᵀC)⁻¹
    alpha = (a @ Cinv.transpose(0, 2, 1)).reshape(-1, 3, 3, 2)  # [b, row i, block j]
    Gb = G.reshape(-1, 3, 2, 3, 2).transpose(0, 1, 3, 2, 4)  # [b, j, l, 2, 2]

    e = _edge_dirs(num_edges)
    mids = 0.5 * (e + np.roll(e, -1, axis=0))  # edge k joins vertices k, k+1
    rho2 = float(np.cos(np.pi / num_edges) ** 2)  # |m_k|²
    # col[b, j, k, i] = α_i^j · m_k + δ_ij ρ²: column j of the system, edge k_j.
    col = (alpha @ mids.T).transpose(0, 2, 3, 1) + rho2 * np.eye(3)[None, :, None, :]
    Q = mids @ Gb @ mids.T  # m_kᵀ G_jl m_n, (b, j, l, k, n)

    # Cheap types first: a facet with a negative offset already means epsilon = 0.
    nearest = np.minimum(_polygon_polygon(alpha, Gb, e),
                         _polygon_edge_vertex(col, alpha, Gb, Q, e, mids))
    alive = np.flatnonzero(nearest > 0)
    if alive.size:
        nearest[alive] = np.minimum(nearest[alive], _edge_edge_edge(col[alive], Q[alive]))
    out[ok] = np.where(np.isfinite(nearest), np.where(nearest > _ZERO, nearest, 0.0), np.nan)
    return out


def _min_offset(b, norm2, pos, neg, null):
    """Per-grasp minimum signed facet distance over candidates (+inf if none is a facet)."""
    d = b / np.sqrt(np.where(null, 1.0, norm2))
    d = np.where(pos, d, np.where(neg, -d, np.inf))
    d[null] = np.inf
    return d.reshape(len(d), -1).min(axis=1)


def _edge_edge_edge(col, Q):
    """(edge, edge, edge): x = (s_0, s_1, s_2) = adj(M)·1, M = [col_0(k0) col_1(k1) col_2(k2)]."""
    nb, _, E, _ = col.shape
    c0, c1, c2 = col[:, 0], col[:, 1], col[:, 2]  # (b, E, 3)
    X12 = _cross(c1[:, :, None], c2[:, None, :])  # (b, k1, k2, 3)
    D = (c0 @ X12.reshape(nb, E * E, 3).transpose(0, 2, 1)).reshape(nb, E, E, E)
    s0 = X12.sum(-1)[:, None, :, :]
    s1 = _cross(c2[:, None, :], c0[:, :, None]).sum(-1)[:, :, None, :]  # (b, k0, -, k2)
    s2 = _cross(c0[:, :, None], c1[:, None, :]).sum(-1)[:, :, :, None]
    lo = np.minimum(np.minimum(s0, s1), s2)
    hi = np.maximum(np.maximum(s0, s1), s2)
    big = np.maximum(hi, -lo)
    tol = _SIGN_TOL * big
    d0 = np.arange(E)
    norm2 = (s0 * s0 * Q[:, 0, 0, d0, d0][:, :, None, None]
             + s1 * s1 * Q[:, 1, 1, d0, d0][:, None, :, None]
             + s2 * s2 * Q[:, 2, 2, d0, d0][:, None, None, :]
             + 2 * s0 * s1 * Q[:, 0, 1][:, :, :, None]
             + 2 * s0 * s2 * Q[:, 0, 2][:, :, None, :]
             + 2 * s1 * s2 * Q[:, 1, 2][:, None, :, :])
    null = big <= _NULL_TOL * big.reshape(nb, -1).max(axis=1)[:, None, None, None]
    return _min_offset(D, norm2, lo >= -tol, hi <= tol, null)


def _polygon_edge_vertex(col, alpha, Gb, Q, e, mids):
    """(polygon i, edge j, vertex l): unknowns (s_j, v_l), rows ordered (i, j, l)."""
    nb, _, E, _ = col.shape
    ones = np.ones(3)
    dprev, dnext = e - np.roll(e, 1, axis=0), e - np.roll(e, -1, axis=0)
    d0 = np.arange(E)
    nearest = np.full(nb, np.inf)
    for i, j, l in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        rows = [i, j, l]
        cj = col[:, j][:, :, rows]  # (b, kj, 3)
        K = np.repeat(alpha[:, rows, l, :][:, None], E, axis=1)  # (b, q, 3, 2)
        K[:, :, 2, :] += e[None]  # row l meets vertex q of contact l
        K1, K2 = K[..., 0], K[..., 1]
        X = _cross(K1, K2)
        # one matmul for the determinant and both cofactor columns: (b, kj, 3q)
        R = cj @ np.concatenate([X, _cross(ones, K2), _cross(K1, ones)], axis=1).transpose(0, 2, 1)
        Dv, v0, v1 = R[:, :, :E], R[:, :, E:2 * E], R[:, :, 2 * E:]
        sj = X.sum(-1)[:, None, :]
        # v in the normal cone of vertex q: v·(e_q - e_{q±1}) >= 0
        g_prev = v0 * dprev[:, 0] + v1 * dprev[:, 1]
        g_next = v0 * dnext[:, 0] + v1 * dnext[:, 1]
        big = np.maximum(np.abs(sj), np.sqrt(v0 * v0 + v1 * v1))
        tol = _SIGN_TOL * big
        lo = np.minimum(np.minimum(sj, g_prev), g_next)
        hi = np.maximum(np.maximum(sj, g_prev), g_next)
        mG = mids @ Gb[:, j, l]  # m_kᵀ G_jl, (b, kj, 2)
        Gll = Gb[:, l, l]
        norm2 = (sj * sj * Q[:, j, j, d0, d0][:, :, None]
                 + 2 * sj * (mG[:, :, 0, None] * v0 + mG[:, :, 1, None] * v1)
                 + v0 * v0 * Gll[:, 0, 0, None, None] + v1 * v1 * Gll[:, 1, 1, None, None]
                 + 2 * v0 * v1 * Gll[:, 0, 1, None, None])
        null = big <= _NULL_TOL * big.reshape(nb, -1).max(axis=1)[:, None, None]
        nearest = np.minimum(nearest, _min_offset(Dv, norm2, lo >= -tol, hi <= tol, null))
    return nearest


def _polygon_polygon(alpha, Gb, e):
    """(polygon i, polygon j, contact l below the plane): unknown v_l."""
    nearest = np.full(len(alpha), np.inf)
    for l in range(3):
        i, j = [c for c in range(3) if c != l]
        A2 = alpha[:, [i, j], l, :]  # (b, 2, 2)
        det = A2[:, 0, 0] * A2[:, 1, 1] - A2[:, 0, 1] * A2[:, 1, 0]
        v = np.stack([A2[:, 1, 1] - A2[:, 0, 1], A2[:, 0, 0] - A2[:, 1, 0]], axis=-1)
        base = np.einsum("bd,bd->b", alpha[:, l, l], v)
        proj = v @ e.T  # (b, E)
        big = np.linalg.norm(v, axis=-1)
        tol = _SIGN_TOL * (np.abs(det) + np.abs(base) + big)
        pos = base + proj.max(-1) <= det + tol
        neg = base + proj.min(-1) >= det - tol
        norm2 = np.einsum("bd,bde,be->b", v, Gb[:, l, l], v)
        null = big <= _NULL_TOL * (np.abs(det) + np.abs(base) + 1.0)
        nearest = np.minimum(nearest, _min_offset(det[:, None], norm2[:, None], pos[:, None],
                                                  neg[:, None], null[:, None]))
    return nearest


def epsilon(points, normals, *, mu, num_edges=8, torque_scale=None, center=None):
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
        center: torque reference (3,) or (B, 3), m; default the object-frame origin
            (which should be the centre of mass).

    Returns:
        (B,) epsilon >= 0 (a float for (m, 3) input); 0 when the origin is not strictly
        inside the wrench space (no force closure). Distances below 1e-12 count as 0:
        they are round-off of a facet through the origin (e.g. two contacts squeezing
        along the line that joins them).

    Three contacts use an exact vectorised facet enumeration (agrees with
    :func:`epsilon_exact` to round-off; grasps whose tangent wrenches are linearly
    dependent drop to the exact hull). One or two contacts always give 0 (their
    wrenches span at most 5 dimensions); four or more use :func:`epsilon_exact`.
    """
    mu, num_edges = _check_params(mu, num_edges)
    p, n, batched = _as_contacts(points, normals)
    B, m = p.shape[:2]
    if m <= 2 or mu == 0.0 and m < 7:
        # m <= 2: at most 2·2 + 1 = 5 affine dimensions. mu = 0: m points in 6-D.
        eps = np.zeros(B)
    elif m == 3:
        a, Bt = _cone_parts(p, n, mu, center, torque_scale)
        eps = np.empty(B)
        for s in range(0, B, _CHUNK):
            eps[s:s + _CHUNK] = _epsilon3_block(a[s:s + _CHUNK], Bt[s:s + _CHUNK], num_edges)
        redo = np.flatnonzero(np.isnan(eps))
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

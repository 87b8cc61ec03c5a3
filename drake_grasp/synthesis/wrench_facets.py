"""Exact Ferrari–Canny epsilon for three contacts, vectorised over a batch of grasps.

Used by :func:`drake_grasp.synthesis.quality.epsilon`; see there for the conventions
(edge wrenches ``a_i + B_i e_k`` with unit normal force, outward normals). The
derivation of the facet enumeration is in the comment below.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ZERO_OFFSET", "edge_dirs", "epsilon3"]

# Offsets below this are round-off of facets through the origin: not strictly inside.
ZERO_OFFSET = 1e-12


def edge_dirs(num_edges: int) -> np.ndarray:
    """Unit vectors e_k = (cos θ_k, sin θ_k), θ_k = 2πk/num_edges: the cone edges in (t1, t2)."""
    theta = 2.0 * np.pi * np.arange(num_edges) / num_edges
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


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
# origin (b = 0, e.g. the hull of two contacts' polygons when it contains the origin and
# the third contact lies to one side). A candidate
# whose sign conditions hold with x reversed is the same facet seen from -u.

_SIGN_TOL = 1e-9
_NULL_TOL = 1e-12
_SMALL_BATCH = 48  # grasps: up to this many, the vectorised (i, j, l) of _polygon_edge_vertex


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def epsilon3(a, Bt, num_edges, signed=False):
    """Exact epsilon of three-contact grasps; NaN where the tangent wrenches are dependent.

    Args:
        a: cone-axis wrenches (b, 3, 6) (normal force 1).
        Bt: tangent wrench directions (b, 3, 6, 2), mu included.
        num_edges: edges per friction cone.
        signed: for a grasp that is not force closure, return the most negative offset
            among the (polygon, polygon) and (polygon, edge, vertex) facets (< 0: how far
            the origin lies beyond that facet, a measure of how far the grasp is from
            force closure) instead of 0. Force-closure grasps get epsilon either way.
    """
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

    e = edge_dirs(num_edges)
    mids = 0.5 * (e + np.roll(e, -1, axis=0))  # edge k joins vertices k, k+1
    rho2 = float(np.cos(np.pi / num_edges) ** 2)  # |m_k|²
    # col[b, j, k, i] = α_i^j · m_k + δ_ij ρ²: column j of the system, edge k_j.
    col = (alpha @ mids.T).transpose(0, 2, 3, 1) + rho2 * np.eye(3)[None, :, None, :]
    Q = mids @ Gb @ mids.T  # m_kᵀ G_jl m_n, (b, j, l, k, n)

    # Cheap types first: a facet with a negative offset already means epsilon = 0.
    # Small batches (the hill climbing's): the six (i, j, l) on one axis, fewer numpy calls;
    # large ones (benchmarks/quality.py): one at a time, the arrays stay in cache.
    pev = _polygon_edge_vertex if len(col) <= _SMALL_BATCH else _polygon_edge_vertex_loop
    nearest = np.minimum(_polygon_polygon(alpha, Gb, e), pev(col, alpha, Gb, Q, e, mids))
    alive = np.flatnonzero(nearest > 0)
    if alive.size:
        nearest[alive] = np.minimum(nearest[alive], _edge_edge_edge(col[alive], Q[alive]))
    keep = (nearest > ZERO_OFFSET) | (signed & (nearest < 0))
    out[ok] = np.where(np.isfinite(nearest), np.where(keep, nearest, 0.0), np.nan)
    return out


def _min_offset(b, norm2, pos, neg, null):
    """Per-grasp minimum signed facet distance over candidates (+inf if none is a facet)."""
    # |u|² = zᵀ(CᵀC)⁻¹z > 0 in exact arithmetic, but the expanded quadratic form can
    # round to <= 0 for a nearly degenerate candidate. Its distance is then unknown: NaN
    # (without sqrt's RuntimeWarning), which sends the grasp to the exact hull in epsilon().
    d = b / np.sqrt(np.where(null, 1.0, np.where(norm2 > 0, norm2, np.nan)))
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


_PEV = np.array([(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)])  # (i, j, l)
_PEV_ROWS = (_PEV[:, :, None] == np.arange(3)).astype(float)  # one-hot: row r of permutation p is contact c


def _polygon_edge_vertex(col, alpha, Gb, Q, e, mids):
    """(polygon i, edge j, vertex l): unknowns (s_j, v_l), rows ordered (i, j, l).

    All six (i, j, l) at once, on a permutation axis p (one pass of numpy calls, not six).
    """
    nb, _, E, _ = col.shape
    J, L = _PEV[:, 1], _PEV[:, 2]
    ones = np.ones(3)
    dprev, dnext = e - np.roll(e, 1, axis=0), e - np.roll(e, -1, axis=0)
    d0 = np.arange(E)
    cj = np.einsum("bpkc,prc->bpkr", col[:, J], _PEV_ROWS)  # (b, p, kj, 3), rows (i, j, l)
    K = np.repeat(alpha[:, _PEV, L[:, None], :][:, :, None], E, axis=2)  # (b, p, q, 3, 2)
    K[:, :, :, 2, :] += e  # row l meets vertex q of contact l
    K1, K2 = K[..., 0], K[..., 1]
    X = _cross(K1, K2)
    # one matmul for the determinant and both cofactor columns: (b, p, kj, 3q)
    R = cj @ np.concatenate([X, _cross(ones, K2), _cross(K1, ones)], axis=2).swapaxes(-1, -2)
    Dv, v0, v1 = R[..., :E], R[..., E:2 * E], R[..., 2 * E:]
    sj = X.sum(-1)[:, :, None, :]
    # v in the normal cone of vertex q: v·(e_q - e_{q±1}) >= 0
    g_prev = v0 * dprev[:, 0] + v1 * dprev[:, 1]
    g_next = v0 * dnext[:, 0] + v1 * dnext[:, 1]
    big = np.maximum(np.abs(sj), np.sqrt(v0 * v0 + v1 * v1))
    tol = _SIGN_TOL * big
    lo = np.minimum(np.minimum(sj, g_prev), g_next)
    hi = np.maximum(np.maximum(sj, g_prev), g_next)
    mG = mids @ Gb[:, J, L]  # m_kᵀ G_jl, (b, p, kj, 2)
    Gll = Gb[:, L, L]  # (b, p, 2, 2)
    Qjj = Q[:, J, J][:, :, d0, d0]  # (b, p, kj)
    norm2 = (sj * sj * Qjj[..., None]
             + 2 * sj * (mG[..., 0, None] * v0 + mG[..., 1, None] * v1)
             + v0 * v0 * Gll[:, :, 0, 0, None, None] + v1 * v1 * Gll[:, :, 1, 1, None, None]
             + 2 * v0 * v1 * Gll[:, :, 0, 1, None, None])
    null = big <= _NULL_TOL * big.reshape(nb, len(_PEV), -1).max(axis=2)[:, :, None, None]
    return _min_offset(Dv, norm2, lo >= -tol, hi <= tol, null)


def _polygon_edge_vertex_loop(col, alpha, Gb, Q, e, mids):
    """:func:`_polygon_edge_vertex`, one (i, j, l) at a time (faster for large batches: smaller arrays)."""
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

"""Master–slave enclose planning (preshape paper §1, §4.1, §6) and an inter-finger
collision check on the numpy finger models.

The master's knots come from the Newton iteration with the preshape's Preshape
Jacobian; each slave's fingertip target at knot ``k`` follows from the coupling,
``x_i^k = x_i^0 + P_i (p_d(q_m^k) - p_d(q_m^0))`` (the integrated form of
``v_i = P_i J_d w_m``), and its joints from a damped least-squares IK warm-started at
knot ``k - 1``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from drake_grasp.enclose.knots import KnotResult, KnotStatus, default_model, plan_knots
from drake_grasp.enclose.momentum import MomentumModel
from drake_grasp.enclose.preshape import Preshape, preshape_jacobian
from drake_grasp.enclose.small_linalg import solve_small


def solve_ik(finger, q_start, target, *, tol: float = 1e-9, max_iter: int = 30,
             damping: float = 1e-6) -> tuple[np.ndarray, float]:
    """Joints placing ``finger``'s tip at ``target`` (damped least squares, clipped to the
    joint limits), warm-started at ``q_start``. Returns ``(q, remaining error in m)``."""
    if getattr(finger, "dim", 0) == 3 and hasattr(finger, "_jac_lists"):
        return _solve_ik_chain(finger, q_start, target, tol, max_iter, damping)
    q = np.asarray(q_start, dtype=float).copy()
    target = np.asarray(target, dtype=float)
    lo, hi = finger.lower, finger.upper
    e = target - finger.point(q)
    err = math.sqrt(float(e @ e))
    lam2 = damping * damping
    for _ in range(max_iter):
        if err <= tol:
            break
        J = finger.point_jacobian(q)
        A = J @ J.T
        A[np.diag_indices(A.shape[0])] += lam2
        dq = J.T @ solve_small(A, e)
        for _ in range(20):
            qn = np.minimum(np.maximum(q + dq, lo), hi)
            en = target - finger.point(qn)
            errn = math.sqrt(float(en @ en))
            if errn < err:
                break
            dq = 0.5 * dq
        else:
            break
        stalled = errn > 0.9 * err and not np.array_equal(qn, q + dq)  # clipped and creeping
        q, e, err = qn, en, errn
        if stalled:
            break
    return q, err


def _solve_ik_chain(chain, q_start, target, tol, max_iter, damping):
    """:func:`solve_ik` for a spatial :class:`~.chain.SerialChain` in scalar arithmetic
    (the same iteration step for step; a slave IK runs at every knot, so numpy's per-call
    overhead on 3 x 4 matrices dominated the planner)."""
    q = tuple(q_start.tolist()) if isinstance(q_start, np.ndarray) else tuple(float(x) for x in q_start)
    lo, hi = chain.lower.tolist(), chain.upper.tolist()
    tx, ty, tz = target.tolist() if isinstance(target, np.ndarray) else (float(x) for x in target)
    fused = getattr(chain, "_tip_jacobian", None)  # tip and Jacobian in one compiled call
    if fused is not None:
        last = chain._tip_jacobian_last  # the previous IK of this chain ended where this one starts
        state = last[1] if last is not None and last[0] == q else fused(q)  # (x, y, z, cols) at q
        px, py, pz, cols = state
    else:
        px, py, pz = chain._bundle(q)[2]
    ex, ey, ez = tx - px, ty - py, tz - pz
    err = math.sqrt(ex * ex + ey * ey + ez * ez)
    lam2 = damping * damping
    for _ in range(max_iter):
        if err <= tol:
            break
        if fused is None:
            cols = chain._jac_lists(q, None)[2]
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        for jx, jy, jz in cols:
            a00 += jx * jx
            a01 += jx * jy
            a02 += jx * jz
            a11 += jy * jy
            a12 += jy * jz
            a22 += jz * jz
        a00 += lam2
        a11 += lam2
        a22 += lam2
        c0, c1, c2 = a11 * a22 - a12 * a12, a12 * a02 - a01 * a22, a01 * a12 - a11 * a02
        det = a00 * c0 + a01 * c1 + a02 * c2
        if det == 0.0:
            break
        y0 = (c0 * ex + c1 * ey + c2 * ez) / det
        y1 = (c1 * ex + (a00 * a22 - a02 * a02) * ey + (a02 * a01 - a00 * a12) * ez) / det
        y2 = (c2 * ex + (a01 * a02 - a00 * a12) * ey + (a00 * a11 - a01 * a01) * ez) / det
        dq = [jx * y0 + jy * y1 + jz * y2 for jx, jy, jz in cols]
        for _ in range(20):
            full = tuple(map(float.__add__, q, dq))
            qn = tuple(map(min, map(max, full, lo), hi))
            if fused is not None:
                px, py, pz, cols_n = fused(qn)
            else:
                px, py, pz = chain._bundle(qn)[2]
            nx, ny, nz = tx - px, ty - py, tz - pz
            errn = math.sqrt(nx * nx + ny * ny + nz * nz)
            if errn < err:
                break
            dq = [0.5 * d for d in dq]
        else:
            break
        stalled = errn > 0.9 * err and qn != full  # clipped and creeping
        q, ex, ey, ez, err = qn, nx, ny, nz, errn
        if fused is not None:
            cols = cols_n
            state = (px, py, pz, cols)
        if stalled:
            break
    if fused is not None:
        chain._tip_jacobian_last = (q, state)
    return np.array(q), err


@dataclass(frozen=True)
class GraspPlan:
    """Knots for every finger (master first), the master's :class:`KnotResult`, and the
    largest slave coupling violation along the path (m)."""

    status: KnotStatus
    master: KnotResult
    knots: tuple[np.ndarray, ...]
    constraint_error: float
    message: str = ""

    @property
    def converged(self) -> bool:
        return self.status is KnotStatus.CONVERGED


def plan_grasp(master, contact, preshape: Preshape, model: MomentumModel | None = None, *,
               use_preshape_jacobian: bool = True, tol: float = 1e-6, max_iter: int = 200,
               slave_tol: float = 1e-7, exact_tail: float = 0.0) -> GraspPlan:
    """Plan the enclose motion of all fingers.

    Args:
        master: the master finger; it starts at ``preshape.q_master0``.
        contact: the master fingertip's contact point (m, hand frame).
        preshape: couplings and coefficients (:mod:`.preshape2d`, :mod:`.preshape3d`).
        model: momentum model (default per finger dimension).
        use_preshape_jacobian: iterate with ``J_x`` (True) or the master's ``dG/dq``.
        slave_tol: a slave that misses its coupled target by more than this (m) makes
            the plan ``unreachable``.
        exact_tail: the master's last fraction of the approach taken by exact Newton
            steps (:func:`~.knots.plan_knots`); 0: the Preshape Jacobian to the end.
    """
    model = default_model(master) if model is None else model
    contact = np.asarray(contact, dtype=float)
    jac = (lambda q: preshape_jacobian(master, q, contact, model, preshape)) if use_preshape_jacobian else None
    res = plan_knots(master, preshape.q_master0, contact, model, jacobian=jac, tol=tol, max_iter=max_iter,
                     exact_tail=exact_tail)
    all_knots = [res.knots]
    worst = 0.0
    status, message = res.status, res.message
    # knots outer, slaves inner: the master's forward kinematics at a knot is computed
    # once (SerialChain caches the last configuration) for every coupling
    x0s = [c.finger.point(c.q0) for c in preshape.couplings]
    p0s = [master.point(preshape.q_master0, c.driver) for c in preshape.couplings]
    slave_knots = [[c.q0] for c in preshape.couplings]
    misses = [0.0] * len(preshape.couplings)
    for qm in res.knots[1:]:
        for i, c in enumerate(preshape.couplings):
            target = x0s[i] + c.P @ (master.point(qm, c.driver) - p0s[i])
            q, err = solve_ik(c.finger, slave_knots[i][-1], target, tol=0.1 * slave_tol)
            misses[i] = max(misses[i], err)
            slave_knots[i].append(q)
    all_knots += [np.array(ks) for ks in slave_knots]
    for i, c in enumerate(preshape.couplings, start=1):
        worst = max(worst, misses[i - 1])
        if worst > slave_tol and status is KnotStatus.CONVERGED:
            status = KnotStatus.UNREACHABLE
            message = f"slave {i} ({c.finger.name}) cannot follow its coupling (miss {worst:.3g} m)"
    return GraspPlan(status, res, tuple(all_knots), worst, message)


def segment_distance(p1, q1, p2, q2) -> float:
    """Smallest distance between segments ``p1 q1`` and ``p2 q2`` (Ericson, RTCD §5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = d1 @ d1, d2 @ d2, d2 @ r
    eps = 1e-18
    if a <= eps and e <= eps:
        return float(np.linalg.norm(r))
    if a <= eps:
        s, t = 0.0, np.clip(f / e, 0.0, 1.0)
    else:
        c = d1 @ r
        if e <= eps:
            s, t = np.clip(-c / a, 0.0, 1.0), 0.0
        else:
            b = d1 @ d2
            den = a * e - b * b
            s = np.clip((b * f - c * e) / den, 0.0, 1.0) if den > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = np.clip(-c / a, 0.0, 1.0), 0.0
            elif t > 1.0:
                s, t = np.clip((b - c) / a, 0.0, 1.0), 1.0
    return float(np.linalg.norm(p1 + d1 * s - (p2 + d2 * t)))


def finger_clearance(fingers, qs, *, link_radius: float, tip_radius: float) -> float:
    """Smallest gap (m) between the link capsules and tip spheres of different fingers;
    negative means interpenetration."""
    polys = [f.segments(np.asarray(q, float)) for f, q in zip(fingers, qs)]
    best = np.inf
    for a, b in itertools.combinations(range(len(polys)), 2):
        pa, pb = polys[a], polys[b]
        for i in range(len(pa) - 1):
            for j in range(len(pb) - 1):
                best = min(best, segment_distance(pa[i], pa[i + 1], pb[j], pb[j + 1]) - 2 * link_radius)
        for tip, other in ((pa[-1], pb), (pb[-1], pa)):
            for j in range(len(other) - 1):
                best = min(best, segment_distance(tip, tip, other[j], other[j + 1]) - tip_radius - link_radius)
        best = min(best, float(np.linalg.norm(pa[-1] - pb[-1])) - 2 * tip_radius)
    return float(best)


def plan_clearance(fingers, plan: GraspPlan, *, link_radius: float, tip_radius: float,
                   substeps: int = 4) -> float:
    """Smallest :func:`finger_clearance` over the knots and ``substeps`` points between them."""
    best = np.inf
    K = len(plan.knots[0])
    for k in range(K):
        for s in range(substeps if k < K - 1 else 1):
            w = s / substeps
            qs = [kn[k] if w == 0 else (1 - w) * kn[k] + w * kn[k + 1] for kn in plan.knots]
            best = min(best, finger_clearance(fingers, qs, link_radius=link_radius, tip_radius=tip_radius))
    return best

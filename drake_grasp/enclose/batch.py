"""Batched kinematics for the trajectory samples of :func:`~.hand_plan.plan_enclose`.

A plan's knots are few (5–14); its trajectory has 100 samples, and at every sample the
master's fingertip (or driver point) is evaluated and every slave is placed on its coupled
target. Per sample in Python that cost 6–10 ms per finger; here every sample is done at
once on ``(S, n)`` joint arrays.

* :func:`points` — forward kinematics of a :class:`~.chain.SerialChain` with axis-aligned
  joints (every Allegro joint) for ``S`` configurations at once. Consecutive joints about
  the same axis are one *run*: inside it the frame turns by the cumulative angle, so the
  run's offsets are ``cos``/``sin`` of a cumulative sum times constant vectors.
* :func:`slave_samples` — the slaves' configurations at the samples. The slave has four
  joints for a three-dimensional target, one too many; the sample's value of one joint is
  taken from the joint-linear interpolation of the slave's knots (the distal joint of
  index/middle/ring, the thumb's rotation joint 12), and the other three follow in closed
  form (an abduction joint and a planar two-link chain). So at a knot the sample is the
  knot, between knots the redundant joint moves linearly, and the coupling holds to
  round-off. A sample the closed form cannot serve (target out of reach, a joint limit)
  falls back to the damped least-squares IK (:func:`~.master_slave.solve_ik`) from the
  interpolated configuration.
* :func:`slave_samples_reference` — the same definition, sample by sample, by Newton's
  method on the three free joints (a different algorithm for the same unique solution;
  the tests require the two to agree to 1e-9 rad).
"""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.enclose.master_slave import solve_ik

IK_TOL = 1e-9  # m: a closed-form sample that misses its target by more falls back to the DLS IK
LIMIT_SLACK = 1e-12  # rad: round-off past a joint limit (a knot at its limit) is clipped, not refused


def _plan(chain, j):
    """Runs of equal joint axes up to point ``j`` (``None``: the fingertip), cached on the chain."""
    cache = chain.__dict__.setdefault("_batch_plans", {})
    if j in cache:
        return cache[j]
    aligned = getattr(chain, "_aligned", None)
    if aligned is None:
        cache[j] = None
        return None
    upto = chain.n if j is None else j
    ext = [np.asarray(o, float) for o in chain.offsets[:upto]]
    ext.append(np.asarray(chain.tip if j is None else chain.offsets[j], float))
    p0 = chain.base_p + chain.base_R @ ext[0]
    runs, r = [], 0
    while r < upto:
        e = r
        while e + 1 < upto and aligned[e + 1] == aligned[r]:
            e += 1
        k, sign = aligned[r]
        O = np.array(ext[r + 1:e + 2])  # offsets applied after each joint of the run
        iu, iw = (k + 1) % 3, (k + 2) % 3
        ou, ow, ok = O[:, iu], O[:, iw], float(O[:, k].sum())
        if not runs:  # the first run's axis column is the base's: a constant shift
            p0, ok = p0 + ok * chain.base_R[:, k], 0.0
        runs.append([r, e + 1, k, sign, ou if ou.any() else None, ow if ow.any() else None, ok])
        r = e + 1
    # which of its two turned columns each run must update for the runs after it
    need: set = set()
    for run in reversed(runs):
        _, _, k, _, ou, ow, ok = run
        iu, iw = (k + 1) % 3, (k + 2) % 3
        run.append((iu in need, iw in need))
        if iu in need or iw in need:
            need |= {iu, iw}
        if ou is not None or ow is not None:
            need |= {iu, iw}
        if ok:
            need.add(k)
    cache[j] = (p0, [tuple(run) for run in runs])
    return cache[j]


def points(chain, Q, j: int | None = None) -> np.ndarray:
    """``chain.point(q, j)`` for every row of ``Q`` (``S x n``), as ``S x 3`` (m).

    Equal to the scalar forward kinematics to round-off; chains without axis-aligned joints
    are evaluated row by row.
    """
    Q = np.asarray(Q, dtype=float)
    plan = _plan(chain, j)
    if plan is None:
        return np.array([chain.point(q, j) for q in Q]).reshape(len(Q), 3)
    p0, runs = plan
    cols = [chain.base_R[:, 0], chain.base_R[:, 1], chain.base_R[:, 2]]
    p = np.broadcast_to(p0, (len(Q), 3))
    for r, e, k, sign, ou, ow, ok, (new_u, new_w) in runs:
        phi = Q[:, r] if e == r + 1 else np.cumsum(Q[:, r:e], axis=1)
        if sign < 0:
            phi = -phi
        C, S = np.cos(phi), np.sin(phi)
        u, w = cols[(k + 1) % 3], cols[(k + 2) % 3]
        if e == r + 1:
            C, S = C[:, None], S[:, None]
        if ou is not None or ow is not None:
            du = (C @ ou if ou is not None else 0.0) - (S @ ow if ow is not None else 0.0)
            dw = (S @ ou if ou is not None else 0.0) + (C @ ow if ow is not None else 0.0)
            p = p + _outer(du, u) + _outer(dw, w)
        if ok:
            p = p + ok * cols[k]
        if new_u or new_w:
            cT, sT = C[:, -1:], S[:, -1:]
            if new_u:
                cols[(k + 1) % 3] = cT * u + sT * w
            if new_w:
                cols[(k + 2) % 3] = cT * w - sT * u
    return p if p.flags.writeable else np.array(p)


def _outer(d, col):
    if np.ndim(d) == 0:
        return d * col
    return d[:, None] * col


# --- the slaves at the samples ---------------------------------------------------------

def _structure(chain):
    """How ``chain`` splits into a fixed joint, an abduction joint and a planar two-link
    chain, or None. ``("last", ...)``: index/middle/ring (joints z, y, y, y; the distal joint
    is fixed); ``("first", ...)``: the thumb (joints -x, z, y, y; joint 12 is fixed)."""
    cache = chain.__dict__.setdefault("_batch_structure", {})
    if "s" in cache:
        return cache["s"]
    out = None
    aligned, off, tip = getattr(chain, "_aligned", None), np.asarray(chain.offsets), np.asarray(chain.tip)
    if aligned is not None and chain.n == 4:
        def on_z(v):
            return abs(v[0]) < 1e-15 and abs(v[1]) < 1e-15
        if (aligned[0] == (2, 1.0) and aligned[1:] == ((1, 1.0),) * 3 and not off[0].any()
                and on_z(off[1]) and on_z(off[2]) and abs(off[3][1]) < 1e-15 and abs(tip[1]) < 1e-15):
            out = ("last", float(off[1][2]), float(off[2][2]), off[3].copy(), tip.copy())
        elif (aligned[1] == (2, 1.0) and aligned[2:] == ((1, 1.0),) * 2 and on_z(off[2])
              and on_z(off[3]) and on_z(tip)):
            out = ("first", float(off[2][2]), float(off[3][2]), float(tip[2]))
    cache["s"] = out
    return out


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _abduction_planar(t, a_ref, h, la, lb, phi, beta_ref):
    """Joint angles ``(a, th1, th2 + phi)`` placing ``Rz(a) [(0, 0, h) + la (s1, 0, c1) +
    lb (sin(th1 + beta), 0, cos(th1 + beta))]`` at ``t`` (``S x 3``), on the branches of the
    reference angles; ``ok`` False where the target is out of reach."""
    tx, ty, tz = t[:, 0], t[:, 1], t[:, 2]
    a = np.arctan2(ty, tx)
    X = np.hypot(tx, ty)
    flip = np.abs(_wrap(a - a_ref)) > 0.5 * np.pi  # the tip on the other side of the axis
    if flip.any():
        a = np.where(flip, _wrap(a + np.pi), a)
        X = np.where(flip, -X, X)
    Z = tz - h
    cb = (X * X + Z * Z - la * la - lb * lb) / (2.0 * la * lb)
    ok = np.abs(cb) <= 1.0
    beta = np.arccos(np.clip(cb, -1.0, 1.0))
    beta = np.where(beta_ref < 0, -beta, beta)
    th1 = np.arctan2(X, Z) - np.arctan2(lb * np.sin(beta), la + lb * np.cos(beta))
    return a, _wrap(th1), beta, ok


def _local(chain):
    """``(key, local chain, p0, R)``: the chain with its base at the origin of its first
    joint and unrotated (fingers of one design share it: middle and ring are stacked),
    and the base ``p0 = base_p + base_R o_0``, ``R = base_R`` that maps it into the hand."""
    cache = chain.__dict__.setdefault("_batch_structure", {})
    if "local" not in cache:
        from drake_grasp.enclose.chain import SerialChain

        offsets = np.array(chain.offsets, float)
        offsets[0] = 0.0
        local = SerialChain(np.zeros(3), np.eye(3), offsets, chain.axes, chain.tip, chain.lower, chain.upper,
                            name=f"{chain.name} (local)")
        key = (offsets.tobytes(), np.asarray(chain.axes).tobytes(), np.asarray(chain.tip).tobytes(),
               chain.lower.tobytes(), chain.upper.tobytes())
        cache["local"] = (key, local, chain.base_p + chain.base_R @ chain.offsets[0], chain.base_R)
    return cache["local"]


def _closed_form(local, s, Qi, t):
    """The closed-form samples (``S x 4``) for local targets ``t`` and where they are valid."""
    if s[0] == "last":
        _, h, la, o3, tip = s
        q3 = Qi[:, 3]
        c3, s3 = np.cos(q3), np.sin(q3)
        vx, vz = o3[0] + c3 * tip[0] + s3 * tip[2], o3[2] - s3 * tip[0] + c3 * tip[2]
        lb, phi = np.hypot(vx, vz), np.arctan2(vx, vz)
        a, th1, beta, ok = _abduction_planar(t, Qi[:, 0], h, la, lb, phi, Qi[:, 2] + phi)
        Q = np.stack([a, th1, beta - phi, q3], axis=1)
    else:
        _, h, la, lb = s
        k, sign = local._aligned[0]
        q0 = Qi[:, 0]
        c0, s0 = np.cos(q0), sign * np.sin(q0)
        # the frame after joint 0: column k fixed, u' = c u + s w, w' = c w - s u (unit vectors)
        cols = [None, None, None]
        iu, iw = (k + 1) % 3, (k + 2) % 3
        cols[k] = np.eye(3)[k]
        u, w = np.zeros((len(q0), 3)), np.zeros((len(q0), 3))
        u[:, iu], u[:, iw], w[:, iw], w[:, iu] = c0, s0, c0, -s0
        cols[iu], cols[iw] = u, w
        o1 = local.offsets[1]
        d = t - (o1[0] * cols[0] + o1[1] * cols[1] + o1[2] * cols[2])
        tl = np.stack([d @ cols[k] if i == k else (d * cols[i]).sum(1) for i in range(3)], axis=1)
        a, th1, beta, ok = _abduction_planar(tl, Qi[:, 1], h, la, lb, 0.0, Qi[:, 3])
        Q = np.stack([q0, a, th1, beta], axis=1)
    ok &= ((Q >= local.lower - LIMIT_SLACK) & (Q <= local.upper + LIMIT_SLACK)).all(axis=1)  # False for NaN
    return np.minimum(np.maximum(Q, local.lower), local.upper), ok


def slave_samples(chain, Qi, targets, *, tol: float = IK_TOL) -> tuple[np.ndarray, np.ndarray]:
    """The slave's joints (``S x 4``) at its ``targets`` (``S x 3``, m) and the misses (m).

    ``Qi`` are the joint-linear interpolations of the slave's knots at the samples; their
    redundant joint is kept (module doc) and the others solved in closed form. Rows the
    closed form cannot serve (out of reach, outside the joint limits, a miss above ``tol``)
    use :func:`~.master_slave.solve_ik` from ``Qi``. Chains of another structure: the
    reference, sample by sample.
    """
    return slave_samples_many([(chain, Qi, targets)], tol=tol)[0]


def slave_samples_many(items, *, tol: float = IK_TOL) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`slave_samples` for several ``(chain, Qi, targets)`` at once; fingers of the
    same design (middle and ring) are solved as one stack."""
    out: list = [None] * len(items)
    groups: dict = {}
    for n, (chain, Qi, X) in enumerate(items):
        Qi, X = np.asarray(Qi, float), np.asarray(X, float)
        s = _structure(chain)
        if s is None:
            out[n] = slave_samples_reference(chain, Qi, X, tol=tol)
            continue
        key, local, p0, R = _local(chain)
        groups.setdefault(key, (local, s, []))[2].append((n, chain, Qi, X, (X - p0) @ R))
    for local, s, members in groups.values():
        if len(members) == 1:
            (n, chain, Qi, X, t), = members
        else:
            Qi, t = np.vstack([m[2] for m in members]), np.vstack([m[4] for m in members])
        Q, ok = _closed_form(local, s, Qi, t)
        Q = np.where(ok[:, None], Q, Qi)
        miss = np.linalg.norm(points(local, Q) - t, axis=1)  # in the finger's base frame
        bad = np.flatnonzero(~(ok & (miss <= tol)))
        row = 0
        for n, chain, Qi_n, X_n, _ in members:
            Qn, mn = Q[row:row + len(Qi_n)], miss[row:row + len(Qi_n)]
            if bad.size:
                for k in bad[(bad >= row) & (bad < row + len(Qi_n))] - row:
                    Qn[k], mn[k] = solve_ik(chain, Qi_n[k], X_n[k], tol=tol)
            out[n] = (Qn, mn)
            row += len(Qi_n)
    return out


def _free_joints(chain):
    s = _structure(chain)
    if s is None:
        return None
    return (0, 1, 2) if s[0] == "last" else (1, 2, 3)


def slave_samples_reference(chain, Qi, targets, *, tol: float = IK_TOL, max_iter: int = 50):
    """:func:`slave_samples` sample by sample: Newton's method on the three free joints
    from the interpolated configuration (the redundant joint held), to 1e-14 m. The same
    fallback rule (limits, reach, ``tol``) to :func:`~.master_slave.solve_ik`."""
    Qi, X = np.asarray(Qi, float), np.asarray(targets, float)
    free = _free_joints(chain)
    out, misses = np.empty_like(Qi), np.empty(len(Qi))
    for k, (qi, x) in enumerate(zip(Qi, X)):
        q, err, ok = qi.copy(), math.inf, free is not None
        if ok:
            for _ in range(max_iter):
                e = x - chain.point(q)
                err = float(np.linalg.norm(e))
                if err < 1e-14:
                    break
                J = chain.point_jacobian(q)[:, free]
                try:
                    dq = np.linalg.solve(J, e)
                except np.linalg.LinAlgError:
                    ok = False
                    break
                q[list(free)] += dq
                if float(np.linalg.norm(dq)) < 1e-15:
                    break
            err = float(np.linalg.norm(x - chain.point(q)))
            inside = bool((q >= chain.lower - LIMIT_SLACK).all() and (q <= chain.upper + LIMIT_SLACK).all())
            q = np.minimum(np.maximum(q, chain.lower), chain.upper)
            err = float(np.linalg.norm(x - chain.point(q)))
            ok = ok and bool(np.isfinite(q).all()) and inside and err <= tol
        if not ok:
            q, err = solve_ik(chain, qi, x, tol=tol)
        out[k], misses[k] = q, err
    return out, misses

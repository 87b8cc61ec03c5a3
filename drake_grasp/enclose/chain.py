"""Finger kinematics for the enclose planner: a spatial serial chain of revolute joints
(the planar 2-link finger of the papers is :class:`~.planar_finger.PlanarFinger`).

Both expose the same small interface, which is all the planner needs:

* ``dim`` (2 or 3), ``n`` (number of joints), ``lower``/``upper`` (rad),
* ``point(q, j=None)`` — the fingertip (``j=None``) or the origin of joint ``j`` (m),
* ``point_jacobian(q, j=None)`` — its ``dim x n`` Jacobian (m/rad),
* ``point_jacobian_derivative(q, j=None)`` — ``D`` with ``D[l] = dJ/dq_l`` (``n x dim x n``),
* ``segments(q)`` — the polyline base → joints → fingertip, for collision checks,
* ``reach_ball()`` — a ball (centre, radius) that contains every reachable fingertip.

Positions are in the hand (palm) frame, SI units.
"""

from __future__ import annotations

import math

import numpy as np


def _compile_aligned_frames(chain, jacobian: bool = False):
    """:meth:`SerialChain._frames_aligned` unrolled for one chain: straight-line code with
    the offsets' zero terms left out and no dispatch on the axis. The same floating-point
    operations in the same order (a zero term only adds a signed zero), so the results are
    bit for bit those of ``_frames_aligned`` (tested). With ``jacobian`` the function returns
    the fingertip and its Jacobian columns instead, ``(x, y, z, cols)``, as
    :meth:`SerialChain._jac_lists` computes them from the frames (for the scalar IK)."""
    cols = ("a", "b", "c")
    (a0, b0, c0), (a1, b1, c1), (a2, b2, c2) = chain._base_R_rows
    lines = ["def frames(q):",
             f"    a0, b0, c0, a1, b1, c1, a2, b2, c2 = {a0!r}, {b0!r}, {c0!r}, {a1!r}, {b1!r}, {c1!r}, "
             f"{a2!r}, {b2!r}, {c2!r}",
             "    px, py, pz = {!r}, {!r}, {!r}".format(*chain._base_p_tuple)]
    lines.append("    " + ", ".join(f"q{m}" for m in range(chain.n)) + (", = q" if chain.n == 1 else " = q"))
    # liveness of the columns: a joint's turn updates only the columns used after it
    need = {c for c, t in zip(cols, chain._tip_tuple) if t != 0.0}
    live = []
    for (ox, oy, oz), (k, _) in reversed(list(zip(chain._offsets_rows, chain._aligned))):
        u, w = cols[(k + 1) % 3], cols[(k + 2) % 3]
        live.append((u in need, w in need))
        if u in need or w in need:
            need |= {u, w}
        need.add(cols[k])
        need |= {c for c, o in zip(cols, (ox, oy, oz)) if o != 0.0}
    live.reverse()
    origins, zs = [], []
    for m, ((ox, oy, oz), (k, sign)) in enumerate(zip(chain._offsets_rows, chain._aligned)):
        for i, v in enumerate(("px", "py", "pz")):
            terms = [f"{c}{i} * {o!r}" for c, o in zip(cols, (ox, oy, oz)) if o != 0.0]
            if terms:
                lines.append(f"    {v} += " + " + ".join(terms))
        lines.append(f"    o{m} = (px, py, pz)")
        origins.append(f"o{m}")
        ck = cols[k]
        lines.append(f"    z{m} = (" + ", ".join(f"{'-' if sign < 0 else ''}{ck}{i}" for i in range(3)) + ")")
        zs.append(f"z{m}")
        lines.append(f"    co, si = cos(q{m}), {'-' if sign < 0 else ''}sin(q{m})")
        u, w = cols[(k + 1) % 3], cols[(k + 2) % 3]
        targets, values = [], []
        if live[m][0]:
            targets += [f"{u}{i}" for i in range(3)]
            values += [f"co * {u}{i} + si * {w}{i}" for i in range(3)]
        if live[m][1]:
            targets += [f"{w}{i}" for i in range(3)]
            values += [f"co * {w}{i} - si * {u}{i}" for i in range(3)]
        if targets:
            lines.append(f"    {', '.join(targets)} = {', '.join(values)}")
    tip = []
    for i, v in enumerate(("px", "py", "pz")):
        terms = [f"{c}{i} * {t!r}" for c, t in zip(cols, chain._tip_tuple) if t != 0.0]
        tip.append(" + ".join([v] + terms))
    if jacobian:
        lines.append(f"    tx, ty, tz = {', '.join(tip)}")
        cols_out = [f"({z}[1] * (tz - {o}[2]) - {z}[2] * (ty - {o}[1]), {z}[2] * (tx - {o}[0]) - {z}[0] * (tz - {o}[2]), "
                    f"{z}[0] * (ty - {o}[1]) - {z}[1] * (tx - {o}[0]))" for z, o in zip(zs, origins)]
        lines.append(f"    return tx, ty, tz, [{', '.join(cols_out)}]")
    else:
        lines.append(f"    return [{', '.join(origins)}], [{', '.join(zs)}], ({', '.join(tip)})")
    namespace = {"cos": math.cos, "sin": math.sin}
    exec("\n".join(lines), namespace)  # noqa: S102 - generated from the chain's own numbers
    return namespace["frames"]


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit ``axis`` by ``angle`` (rad), Rodrigues' formula."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    return np.array([[c + x * x * t, x * y * t - z * s, x * z * t + y * s],
                     [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
                     [z * x * t - y * s, z * y * t + x * s, c + z * z * t]])


def rpy_matrix(rpy) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` — the URDF/SDF and Drake ``RollPitchYaw`` convention."""
    r, p, y = rpy
    ex, ey, ez = np.eye(3)
    return rotation(ez, y) @ rotation(ey, p) @ rotation(ex, r)


class SerialChain:
    """A spatial finger: revolute joints in series, each placed by a translation in the
    frame of the previous joint (after its rotation), no fixed rotations after the base.

    Args:
        base_p, base_R: pose of the first joint's frame in the hand frame (m, rotation).
        offsets: ``n x 3`` translation of joint k's origin in the previous joint's frame
            (joint 0: in the base frame), m.
        axes: ``n x 3`` unit rotation axes, each in its own joint frame.
        tip: fingertip (tip-sphere centre) offset in the last joint's frame, m.
        lower, upper: joint limits (rad).
    """

    dim = 3

    def __init__(self, base_p, base_R, offsets, axes, tip, lower, upper, *, name: str = "finger"):
        self.base_p = np.asarray(base_p, dtype=float).reshape(3)
        self.base_R = np.asarray(base_R, dtype=float).reshape(3, 3)
        self.offsets = np.asarray(offsets, dtype=float)
        axes = np.asarray(axes, dtype=float)
        self.axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
        self.tip = np.asarray(tip, dtype=float).reshape(3)
        self.n = len(self.axes)
        self.lower = np.asarray(lower, dtype=float).reshape(self.n)
        self.upper = np.asarray(upper, dtype=float).reshape(self.n)
        self.name = name
        # Rodrigues: R_k(q) = I + sin q K_k + (1 - cos q) K_k^2, with constant K_k = [a_k x]
        self._K = [np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]) for a in self.axes]
        self._K2 = [K @ K for K in self._K]
        self._I = np.eye(3)
        self._base_R_rows = tuple(tuple(float(x) for x in row) for row in self.base_R)
        self._base_p_tuple = tuple(float(x) for x in self.base_p)
        self._offsets_rows = tuple(tuple(float(x) for x in row) for row in self.offsets)
        self._axes_rows = tuple(tuple(float(x) for x in row) for row in self.axes)
        self._tip_tuple = tuple(float(x) for x in self.tip)
        # axis-aligned joints (every Allegro joint: +-x, +-y, +-z) rotate two columns of the
        # frame: (index of the axis, its sign); None for a general axis (Rodrigues)
        self._aligned = []
        for a in self.axes:
            k = int(np.argmax(np.abs(a)))
            self._aligned.append((k, float(np.sign(a[k]))) if abs(abs(a[k]) - 1.0) < 1e-15 else None)
        self._aligned = tuple(self._aligned) if all(x is not None for x in self._aligned) else None
        self._frames_fast = _compile_aligned_frames(self) if self._aligned is not None else None
        self._tip_jacobian = _compile_aligned_frames(self, jacobian=True) if self._aligned is not None else None
        self._tip_jacobian_last: tuple | None = None  # (q, result) of the last call (scalar IK)
        self._cache_key: tuple | None = None
        self._cache = None
        self._jac_cache: dict = {}
        self._arrays = None

    def _frames(self, q):
        if self._frames_fast is not None:
            return self._frames_fast(q)
        return self._frames_general(q)

    def _frames_aligned(self, q):
        """:meth:`_frames_general` for joints about frame axes: a rotation about frame axis
        ``k`` mixes the other two columns of the running rotation (6 products, not 27)."""
        # running rotation by columns: a = (a0, a1, a2) is column 0, b column 1, c column 2
        (a0, b0, c0), (a1, b1, c1), (a2, b2, c2) = self._base_R_rows
        px, py, pz = self._base_p_tuple
        origins, zs = [], []
        for (ox, oy, oz), (k, sign), qk in zip(self._offsets_rows, self._aligned, q):
            px += a0 * ox + b0 * oy + c0 * oz
            py += a1 * ox + b1 * oy + c1 * oz
            pz += a2 * ox + b2 * oy + c2 * oz
            origins.append((px, py, pz))
            co, si = math.cos(qk), sign * math.sin(qk)
            # R Rot_k(sign q): the two columns after k (cyclically), u and w, become
            # u' = c u + s w and w' = c w - s u
            if k == 0:
                zs.append((sign * a0, sign * a1, sign * a2))
                b0, b1, b2, c0, c1, c2 = (co * b0 + si * c0, co * b1 + si * c1, co * b2 + si * c2,
                                          co * c0 - si * b0, co * c1 - si * b1, co * c2 - si * b2)
            elif k == 1:
                zs.append((sign * b0, sign * b1, sign * b2))
                c0, c1, c2, a0, a1, a2 = (co * c0 + si * a0, co * c1 + si * a1, co * c2 + si * a2,
                                          co * a0 - si * c0, co * a1 - si * c1, co * a2 - si * c2)
            else:
                zs.append((sign * c0, sign * c1, sign * c2))
                a0, a1, a2, b0, b1, b2 = (co * a0 + si * b0, co * a1 + si * b1, co * a2 + si * b2,
                                          co * b0 - si * a0, co * b1 - si * a1, co * b2 - si * a2)
        tx, ty, tz = self._tip_tuple
        tip = (px + a0 * tx + b0 * ty + c0 * tz, py + a1 * tx + b1 * ty + c1 * tz,
               pz + a2 * tx + b2 * ty + c2 * tz)
        return origins, zs, tip

    def _frames_general(self, q):
        # scalar arithmetic: on 3-vectors a numpy call costs more than the flops it does
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._base_R_rows
        px, py, pz = self._base_p_tuple
        origins, zs = [], []
        for (ox, oy, oz), (ax, ay, az), qk in zip(self._offsets_rows, self._axes_rows, q):
            px += r00 * ox + r01 * oy + r02 * oz
            py += r10 * ox + r11 * oy + r12 * oz
            pz += r20 * ox + r21 * oy + r22 * oz
            origins.append((px, py, pz))
            zs.append((r00 * ax + r01 * ay + r02 * az, r10 * ax + r11 * ay + r12 * az, r20 * ax + r21 * ay + r22 * az))
            c, s = math.cos(qk), math.sin(qk)
            t = 1.0 - c
            # Rodrigues: Rot = c I + s [a x] + (1 - c) a a^T
            m00, m01, m02 = c + ax * ax * t, ax * ay * t - az * s, ax * az * t + ay * s
            m10, m11, m12 = ay * ax * t + az * s, c + ay * ay * t, ay * az * t - ax * s
            m20, m21, m22 = az * ax * t - ay * s, az * ay * t + ax * s, c + az * az * t
            r00, r01, r02 = r00 * m00 + r01 * m10 + r02 * m20, r00 * m01 + r01 * m11 + r02 * m21, r00 * m02 + r01 * m12 + r02 * m22
            r10, r11, r12 = r10 * m00 + r11 * m10 + r12 * m20, r10 * m01 + r11 * m11 + r12 * m21, r10 * m02 + r11 * m12 + r12 * m22
            r20, r21, r22 = r20 * m00 + r21 * m10 + r22 * m20, r20 * m01 + r21 * m11 + r22 * m21, r20 * m02 + r21 * m12 + r22 * m22
        tx, ty, tz = self._tip_tuple
        tip = (px + r00 * tx + r01 * ty + r02 * tz, py + r10 * tx + r11 * ty + r12 * tz,
               pz + r20 * tx + r21 * ty + r22 * tz)
        return origins, zs, tip

    def frames(self, q):
        """Joint origins (``n x 3``), world joint axes (``n x 3``) and the fingertip (3,).

        The last result is cached (the planner asks for positions, Jacobians and their
        derivatives at the same ``q``); treat the returned arrays as read-only.
        """
        self._bundle(q)
        if self._arrays is None:
            origins, zs, tip = self._cache
            self._arrays = np.array(origins), np.array(zs), np.array(tip)
        return self._arrays

    def _bundle(self, q):
        """``(origins, zs, tip)`` as tuples of floats at ``q``, cached for the last ``q``."""
        if type(q) is tuple:  # the scalar IK passes tuples of floats
            key = q
        elif isinstance(q, np.ndarray):
            key = tuple(q.tolist())
        else:
            key = tuple(float(x) for x in q)
        if key != self._cache_key:
            self._cache_key, self._cache = key, self._frames(key)
            self._jac_cache, self._arrays = {}, None
        return self._cache

    def point(self, q, j: int | None = None) -> np.ndarray:
        origins, _, tip = self._bundle(q)
        return np.array(tip if j is None else origins[j])

    def _jac_lists(self, q, j):
        """Columns ``z_k x (p - o_k)`` (``k < upto``) as tuples, cached per point."""
        bundle = self._bundle(q)
        cached = self._jac_cache.get(j)
        if cached is not None:
            return cached
        origins, zs, tip = bundle
        p = tip if j is None else origins[j]
        upto = self.n if j is None else j
        px, py, pz = p
        cols = [(zy * (pz - oz) - zz * (py - oy), zz * (px - ox) - zx * (pz - oz), zx * (py - oy) - zy * (px - ox))
                for (zx, zy, zz), (ox, oy, oz) in zip(zs[:upto], origins[:upto])]
        if upto < self.n:
            cols += [(0.0, 0.0, 0.0)] * (self.n - upto)
        self._jac_cache[j] = (p, upto, cols)
        return self._jac_cache[j]

    def point_jacobian(self, q, j: int | None = None) -> np.ndarray:
        _, _, cols = self._jac_lists(q, j)
        return np.array(cols).T

    def point_jacobian_derivative(self, q, j: int | None = None) -> np.ndarray:
        """``D[l] = dJ/dq_l`` for the point's Jacobian ``J[:, k] = z_k x (p - o_k)``.

        Uses ``dz_k/dq_l = z_l x z_k`` and ``do_k/dq_l = z_l x (o_k - o_l)`` for
        ``l < k`` (zero otherwise), and ``dp/dq_l = J[:, l]``.
        """
        p, upto, cols = self._jac_lists(q, j)
        cached = self._jac_cache.get(("D", j))
        if cached is not None:
            return cached.copy()
        origins, zs, _ = self._bundle(q)
        n = self.n
        D = [[[0.0] * n for _ in range(3)] for _ in range(n)]
        for l in range(upto):
            lx, ly, lz = zs[l]
            olx, oly, olz = origins[l]
            jx, jy, jz = cols[l]  # dp/dq_l
            Dl = D[l]
            for k in range(upto):
                zx, zy, zz = zs[k]
                okx, oky, okz = origins[k]
                ex, ey, ez = p[0] - okx, p[1] - oky, p[2] - okz  # p - o_k
                if l < k:
                    # dz = z_l x z_k, do = z_l x (o_k - o_l)
                    dzx, dzy, dzz = ly * zz - lz * zy, lz * zx - lx * zz, lx * zy - ly * zx
                    wx, wy, wz = okx - olx, oky - oly, okz - olz
                    dox, doy, doz = ly * wz - lz * wy, lz * wx - lx * wz, lx * wy - ly * wx
                    # dz x (p - o_k) + z_k x (dp - do)
                    ux, uy, uz = jx - dox, jy - doy, jz - doz
                    Dl[0][k] = dzy * ez - dzz * ey + zy * uz - zz * uy
                    Dl[1][k] = dzz * ex - dzx * ez + zz * ux - zx * uz
                    Dl[2][k] = dzx * ey - dzy * ex + zx * uy - zy * ux
                else:
                    Dl[0][k] = zy * jz - zz * jy
                    Dl[1][k] = zz * jx - zx * jz
                    Dl[2][k] = zx * jy - zy * jx
        D = np.array(D)
        self._jac_cache[("D", j)] = D
        return D.copy()

    def segments(self, q) -> np.ndarray:
        """Polyline base → joint origins → fingertip (``(n + 2) x 3``), m."""
        origins, _, tip = self.frames(q)
        return np.vstack([self.base_p, origins, tip])

    def reach_ball(self) -> tuple[np.ndarray, float, float]:
        """A conservative ball (centre, outer radius, inner radius 0) containing the fingertip."""
        radius = float(np.sum(np.linalg.norm(self.offsets, axis=1)) + np.linalg.norm(self.tip))
        return self.base_p.copy(), radius, 0.0

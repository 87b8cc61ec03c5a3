"""Finger kinematics for the enclose planner: a planar 2-link finger and a spatial
serial chain of revolute joints.

Both classes expose the same small interface, which is all the planner needs:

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

from drake_grasp.errors import InvalidInputError


def _check_q(q, n: int) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise InvalidInputError(f"joint vector must be {n} finite numbers (rad), got {q!r}")
    return q


class PlanarFinger:
    """The papers' 2-link planar finger (Appendix A), optionally mirrored.

    Forward kinematics, with ``c1 = cos q1``, ``s12 = sin(q1 + q2)``::

        p(q) = b - (l1 c1 + l2 c12,  l1 s1 + l2 s12)        (mirror: x -> -x about b)

    so that for unit links the tip Jacobian is exactly the paper's
    ``J_f = [[s12 + s1, s12], [-c12 - c1, -c12]]``. The straight finger hangs along
    ``-y`` at ``q = (pi/2, 0)``; ``q2 = 0`` (straight finger) is the singular configuration.

    Args:
        base: position ``b`` of joint 0 in the hand plane (m).
        lengths: link lengths ``(l1, l2)`` (m).
        mirror: mirror the finger about the vertical line through ``b`` (for the
            symmetric second finger of a pinch).
        lower, upper: joint limits (rad); default unlimited.
    """

    dim = 2
    n = 2

    def __init__(self, base=(0.0, 0.0), lengths=(1.0, 1.0), *, mirror: bool = False,
                 lower=(-np.inf, -np.inf), upper=(np.inf, np.inf), name: str = "finger"):
        self.base = np.asarray(base, dtype=float).reshape(2)
        self.l1, self.l2 = (float(x) for x in lengths)
        if not (self.l1 > 0 and self.l2 > 0):
            raise InvalidInputError(f"link lengths must be positive (m), got {lengths!r}")
        self.sx = -1.0 if mirror else 1.0
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.name = name

    def point(self, q, j: int | None = None) -> np.ndarray:
        c1, s1 = math.cos(q[0]), math.sin(q[0])
        if j == 0:
            return self.base.copy()
        if j == 1:
            return self.base + np.array([-self.sx * self.l1 * c1, -self.l1 * s1])
        c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
        return self.base + np.array([-self.sx * (self.l1 * c1 + self.l2 * c12),
                                     -(self.l1 * s1 + self.l2 * s12)])

    def point_jacobian(self, q, j: int | None = None) -> np.ndarray:
        c1, s1 = math.cos(q[0]), math.sin(q[0])
        l1, l2, sx = self.l1, self.l2, self.sx
        if j == 0:
            return np.zeros((2, 2))
        if j == 1:
            return np.array([[sx * l1 * s1, 0.0], [-l1 * c1, 0.0]])
        c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
        return np.array([[sx * (l1 * s1 + l2 * s12), sx * l2 * s12],
                         [-(l1 * c1 + l2 * c12), -l2 * c12]])

    def point_jacobian_derivative(self, q, j: int | None = None) -> np.ndarray:
        c1, s1 = math.cos(q[0]), math.sin(q[0])
        l1, l2, sx = self.l1, self.l2, self.sx
        d = np.zeros((2, 2, 2))
        if j == 0:
            return d
        if j == 1:
            d[0] = [[sx * l1 * c1, 0.0], [l1 * s1, 0.0]]
            return d
        c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
        d2 = np.array([[sx * l2 * c12, sx * l2 * c12], [l2 * s12, l2 * s12]])
        d[0] = d2 + np.array([[sx * l1 * c1, 0.0], [l1 * s1, 0.0]])
        d[1] = d2
        return d

    def segments(self, q) -> np.ndarray:
        """Base, joint 1 and fingertip as a ``3 x 3`` polyline (z = 0), m."""
        pts = np.array([self.point(q, 0), self.point(q, 1), self.point(q)])
        return np.hstack([pts, np.zeros((3, 1))])

    def reach_ball(self) -> tuple[np.ndarray, float, float]:
        """Centre, outer radius and inner radius of the reachable annulus (m)."""
        return self.base.copy(), self.l1 + self.l2, abs(self.l1 - self.l2)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Broadcasting cross product over the last axis (``np.cross`` is slow on tiny arrays)."""
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1], axis=-1)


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
        self._cache_key: bytes | None = None
        self._cache = None

    def frames(self, q):
        """Joint origins (``n x 3``), world joint axes (``n x 3``) and the fingertip (3,).

        The last result is cached (the planner asks for positions, Jacobians and their
        derivatives at the same ``q``); treat the returned arrays as read-only.
        """
        key = np.asarray(q, dtype=float).tobytes()
        if key == self._cache_key:
            return self._cache
        out = self._frames(q)
        self._cache_key, self._cache = key, out
        return out

    def _frames(self, q):
        R = self.base_R
        p = self.base_p
        origins = np.empty((self.n, 3))
        zs = np.empty((self.n, 3))
        for k in range(self.n):
            p = p + R @ self.offsets[k]
            origins[k] = p
            zs[k] = R @ self.axes[k]
            R = R @ (self._I + math.sin(q[k]) * self._K[k] + (1.0 - math.cos(q[k])) * self._K2[k])
        return origins, zs, p + R @ self.tip

    def point(self, q, j: int | None = None) -> np.ndarray:
        origins, _, tip = self.frames(q)
        return (tip if j is None else origins[j]).copy()

    def point_jacobian(self, q, j: int | None = None) -> np.ndarray:
        origins, zs, tip = self.frames(q)
        return self._jac(origins, zs, tip if j is None else origins[j], self.n if j is None else j)

    def _jac(self, origins, zs, p, upto):
        J = np.zeros((3, self.n))
        if upto:
            J[:, :upto] = _cross(zs[:upto], p - origins[:upto]).T
        return J

    def point_jacobian_derivative(self, q, j: int | None = None) -> np.ndarray:
        """``D[l] = dJ/dq_l`` for the point's Jacobian ``J[:, k] = z_k x (p - o_k)``.

        Uses ``dz_k/dq_l = z_l x z_k`` and ``do_k/dq_l = z_l x (o_k - o_l)`` for
        ``l < k`` (zero otherwise), and ``dp/dq_l = J[:, l]``.
        """
        origins, zs, tip = self.frames(q)
        upto = self.n if j is None else j
        p = tip if j is None else origins[j]
        J = self._jac(origins, zs, p, upto)
        before = np.tri(self.n, k=-1, dtype=bool).T[:, :, None]  # [l, k] = l < k
        zl, zk = zs[:, None, :], zs[None, :, :]
        dz = np.where(before, _cross(zl, zk), 0.0)
        do = np.where(before, _cross(zl, origins[None, :, :] - origins[:, None, :]), 0.0)
        terms = _cross(dz, (p - origins)[None, :, :]) + _cross(zk, J.T[:, None, :] - do)  # [l, k, :]
        terms[:, upto:, :] = 0.0
        return np.transpose(terms, (0, 2, 1))

    def segments(self, q) -> np.ndarray:
        """Polyline base → joint origins → fingertip (``(n + 2) x 3``), m."""
        origins, _, tip = self.frames(q)
        return np.vstack([self.base_p, origins, tip])

    def reach_ball(self) -> tuple[np.ndarray, float, float]:
        """A conservative ball (centre, outer radius, inner radius 0) containing the fingertip."""
        radius = float(np.sum(np.linalg.norm(self.offsets, axis=1)) + np.linalg.norm(self.tip))
        return self.base_p.copy(), radius, 0.0

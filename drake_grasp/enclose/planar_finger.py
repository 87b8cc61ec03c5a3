"""The papers' planar 2-link finger, with the finger interface of :mod:`.chain`."""

from __future__ import annotations

import math

import numpy as np

from drake_grasp.errors import InvalidInputError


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

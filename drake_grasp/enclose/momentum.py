"""Finger momentum along a knot sequence (preshape paper §2.1, §2.3, §5).

Notation (SI units, hand frame): ``r`` is the fingertip position relative to its
desired contact point (the papers translate the contact to the origin, ``r^d = 0``), m;
``v`` is the fingertip velocity, m/s; ``m`` the finger mass lumped at the fingertip, kg.

**Knot velocity (our definition; the papers leave it implicit).** At a knot the
fingertip velocity is the *closing field*

    v(r) = V r,      V = -(I + kappa [n x]) / dt,

the velocity that would carry the fingertip onto the contact in one knot interval
``dt`` (s), plus a tangential "curling" part of relative size ``kappa`` about the
curling axis ``n`` (the normal of the finger's link slice; ``z`` in the plane). The field
has divergence ``-d/dt`` and curl ``-2 kappa n / dt``; it vanishes exactly at the
contact, so the momentum does too. See ``docs/enclose.md`` for the consequences:
the 3D momentum has a simple root (quadratic Newton convergence), the planar
discrepancy a triple root (linear convergence, position ratio 2/3 per knot).

Momenta (per the papers, the mass defaults to 1 kg — "per unit mass"):

* spatial, preshape paper §2.1/§5: ``G3 = r x m v + m v`` (the sum of angular and
  linear momentum is not dimensionally homogeneous; as in the paper, lengths are in
  units of 1 m);
* planar discrepancy, §2.3: ``G2 = (v x r) x v = |v|^2 r - (r . v) v`` (times ``m``).
  With ``kappa = 0`` the closing field is radial and ``G2`` vanishes identically, so
  the planar model requires ``kappa != 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_grasp.errors import InvalidInputError

PLANAR = "planar"
SPATIAL = "spatial"


def skew(w: np.ndarray) -> np.ndarray:
    """``[w x]``, the matrix of the cross product with ``w`` (3,)."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


@dataclass(frozen=True)
class MomentumModel:
    """How the momentum of a finger is computed from its fingertip error.

    Attributes:
        kind: ``"planar"`` (discrepancy ``G2``, 2D) or ``"spatial"`` (``G3``, 3D).
        knot_interval: ``dt`` of the closing field (s), > 0.
        curl_ratio: ``kappa``, relative size of the tangential (curling) velocity.
        curl_axis: ``n``, unit curling axis (3D only; the plane normal ``z`` in 2D).
        mass: fingertip mass (kg).
    """

    kind: str = PLANAR
    knot_interval: float = 0.1
    curl_ratio: float = 1.0
    curl_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    mass: float = 1.0
    V: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.kind not in (PLANAR, SPATIAL):
            raise InvalidInputError(f"momentum kind must be 'planar' or 'spatial', got {self.kind!r}")
        if not (np.isfinite(self.knot_interval) and self.knot_interval > 0):
            raise InvalidInputError(f"knot_interval must be a positive time (s), got {self.knot_interval!r}")
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise InvalidInputError(f"mass must be positive (kg), got {self.mass!r}")
        if self.kind == PLANAR and self.curl_ratio == 0:
            raise InvalidInputError("the planar discrepancy vanishes for a radial closing field; "
                                    "use curl_ratio != 0 (e.g. 1.0)")
        n = np.asarray(self.curl_axis, dtype=float)
        if n.shape != (3,) or not np.isfinite(n).all() or np.linalg.norm(n) == 0:
            raise InvalidInputError(f"curl_axis must be a non-zero 3-vector, got {self.curl_axis!r}")
        n = n / np.linalg.norm(n)
        if self.kind == PLANAR:
            S = np.array([[0.0, -1.0], [1.0, 0.0]])
            V = -(np.eye(2) + self.curl_ratio * S) / self.knot_interval
        else:
            V = -(np.eye(3) + self.curl_ratio * skew(n)) / self.knot_interval
        object.__setattr__(self, "V", V)

    @property
    def dim(self) -> int:
        return 2 if self.kind == PLANAR else 3

    def velocity(self, r: np.ndarray) -> np.ndarray:
        """Knot velocity ``v = V r`` (m/s) of a fingertip at error ``r`` (m)."""
        return self.V @ r

    def momentum(self, r: np.ndarray, v: np.ndarray | None = None) -> np.ndarray:
        """``G2`` or ``G3`` at error ``r`` and velocity ``v`` (default: the knot velocity)."""
        v = self.velocity(r) if v is None else v
        m = self.mass
        if self.kind == PLANAR:
            return m * ((v @ v) * r - (r @ v) * v)
        (r0, r1, r2), (v0, v1, v2) = r.tolist(), v.tolist()  # np.cross is slow on 3-vectors
        return m * np.array([r1 * v2 - r2 * v1 + v0, r2 * v0 - r0 * v2 + v1, r0 * v1 - r1 * v0 + v2])

    def partials(self, r: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(dG/dr, dG/dv)`` at fixed ``v`` and fixed ``r`` respectively (``d x d`` each)."""
        v = self.velocity(r) if v is None else v
        m = self.mass
        if self.kind == PLANAR:
            G_r = (v @ v) * np.eye(2) - np.outer(v, v)
            G_v = 2.0 * np.outer(r, v) - (r @ v) * np.eye(2) - np.outer(v, r)
            return m * G_r, m * G_v
        (r0, r1, r2), (v0, v1, v2) = r.tolist(), v.tolist()
        return (np.array([[0.0, m * v2, -m * v1], [-m * v2, 0.0, m * v0], [m * v1, -m * v0, 0.0]]),
                np.array([[m, -m * r2, m * r1], [m * r2, m, -m * r0], [-m * r1, m * r0, m]]))

    def gradient(self, r: np.ndarray) -> np.ndarray:
        """Total ``dG/dr`` of ``G(r, V r)`` (``d x d``)."""
        G_r, G_v = self.partials(r)
        return G_r + G_v @ self.V


def finger_momentum(finger, q, contact, model: MomentumModel) -> np.ndarray:
    """Momentum ``G(q)`` of ``finger`` at joints ``q`` aiming at ``contact`` (hand frame, m)."""
    r = finger.point(q) - contact
    return model.momentum(r)


def finger_momentum_jacobian(finger, q, contact, model: MomentumModel) -> np.ndarray:
    """``J_theta = dG/dq = (dG/dr + dG/dv V) J_f`` (preshape paper §2.2), ``d x n``."""
    r = finger.point(q) - contact
    return model.gradient(r) @ finger.point_jacobian(q)

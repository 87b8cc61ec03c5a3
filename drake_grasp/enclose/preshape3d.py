"""3D Preshape Jacobians for the Allegro hand (preshape paper §5) and the limit grasps (§5.1).

Finger 1 (the master) is planned by the Newton iteration; fingers 2 and 3 are slaves.
The general construction is :mod:`.preshape`; these functions choose the couplings and
coefficients of the paper's three 3D preshapes:

* **fingertip grasp** (§5.2): slave velocities keep the master's component normal to the
  capping surface and are turned by ``alpha`` (finger 2) and ``beta`` (finger 3) inside
  it: ``P_i = R_cap Rz(alpha_i) R_cap^T``, so ``v'_1 . v'_i = |v'_1| |v'_i| cos alpha_i``.
  ``R_cap = Rz(gamma) Ry(delta)`` sets the capping surface's orientation ``gamma`` and tilt
  ``delta`` in the palm frame (identity: capping normal = palm ``z``). Flux
  coefficients (1, 1, 1), curls (1, 1, -1); the shear weights
  ``C_i = R_cap diag(cos alpha_i, cos alpha_i, 1) R_cap^T`` are the paper's ``phi`` rows
  (``J_V^H = d phi / dx``).
* **cylindrical grasp** (§5.3): parallel velocities ``v_1 // v_2 // v_3`` (``P_i = I``),
  ``J_V^H = J_V1 + J_V2 + J_V3`` (``C_i = I``); the paper's curls ``curl_3 + curl_2 - curl_1``
  oriented with the master's curl (as for the planar hook, :mod:`.preshape2d`): (1, -1, -1).
* **hook grasp** (§5.4): as the cylindrical grasp, but slave fingertips 2 and 3 follow
  master joint ``N - 1`` (the origin of the last joint, the distal slice).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from drake_grasp.enclose.chain import rotation
from drake_grasp.enclose.preshape import Coupling, Preshape
from drake_grasp.errors import InvalidInputError

_I3 = np.eye(3)


def capping_rotation(gamma: float = 0.0, delta: float = 0.0) -> np.ndarray:
    """``R_cap = Rz(gamma) Ry(delta)``: capping-surface frame in the palm frame (rad)."""
    return rotation(np.array([0.0, 0.0, 1.0]), gamma) @ rotation(np.array([0.0, 1.0, 0.0]), delta)


def _slaves(slaves):
    slaves = tuple(slaves)
    if len(slaves) != 2:
        raise InvalidInputError(f"a 3D preshape needs exactly two slaves (finger, q0), got {len(slaves)}")
    return [(f, np.asarray(q, dtype=float)) for f, q in slaves]


def fingertip_grasp(slaves, q_master0, alpha: float, beta: float,
                    gamma: float = 0.0, delta: float = 0.0) -> Preshape:
    """Fingertip grasp: slaves ``(finger, q0)`` x2; angles in rad."""
    R = capping_rotation(gamma, delta)
    z = np.array([0.0, 0.0, 1.0])
    P = [R @ rotation(z, a) @ R.T for a in (alpha, beta)]
    C = tuple(R @ np.diag([np.cos(a), np.cos(a), 1.0]) @ R.T for a in (0.0, alpha, beta))
    (f2, q2), (f3, q3) = _slaves(slaves)
    return Preshape("fingertip", (1.0, 1.0, 1.0), (1.0, 1.0, -1.0), (1.0, 1.0, -1.0), C,
                    (Coupling(f2, q2, P[0]), Coupling(f3, q3, P[1])), np.asarray(q_master0, float))


def cylindrical_grasp(slaves, q_master0) -> Preshape:
    """Cylindrical grasp: all fingertip velocities parallel."""
    (f2, q2), (f3, q3) = _slaves(slaves)
    return Preshape("cylindrical", (1.0, 1.0, 1.0), (1.0, -1.0, -1.0), (1.0, -1.0, -1.0), (_I3, _I3, _I3),
                    (Coupling(f2, q2, _I3), Coupling(f3, q3, _I3)), np.asarray(q_master0, float))


def hook_grasp(master, slaves, q_master0, joint: int | None = None) -> Preshape:
    """Hook grasp: slave fingertips follow master joint ``joint`` (default ``N - 1``, 0-based)."""
    joint = master.n - 1 if joint is None else joint
    if not 0 < joint < master.n:
        raise InvalidInputError(f"hook joint must be in 1..{master.n - 1}, got {joint}")
    (f2, q2), (f3, q3) = _slaves(slaves)
    return Preshape("hook", (1.0, 1.0, 1.0), (1.0, -1.0, -1.0), (1.0, -1.0, -1.0), (_I3, _I3, _I3),
                    (Coupling(f2, q2, _I3, joint), Coupling(f3, q3, _I3, joint)), np.asarray(q_master0, float))


class LimitGrasp(str, enum.Enum):
    FIST = "fist"
    STRETCHED_PINCH = "stretched_finger_pinch"
    PALMAR = "palmar"
    INTERMEDIATE = "intermediate"


def classify_limit_grasp(div: float, curl: float, div_max: float, curl_max: float,
                         tol: float = 0.1) -> LimitGrasp:
    """Which limit grasp (§5.1) a state of hand flux ``div`` and curl magnitude ``curl`` is near.

    With ``d = |div| / div_max`` and ``c = |curl| / curl_max`` (the largest flux and curl
    the hand can produce):

    * **fist** — pure curling: finite curl, zero divergence (``d < tol <= c``);
    * **stretched-finger pinch** — divergence and curl both tend to zero (``d, c < tol``);
    * **palmar** — maximum divergence and zero curl (``c < tol``, ``d > 1 - tol``);
    * otherwise **intermediate** (finite curl and finite divergence).
    """
    if not (div_max > 0 and curl_max > 0 and 0 < tol < 0.5):
        raise InvalidInputError("div_max and curl_max must be positive and tol in (0, 0.5)")
    d, c = abs(div) / div_max, abs(curl) / curl_max
    if d < tol:
        return LimitGrasp.STRETCHED_PINCH if c < tol else LimitGrasp.FIST
    if c < tol and d > 1 - tol:
        return LimitGrasp.PALMAR
    return LimitGrasp.INTERMEDIATE


@dataclass(frozen=True)
class HandMotion:
    """Flux and curl of a hand *motion* and their maxima, for :func:`classify_limit_grasp`."""

    div: float
    curl: float
    div_max: float
    curl_max: float

    def classify(self, tol: float = 0.1) -> LimitGrasp:
        if self.div_max == 0 and self.curl_max == 0:
            return LimitGrasp.STRETCHED_PINCH
        return classify_limit_grasp(self.div, self.curl, max(self.div_max, 1e-300),
                                    max(self.curl_max, 1e-300), tol)


def hand_motion(fingers, qs, qdots, normal=(0.0, 0.0, 1.0), sigma_curl=None) -> HandMotion:
    """Flux and curl of a hand motion (joint rates ``qdots``, rad/s) at configuration ``qs``.

    Following §5.2, the divergence is carried by the fingertip velocity component normal
    to the capping surface: ``div = sum_i v_i . n`` (m/s), bounded by ``sum_i |v_i|``.
    A finger's curl is that of the rigid velocity field of its distal link,
    ``curl v = 2 omega_i`` (``omega_i = sum_k z_k qdot_k``); the hand curl is
    ``|sum_i s_i 2 omega_i| * L`` (m/s, ``L`` = mean finger length), bounded by
    ``sum_i 2 L sum_k |qdot_k|`` (all joint rates about parallel axes, the curling finger).
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    sigma_curl = [1.0] * len(fingers) if sigma_curl is None else sigma_curl
    div = div_max = curl_max = 0.0
    curl = np.zeros(3)
    lengths = []
    for f, q, qd, s in zip(fingers, qs, qdots, sigma_curl):
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        origins, zs, tip = f.frames(q)
        v = f.point_jacobian(q) @ qd
        div += float(v @ n)
        div_max += float(np.linalg.norm(v))
        curl += s * 2.0 * (zs.T @ qd)
        curl_max += 2.0 * float(np.sum(np.abs(qd)))
        lengths.append(float(np.linalg.norm(tip - origins[0])))
    L = float(np.mean(lengths))
    return HandMotion(div, float(np.linalg.norm(curl)) * L, div_max, curl_max * L)

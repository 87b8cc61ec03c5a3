"""How much weight a set of fingertip contacts can carry, and whether two can hold alone
(pure numpy / scipy; used by the gait planner's ``capacity`` objective and pendulum check).

**Gravity-load capacity** :func:`gravity_capacity`: the largest upward force, with zero
torque about the centre of mass, that the contacts can apply when each contact's normal
force is at most 1 (so the number is newtons of load per newton of squeeze). Each
contact's friction cone is linearised with ``num_edges`` edges
(:func:`drake_grasp.synthesis.quality.contact_wrenches`, normal component 1); a soft
contact may add a torsional moment about its normal of up to ``torsion`` × its normal
force (m). One linear programme per grasp (scipy HiGHS, ~1 ms):

    max t   s.t.  Σ_ik λ_ik w_ik = t (u, 0),   Σ_k λ_ik ≤ 1 per contact i,   λ ≥ 0,

with w_ik the edge wrenches about the COM and u the upward unit vector. A grasp whose
capacity is 0 cannot carry any weight without turning within the linearised cones (the
COM's torque is outside what they can balance; the true cone may hold a little). It
leaves out the fingers' strength (joint torque limits).

**Pendulum margin** :func:`pendulum_margin`: two contacts alone let the object turn about
the line through them (a point contact resists no torque about it). The object then hangs
from that axis like a pendulum when its COM lies below the axis, and falls over like an
inverted one when it lies above. The margin is the COM's offset from the axis along the
direction it would swing to (down, with the axis component removed; its length is the sine
of the axis's angle to the vertical), in m: > 0 hanging, < 0 inverted, 0 with a vertical
axis (no restoring torque).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from drake_grasp.errors import InvalidInputError
from drake_grasp.synthesis.quality import contact_wrenches

__all__ = ["gravity_capacity", "pendulum_margin"]


def _vector(v, name: str) -> np.ndarray:
    try:
        v = np.asarray(v, float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a finite 3-vector, got {v!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InvalidInputError(f"{name} must be a finite 3-vector, got {v}")
    return v


def _unit(v, name: str) -> np.ndarray:
    v = _vector(v, name)
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise InvalidInputError(f"{name} must be a finite non-zero 3-vector, got {v}")
    return v / n


def gravity_capacity(points, normals, up, center, *, mu: float = 1.0, num_edges: int = 8,
                     torsion: float = 0.0) -> np.ndarray:
    """Load capacity (N of upward force per N of normal force) of each grasp.

    Args:
        points: contact positions (B, m, 3) or (m, 3), m, in one frame.
        normals: outward unit surface normals, same shape.
        up: the upward direction (3,) in that frame (opposite to gravity).
        center: the object's centre of mass (3,), m, same frame.
        mu: friction coefficient; num_edges: edges per linearised cone.
        torsion: m; a contact may also apply a moment about its normal up to this × its
            normal force (0: point contacts).

    Returns:
        (B,) capacities (a float for (m, 3) input); 0 where no load can be carried.
    """
    try:
        torsion = float(torsion)
    except (TypeError, ValueError):
        raise InvalidInputError(f"torsion must be a number >= 0 (m), got {torsion!r}") from None
    if not (np.isfinite(torsion) and torsion >= 0):
        raise InvalidInputError(f"torsion must be >= 0 m, got {torsion}")
    up = _unit(up, "up")
    center = _vector(center, "center")
    p = np.asarray(points, float)
    single = p.ndim == 2
    w = contact_wrenches(points, normals, mu=mu, num_edges=num_edges, torque_scale=1.0, center=center)
    if single:
        w, p = w[None], p[None]
    n_out = np.asarray(normals, float).reshape(p.shape)
    n_out = n_out / np.linalg.norm(n_out, axis=-1, keepdims=True)
    if torsion > 0:
        tor = np.zeros(w.shape[:2] + (1, 6))
        tor[..., 0, 3:] = torsion * (-n_out)
        w = np.concatenate([w + tor, w - tor], axis=2)
    B, m, e = w.shape[:3]
    n_var = m * e + 1
    A_ub = np.zeros((m, n_var))
    for i in range(m):
        A_ub[i, e * i:e * (i + 1)] = 1.0
    c = np.zeros(n_var)
    c[-1] = -1.0
    target = np.r_[up, 0.0, 0.0, 0.0]
    out = np.zeros(B)
    for b in range(B):
        A_eq = np.hstack([w[b].reshape(-1, 6).T, -target[:, None]])
        res = linprog(c, A_ub=A_ub, b_ub=np.ones(m), A_eq=A_eq, b_eq=np.zeros(6), bounds=(0, None),
                      method="highs")
        out[b] = max(-res.fun, 0.0) if res.status == 0 else 0.0
    return float(out[0]) if single else out


def pendulum_margin(pa, pb, center, up) -> float:
    """The COM's hang below the axis through contacts ``pa``, ``pb`` (m; module docstring)."""
    pa, pb, center = (_vector(x, n) for x, n in ((pa, "pa"), (pb, "pb"), (center, "center")))
    up = _unit(up, "up")
    axis = pb - pa
    length = np.linalg.norm(axis)
    if not np.isfinite(length) or length < 1e-9:
        raise InvalidInputError(f"the two contacts must be distinct finite points, got {pa} and {pb}")
    axis = axis / length
    r = center - pa
    r_perp = r - (r @ axis) * axis
    swing = -up + (up @ axis) * axis
    return float(r_perp @ swing)

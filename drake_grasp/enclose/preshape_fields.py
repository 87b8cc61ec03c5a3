"""Every finger's position and velocity fields, their gradients, and the hand flux and
curl, finger by finger (preshape paper §4.1): the definition of the Preshape Jacobian
that :func:`~.preshape.preshape_jacobian` regroups by driver point.

**Fields and gradients.** Every finger's position field ``r_i`` and velocity field ``v_i``
is a function of the master's joints, hence of the master fingertip position ``x_m``;
``nabla`` is the gradient with respect to ``x_m`` (the variable of the dyadic
expansion ``(dr_m . nabla) G``): ``A_i = (d f_i / d q_m) J_m^+``. Divergence is the trace,
curl the antisymmetric part (a scalar in the plane, a vector in space).

**Hand flux and curl:**

    (div v)^H = sum_i s^d_i div v_i,   (curl v)^H = sum_i s^v_i curl v_i,
    (curl r)^H = sum_i s^r_i curl r_i,         -1 <= s <= 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_grasp.enclose.momentum import MomentumModel
from drake_grasp.enclose.preshape import Preshape, pinv_and_derivatives


@dataclass(frozen=True)
class FieldGradients:
    """Gradients w.r.t. the master fingertip position, one pair per finger (master first)."""

    A_r: tuple[np.ndarray, ...]
    A_v: tuple[np.ndarray, ...]


def field_derivatives(master, q, contact, model: MomentumModel, preshape: Preshape):
    """``(J_m, J_m^+, [(dr_i/dq_m, dv_i/dq_m)])`` — analytic, from the FK Hessians."""
    q = np.asarray(q, dtype=float)
    J = master.point_jacobian(q)
    D = master.point_jacobian_derivative(q)
    Jp, dJp = pinv_and_derivatives(J, D)
    V = model.V
    VJ = V @ J
    v = V @ (master.point(q) - contact)
    w = Jp @ v
    dw = (dJp @ v).T + Jp @ VJ  # [:, l] = dJ^+/dq_l v + J^+ V J e_l
    out = [(J, VJ)]
    for c in preshape.couplings:
        if c.driver is None:
            Jd, Dd = J, D
        else:
            Jd, Dd = master.point_jacobian(q, c.driver), master.point_jacobian_derivative(q, c.driver)
        out.append((c.P @ Jd, c.P @ ((Dd @ w).T + Jd @ dw)))
    return J, Jp, out


def slave_fields(master, q, contact, model: MomentumModel, preshape: Preshape):
    """Values ``[(r_i, v_i)]`` of every finger's fields at master joints ``q`` (for checks).

    ``r_i`` is measured from the slave's start position (the gradient does not depend on
    the slave's contact point).
    """
    q = np.asarray(q, dtype=float)
    J = master.point_jacobian(q)
    r = master.point(q) - contact
    v = model.V @ r
    w = np.linalg.pinv(J) @ v
    out = [(r, v)]
    for c in preshape.couplings:
        p0 = master.point(preshape.q_master0, c.driver)
        p = master.point(q, c.driver)
        out.append((c.P @ (p - p0), c.P @ master.point_jacobian(q, c.driver) @ w))
    return out


def field_gradients(master, q, contact, model: MomentumModel, preshape: Preshape) -> FieldGradients:
    """Gradients ``A^r_i, A^v_i`` of every finger's fields w.r.t. the master fingertip."""
    _, Jp, ders = field_derivatives(master, q, contact, model, preshape)
    A_r = np.array([dr for dr, _ in ders]) @ Jp
    A_v = np.array([dv for _, dv in ders]) @ Jp
    return FieldGradients(tuple(A_r), tuple(A_v))


@dataclass(frozen=True)
class HandFluxCurl:
    """``(div v)^H`` (1/s), ``(curl v)^H`` (1/s) and ``(curl r)^H`` (dimensionless)."""

    div_v: float
    curl_v: object
    curl_r: object


def _curls(A: np.ndarray) -> np.ndarray:
    """Curls of a stack of gradients (``M x d x d``): ``M`` scalars (2D) or ``M x 3`` (3D)."""
    if A.shape[1] == 2:
        return A[:, 1, 0] - A[:, 0, 1]
    return np.stack([A[:, 2, 1] - A[:, 1, 2], A[:, 0, 2] - A[:, 2, 0], A[:, 1, 0] - A[:, 0, 1]], axis=1)


def hand_flux_curl(grads: FieldGradients, preshape: Preshape) -> HandFluxCurl:
    """The preshape-weighted sums of the fingers' divergence and curls (§4.1)."""
    A_v, A_r = np.asarray(grads.A_v), np.asarray(grads.A_r)
    div_v = float(np.asarray(preshape.sigma_div) @ np.trace(A_v, axis1=1, axis2=2))
    curl_v = np.asarray(preshape.sigma_curl_v) @ _curls(A_v)
    curl_r = np.asarray(preshape.sigma_curl_r) @ _curls(A_r)
    if A_v.shape[1] == 2:
        curl_v, curl_r = float(curl_v), float(curl_r)
    return HandFluxCurl(div_v, curl_v, curl_r)


def preshape_gradients(grads: FieldGradients, preshape: Preshape) -> tuple[np.ndarray, np.ndarray]:
    """``(R^H, L^H)``: the master's gradients with the hand's flux and curl substituted.

    Both are ``(div/d) I + W(sum_i s_i curl A_i) + sym0(sum_i C_i A_i)``; ``W(curl A)`` is
    the antisymmetric part of ``A``, so the curl term is that of ``sum_i s_i A_i``.
    """
    A = np.array([grads.A_r, grads.A_v])  # (2, M, d, d): r then v
    d = A.shape[-1]
    shear = np.einsum("mij,smjk->sik", preshape.shear_weights_array, A)
    anti = np.einsum("sm,smij->sij", preshape.curl_weights_array, A)
    out = 0.5 * (shear + shear.transpose(0, 2, 1) + anti - anti.transpose(0, 2, 1))
    tr = np.trace(A, axis1=2, axis2=3)  # (2, M)
    div = (tr[0, 0], float(preshape.sigma_div_array @ tr[1]))  # the master's div r, the hand's div v
    shear_tr = np.trace(shear, axis1=1, axis2=2)
    for k in range(d):
        out[0, k, k] += (div[0] - shear_tr[0]) / d
        out[1, k, k] += (div[1] - shear_tr[1]) / d
    return out[0], out[1]


def assemble_preshape_jacobian(master, q, contact, model, preshape, grads: FieldGradients) -> np.ndarray:
    R, L = preshape_gradients(grads, preshape)
    r = master.point(q) - contact
    G_r, G_v = model.partials(r)
    return (G_r @ R + G_v @ L) @ master.point_jacobian(q)


def preshape_jacobian_reference(master, q, contact, model: MomentumModel, preshape: Preshape) -> np.ndarray:
    """:func:`preshape_jacobian` assembled finger by finger from :func:`field_gradients`
    (the definition, term for term; the planner uses the grouped form)."""
    grads = field_gradients(master, q, contact, model, preshape)
    return assemble_preshape_jacobian(master, q, contact, model, preshape, grads)

"""The Preshape Jacobian for any number of fingers (preshape paper §3, §4.1, §5): the
couplings of a preshape and the grouped form the planner evaluates. The planar and
Allegro preshapes are built in :mod:`.preshape2d` and :mod:`.preshape3d`; the fields,
the hand flux and curl finger by finger (the definition) in :mod:`.preshape_fields`; the
derivation is in ``docs/enclose.md``.

**Coupling.** Finger 0 is the master; slave ``i`` is driven by a point of the master —
its fingertip (``driver=None``) or the origin of master joint ``j`` (``driver=j``) —
through a constant map ``P_i``:

    x_i(q_m) = x_i(q_i0) + P_i (p_d(q_m) - p_d(q_m0)),     v_i = P_i J_d(q_m) w_m,

where ``w_m = J_m^+ v_m`` is the master's joint velocity at the knot and ``v_m = V r_m``
its knot velocity (:mod:`.momentum`).

**Preshape momentum differential.** ``dG = G_r dr + G_v dv`` with ``dr = R dx_m``,
``dv = L dx_m``; a gradient splits exactly as ``A = (div A / d) I + W(curl A) + sym0(A)``
(the dyadic expansion's grouping into divergence, curl and gradient terms). Replacing
the master's flux and curl by the hand's (:mod:`.preshape_fields`):

    L^H = ((div v)^H / d) I + W((curl v)^H) + sym0(sum_i C_i A^v_i),
    R^H = (div r_m / d) I   + W((curl r)^H) + sym0(sum_i C_i A^r_i),
    dG_x = (G_r R^H + G_v L^H) dx_m,     J_x = (G_r R^H + G_v L^H) J_m,

with shear weights ``C_i`` (master only in the plane; the capping-surface weights of
the fingertip grasp in 3D). With the master alone (``s = (1, 0, ...)``, ``C = (I, 0, ...)``)
``J_x`` is exactly ``dG_m/dq_m``.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from drake_grasp.enclose.momentum import MomentumModel, skew
from drake_grasp.enclose.small_linalg import inverse_small
from drake_grasp.errors import InvalidInputError, SingularJacobianError


@dataclass(frozen=True)
class Coupling:
    """How slave finger ``finger`` (start ``q0``) follows the master (see module doc)."""

    finger: object
    q0: np.ndarray
    P: np.ndarray
    driver: int | None = None


@dataclass(frozen=True)
class Preshape:
    """A hand preshape: coefficients per finger (master first) and the slave couplings.

    Attributes:
        name: e.g. ``"pinch"``.
        sigma_div, sigma_curl_v, sigma_curl_r: the coefficients ``s`` (one per finger).
        shear_weights: ``C_i`` (``d x d``, one per finger).
        couplings: one :class:`Coupling` per slave.
        q_master0: the master's start configuration (``p_d(q_m0)`` in the coupling).
    """

    name: str
    sigma_div: tuple[float, ...]
    sigma_curl_v: tuple[float, ...]
    sigma_curl_r: tuple[float, ...]
    shear_weights: tuple[np.ndarray, ...]
    couplings: tuple[Coupling, ...]
    q_master0: np.ndarray

    def __post_init__(self):
        m = 1 + len(self.couplings)
        for label in ("sigma_div", "sigma_curl_v", "sigma_curl_r", "shear_weights"):
            if len(getattr(self, label)) != m:
                raise InvalidInputError(f"preshape {self.name!r}: {label} needs {m} entries (master + slaves)")
        for label in ("sigma_div", "sigma_curl_v", "sigma_curl_r"):
            if any(abs(s) > 1 for s in getattr(self, label)):
                raise InvalidInputError(f"preshape {self.name!r}: {label} must lie in [-1, 1]")
        d = np.shape(self.shear_weights[0])[0]
        for M in list(self.shear_weights) + [c.P for c in self.couplings]:
            if np.shape(M) != (d, d) or not np.isfinite(M).all():
                raise InvalidInputError(f"preshape {self.name!r}: shear weights and coupling maps must be "
                                        f"finite {d}x{d} matrices, got shape {np.shape(M)}")
        for c in self.couplings:
            if c.driver is not None and not 0 < c.driver < len(self.q_master0):
                raise InvalidInputError(f"preshape {self.name!r}: coupling driver must be a master joint in "
                                        f"1..{len(self.q_master0) - 1} or None (fingertip), got {c.driver}")

    @property
    def fingers(self) -> int:
        return 1 + len(self.couplings)

    # constant stacks for the Jacobian (computed once per preshape)
    @functools.cached_property
    def shear_weights_array(self) -> np.ndarray:
        return np.asarray(self.shear_weights, dtype=float)

    @functools.cached_property
    def sigma_div_array(self) -> np.ndarray:
        return np.asarray(self.sigma_div, dtype=float)

    @functools.cached_property
    def sigma_curl_v_array(self) -> np.ndarray:
        return np.asarray(self.sigma_curl_v, dtype=float)

    @functools.cached_property
    def sigma_curl_r_array(self) -> np.ndarray:
        return np.asarray(self.sigma_curl_r, dtype=float)

    @functools.cached_property
    def curl_weights_array(self) -> np.ndarray:
        """``(2, M)``: the curl coefficients of ``r`` and of ``v``."""
        return np.array([self.sigma_curl_r, self.sigma_curl_v], dtype=float)

    @functools.cached_property
    def driver_weights(self) -> tuple:
        """The coefficients grouped by driver point, for :func:`preshape_jacobian`.

        Every finger driven by the same master point (``None``: the fingertip, which also
        drives the master itself with ``P = I``; ``j``: joint ``j``) has the gradient
        ``A_i = P_i X_d`` with one ``X_d`` per driver, so each sum over fingers is a sum over
        drivers of a constant matrix times ``X_d``:
        ``sum_i C_i A_i = sum_d S_d X_d`` with ``S_d = sum_{i in d} C_i P_i``, the curl sums
        with ``W^r_d = sum s^r_i P_i``, ``W^v_d = sum s^v_i P_i``, and the hand flux
        ``sum_i s^d_i tr A^v_i = sum_d tr(T_d X^v_d)``, ``T_d = sum s^d_i P_i``.
        The symmetric part of the shear plus the antisymmetric part of the curl sum is
        ``((S + W) X + ((S - W) X)^T) / 2``, so ``S +- W`` are stacked (``2d x d``).

        Returns ``((driver, [S + W^r; S - W^r], [S + W^v; S - W^v], T_d^T), ...)``, the
        fingertip driver first.
        """
        d = len(self.shear_weights[0])
        groups: dict = {None: [np.zeros((d, d)) for _ in range(4)]}
        maps = [np.eye(d)] + [np.asarray(c.P, float) for c in self.couplings]
        drivers = [None] + [c.driver for c in self.couplings]
        for i, (P, drv) in enumerate(zip(maps, drivers)):
            g = groups.setdefault(drv, [np.zeros((d, d)) for _ in range(4)])
            g[0] += np.asarray(self.shear_weights[i], float) @ P
            g[1] += self.sigma_curl_r[i] * P
            g[2] += self.sigma_curl_v[i] * P
            g[3] += self.sigma_div[i] * P
        return tuple((drv, np.vstack([S + Wr, S - Wr]), np.vstack([S + Wv, S - Wv]), np.ascontiguousarray(T.T))
                     for drv, (S, Wr, Wv, T) in groups.items())

    @functools.cached_property
    def _fingertip_terms(self) -> dict:
        return {}

    def fingertip_terms(self, V: np.ndarray) -> tuple:
        """The fingertip driver's constant share ``(B^r, B^v V, tr(T V))`` of the grouped
        sums (:attr:`driver_weights`) for knot-velocity matrix ``V``, and ``(R^H, L^H)``
        from it alone: a fingertip driver's gradients are ``I`` and ``V`` at every
        configuration (:func:`preshape_jacobian`), so for a preshape without joint
        drivers ``R^H`` and ``L^H`` are constant."""
        key = V.tobytes()
        terms = self._fingertip_terms.get(key)
        if terms is None:
            _, Br, Bv, TT = self.driver_weights[0]
            terms = (Br.copy(), Bv @ V, float(np.vdot(TT, V)))
            terms = terms + _preshape_RL(*terms)
            self._fingertip_terms[key] = terms
        return terms


def divergence(A: np.ndarray) -> float:
    return float(np.trace(A))


def curl(A: np.ndarray):
    """Curl of a field with gradient ``A``: ``A_yx - A_xy`` in 2D, a 3-vector in 3D."""
    if A.shape == (2, 2):
        return float(A[1, 0] - A[0, 1])
    return np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])


def spin(c, d: int) -> np.ndarray:
    """The antisymmetric matrix ``W`` whose curl is ``c``."""
    if d == 2:
        return np.array([[0.0, -0.5 * c], [0.5 * c, 0.0]])
    return 0.5 * skew(np.asarray(c, dtype=float))


def sym0(A: np.ndarray) -> np.ndarray:
    """Symmetric trace-free part of ``A``."""
    d = A.shape[0]
    return 0.5 * (A + A.T) - np.trace(A) / d * np.eye(d)


def pinv_and_derivatives(J: np.ndarray, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``J^+`` of a full-row-rank ``J`` and ``d(J^+)/dq_l`` from ``D[l] = dJ/dq_l``.

    ``J^+ = J^T K``, ``K = (J J^T)^{-1}``:
    ``d J^+ = dJ^T K - J^T K (dJ J^T + J dJ^T) K`` (``= -J^-1 dJ J^-1`` for square ``J``).
    """
    JJt = J @ J.T
    d = JJt.shape[0]
    scale = (JJt[0, 0] + JJt[1, 1] + (JJt[2, 2] if d == 3 else 0.0)) / d
    K, det = inverse_small(JJt) if np.isfinite(scale) else (None, 0.0)
    # det(J J^T) / (tr/d)^d is the product of squared singular values over their mean^d:
    # scale-invariant, and zero exactly when J loses rank
    if not np.isfinite(scale) or scale <= 0 or det <= 1e-20 * scale ** d:
        raise SingularJacobianError(
            f"finger Jacobian {np.round(J, 6).tolist()} is singular; the master fingertip gradient is undefined")
    Jp = J.T @ K
    S = D @ J.T  # [l] = dJ_l J^T
    dJp = D.transpose(0, 2, 1) @ K - Jp @ (S + S.transpose(0, 2, 1)) @ K
    return Jp, dJp


def _check_rank(J: np.ndarray) -> np.ndarray:
    """``K = (J J^T)^-1`` of a full-row-rank finger Jacobian, else SingularJacobianError
    (the criterion of :func:`pinv_and_derivatives`)."""
    JJt = J @ J.T
    d = JJt.shape[0]
    scale = float(JJt.trace()) / d
    K, det = inverse_small(JJt) if np.isfinite(scale) else (None, 0.0)
    if not np.isfinite(scale) or scale <= 0 or det <= 1e-20 * scale ** d:
        raise SingularJacobianError(
            f"finger Jacobian {np.round(J, 6).tolist()} is singular; the master fingertip gradient is undefined")
    return K


def preshape_jacobian(master, q, contact, model: MomentumModel, preshape: Preshape) -> np.ndarray:
    """The Preshape Jacobian ``J_x`` (``d x n``) with ``J_x dq_m = dG_x`` (§4.1).

    Computed by driver point rather than by finger (:attr:`Preshape.driver_weights`; the
    same sums regrouped, checked against :func:`~.preshape_fields.preshape_jacobian_reference` and against
    finite differences in the tests). A fingertip-driven finger needs no second
    derivatives: ``v_i = P_i J_m J_m^+ v_m = P_i v_m`` for a full-row-rank ``J_m``, so its
    gradients are ``P_i`` and ``P_i V``. Only a joint driver (the hook) needs
    ``dJ_d/dq`` and ``d(J_m^+)/dq``.

    Raises:
        SingularJacobianError: the master finger is at a kinematic singularity.
    """
    q = np.asarray(q, dtype=float)
    J = master.point_jacobian(q)
    K = _check_rank(J)
    V = model.V
    r = master.point(q) - contact
    acc_r, acc_v, div_v, R, L = preshape.fingertip_terms(V)
    joint_drivers = preshape.driver_weights[1:]
    if joint_drivers:
        # w = J^+ v and dw/dq_l = d(J^+)/dq_l v + J^+ V J e_l, with
        # d(J^+) v = D^T u - J^+ (D w + J D^T u), u = K v (from pinv_and_derivatives)
        D = master.point_jacobian_derivative(q)
        Jp = J.T @ K
        u = K @ (V @ r)
        w = J.T @ u
        Du = u @ D  # (n, n): row l = D_l^T u
        dw = (Du - (D @ w + Du @ J.T) @ Jp.T).T + Jp @ (V @ J)
        for driver, Br, Bv, TT in joint_drivers:
            Jd = master.point_jacobian(q, driver)
            Xv = ((master.point_jacobian_derivative(q, driver) @ w).T + Jd @ dw) @ Jp
            acc_r = acc_r + Br @ (Jd @ Jp)
            acc_v = acc_v + Bv @ Xv
            div_v += float(np.vdot(TT, Xv))  # tr(T X)
        R, L = _preshape_RL(acc_r, acc_v, div_v)
    G_r, G_v = model.partials(r)
    return (G_r @ R + G_v @ L) @ J


def _preshape_RL(acc_r, acc_v, div_v) -> tuple[np.ndarray, np.ndarray]:
    """``(R^H, L^H)`` from the stacked sums ``[sum (S + W) X; sum (S - W) X]``:
    ``(div/d) I + W(curl) + sym0(shear)``, with the master's ``div r = tr(J J^+) = d`` and the
    hand's ``div v``; ``tr(shear)`` is the mean of the two blocks' traces."""
    d = acc_r.shape[1]
    out = []
    for acc, div in ((acc_r, float(d)), (acc_v, div_v)):
        plus, minus = acc[:d], acc[d:]
        M = 0.5 * (plus + minus.T)
        M.flat[::d + 1] += (div - 0.5 * (plus.trace() + minus.trace())) / d
        out.append(M)
    return out[0], out[1]

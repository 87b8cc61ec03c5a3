"""The minimum-momentum Newton knot iteration.

Preshape paper §2.2 (and §4.1 with a Preshape Jacobian):

    q_{k+1} = q_k - J^{-1} G(q_k),       J = dG/dq  (or the Preshape Jacobian J_x),

with ``G`` the finger momentum of :mod:`drake_grasp.enclose.momentum`. The step is
the Newton step (minimum-norm for a redundant finger), safeguarded by halving until
``|G|`` decreases and by clipping to the joint limits. With a Preshape Jacobian the
preshape step is taken whenever it decreases ``|G|``; otherwise that knot falls back to
the exact Newton step (counted in ``KnotResult.fallbacks``), so the fixed point is
always the contact. The iteration *returns* a
:class:`KnotResult` with a status; it never raises on a planning failure and never
produces NaN.

The knots are timed into a joint trajectory by :mod:`.trajectory`.
"""

from __future__ import annotations

import enum
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drake_grasp.enclose.momentum import PLANAR, SPATIAL, MomentumModel
from drake_grasp.enclose.small_linalg import solve_small
from drake_grasp.errors import InvalidInputError, SingularJacobianError


class KnotStatus(str, enum.Enum):
    CONVERGED = "converged"
    SINGULAR = "singular"
    UNREACHABLE = "unreachable"
    MAX_ITER = "max_iter"


@dataclass(frozen=True)
class KnotResult:
    """Outcome of :func:`plan_knots`.

    Attributes:
        status: why the iteration stopped.
        knots: ``(K + 1) x n`` joint knots, ``knots[0] = q0`` (rad). Always finite.
        errors: ``|r_k|``, fingertip distance to the contact at each knot (m).
        momenta: ``|G_k|`` at each knot (the last one is the arrival momentum).
        tips: ``(K + 1) x d`` fingertip positions (m, hand frame).
        message: a human-readable reason for a non-converged status.
        fallbacks: knots where the supplied (preshape) Jacobian gave no momentum
            decrease and the exact Newton step was taken instead.
    """

    status: KnotStatus
    knots: np.ndarray
    errors: np.ndarray
    momenta: np.ndarray
    tips: np.ndarray
    message: str = ""
    fallbacks: int = 0

    @property
    def converged(self) -> bool:
        return self.status is KnotStatus.CONVERGED

    @property
    def iterations(self) -> int:
        return len(self.knots) - 1

    @property
    def arrival_momentum(self) -> float:
        return float(self.momenta[-1])


def default_model(finger) -> MomentumModel:
    """Planar discrepancy (kappa = 1) for a planar finger, linear+angular momentum with a
    radial closing field (kappa = 0) for a spatial one."""
    if finger.dim == 2:
        return MomentumModel(PLANAR)
    return MomentumModel(SPATIAL, curl_ratio=0.0)


def _inputs(finger, q0, contact):
    q0 = np.asarray(q0, dtype=float)
    contact = np.asarray(contact, dtype=float)
    if q0.shape != (finger.n,) or not np.isfinite(q0).all():
        raise InvalidInputError(f"q0 must be {finger.n} finite joint angles (rad), got {q0!r}")
    if contact.shape != (finger.dim,) or not np.isfinite(contact).all():
        raise InvalidInputError(f"contact must be a finite {finger.dim}-vector (m), got {contact!r}")
    slack = 1e-9
    if np.any(q0 < finger.lower - slack) or np.any(q0 > finger.upper + slack):
        raise InvalidInputError(f"q0 {q0} is outside the joint limits [{finger.lower}, {finger.upper}] (rad)")
    return q0, contact


def newton_step(J: np.ndarray, G: np.ndarray, cond_max: float) -> np.ndarray | None:
    """``-J^{-1} G`` (minimum-norm for a wide ``J``), or ``None`` if ``J`` is singular."""
    if not np.isfinite(J).all():
        return None
    if J.shape == (2, 2):  # closed form: the planar planner calls this ~35 times per plan
        a, b, c, d = J[0, 0], J[0, 1], J[1, 0], J[1, 1]
        det = a * d - b * c
        fro2 = a * a + b * b + c * c + d * d
        smax2 = 0.5 * (fro2 + math.sqrt(max(fro2 * fro2 - 4.0 * det * det, 0.0)))
        if smax2 == 0.0 or det * det <= smax2 * smax2 / (cond_max * cond_max):
            return None
        return -np.array([d * G[0] - b * G[1], -c * G[0] + a * G[1]]) / det
    A = J @ J.T
    well = False
    if A.shape == (3, 3):
        # a cheap sufficient test before the SVD: with l1 >= l2 >= l3 > 0 the eigenvalues of
        # A = J J^T, l3 / l1 >= det A / l1^3 >= det A / tr(A)^3, and cond(J)^2 = l1 / l3.
        # Trusted only where det A is far above its round-off (>= 1e-12 tr^3: cond(J) < 1e6)
        (a, b, c), (_, e, f), (_, _, i) = A.tolist()
        tr = a + e + i
        det = a * (e * i - f * f) - b * (b * i - f * c) + c * (b * f - e * c)
        well = tr > 0.0 and det > tr * tr * tr * max(1.0 / (cond_max * cond_max), 1e-12)
    if not well:
        s = np.linalg.svd(J, compute_uv=False)
        if s[0] == 0.0 or s[-1] <= s[0] / cond_max:
            return None
    if J.shape[0] == J.shape[1]:
        return -solve_small(J, G)
    return -J.T @ solve_small(A, G)


def plan_knots(finger, q0, contact, model: MomentumModel | None = None, *,
               jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
               tol: float = 1e-6, max_iter: int = 100, cond_max: float = 1e8,
               preshape_halvings: int = 4, exact_tail: float = 0.0) -> KnotResult:
    """Knot points from ``q0`` to the configuration where the fingertip touches ``contact``.

    Args:
        finger: a :class:`~drake_grasp.enclose.planar_finger.PlanarFinger` or ``SerialChain``.
        q0: start joint angles (rad), inside the joint limits.
        contact: desired contact point of the fingertip (m, hand frame).
        model: momentum model; default :func:`default_model`.
        jacobian: ``q -> J`` replacing ``dG/dq`` (e.g. a Preshape Jacobian); it may raise
            :class:`SingularJacobianError`, which counts as a fallback.
        tol: converged when the fingertip is within ``tol`` of the contact (m).
        max_iter: at most this many knots after ``q0``.
        cond_max: a Jacobian with condition number above this is singular.
        preshape_halvings: step halvings tried with ``jacobian`` before falling back to
            the exact Newton step for that knot.
        exact_tail: once the fingertip is within ``exact_tail`` times its start distance
            of the contact, ``jacobian`` is no longer evaluated and the exact Newton step
            finishes the iteration (quadratic convergence for the spatial momentum; these
            knots are not fallbacks). ``0`` uses ``jacobian`` to the end. The path then
            differs from the full preshape iteration's only inside that last fraction.

    Returns:
        A :class:`KnotResult`; inputs that are not usable raise :class:`InvalidInputError`.
    """
    q, contact = _inputs(finger, q0, contact)
    if not 0.0 <= exact_tail < 1.0:
        raise InvalidInputError(f"exact_tail must be a fraction in [0, 1), got {exact_tail!r}")
    model = default_model(finger) if model is None else model
    if model.dim != finger.dim:
        raise InvalidInputError(f"a {model.kind} momentum model needs a {model.dim}D finger, "
                                f"got a {finger.dim}D one")
    tip = finger.point(q)
    r = tip - contact
    G = model.momentum(r)
    knots, errors, momenta, tips = [q], [np.linalg.norm(r)], [np.linalg.norm(G)], [tip]

    fallbacks = 0

    def result(status, message=""):
        return KnotResult(status, np.array(knots), np.array(errors), np.array(momenta),
                          np.array(tips), message, fallbacks)

    centre, outer, inner = finger.reach_ball()
    dist = float(np.linalg.norm(contact - centre))
    if dist > outer * (1 + 1e-12) or dist < inner * (1 - 1e-12):
        return result(KnotStatus.UNREACHABLE,
                      f"contact is {dist:.4g} m from the finger base; reachable: [{inner:.4g}, {outer:.4g}] m")

    tail = exact_tail * errors[0]
    for _ in range(max_iter):
        if errors[-1] <= tol:
            return result(KnotStatus.CONVERGED)
        use_jacobian = jacobian is not None and errors[-1] > tail
        step, fell_back, failure = _knot_step(finger, model, contact, q, r, G, momenta[-1],
                                              jacobian if use_jacobian else None, cond_max, preshape_halvings)
        fallbacks += fell_back
        if failure is not None:
            return result(*failure)
        q, tipn, r, G, gn = step
        knots.append(q)
        errors.append(math.sqrt(float(r @ r)))
        momenta.append(gn)
        tips.append(tipn)
    if errors[-1] <= tol:
        return result(KnotStatus.CONVERGED)
    return result(KnotStatus.MAX_ITER, f"{max_iter} knots without reaching the contact "
                                       f"(remaining error {errors[-1]:.3g} m)")


def _line_search(finger, model, contact, q, dq, g0, halvings):
    """``(q, tip, r, G, |G|)`` at the first of ``q + dq``, ``q + dq/2``, ... (clipped to the
    joint limits, ``halvings`` tries) whose momentum is below ``g0``, or None."""
    lo, hi = finger.lower, finger.upper
    lam = 1.0
    for _ in range(halvings):
        qn = np.minimum(np.maximum(q + lam * dq, lo), hi)  # np.clip costs more on 4-vectors
        tipn = finger.point(qn)
        rn = tipn - contact
        Gn = model.momentum(rn)
        gn = math.sqrt(float(Gn @ Gn))
        if gn < g0:  # False for NaN
            return qn, tipn, rn, Gn, gn
        lam *= 0.5
    return None


def _knot_step(finger, model, contact, q, r, G, g0, jacobian, cond_max, preshape_halvings):
    """One knot of :func:`plan_knots` from ``q``: ``(step, fell_back, failure)``.

    ``step`` is :func:`_line_search`'s tuple, taken along the Newton step of ``jacobian``
    (None: the exact momentum Jacobian only) or, when that gives no decrease
    (``fell_back``), of the exact one; ``failure`` is ``(status, message)`` when no step
    decreases the momentum (``step`` then None).
    """
    step, fell_back = None, False
    if jacobian is not None:
        try:
            dq = newton_step(jacobian(q), G, cond_max)
        except SingularJacobianError:
            dq = None
        if dq is not None:
            step = _line_search(finger, model, contact, q, dq, g0, preshape_halvings)
        if step is None:
            fell_back = True
    if step is None:
        dq = newton_step(model.gradient(r) @ finger.point_jacobian(q), G, cond_max)
        if dq is None:
            return None, fell_back, (KnotStatus.SINGULAR, f"momentum Jacobian is singular at q = {np.round(q, 6)}")
        step = _line_search(finger, model, contact, q, dq, g0, 40)
    if step is None:
        lo, hi = finger.lower, finger.upper
        if np.any(np.isclose(q, lo) | np.isclose(q, hi)):
            return None, fell_back, (KnotStatus.UNREACHABLE,
                                     f"iteration stalled at the joint limits (q = {np.round(q, 6)}): the contact "
                                     "is outside the workspace within the limits")
        return None, fell_back, (KnotStatus.SINGULAR,
                                 f"no step reduces the momentum at q = {np.round(q, 6)} (singular region)")
    return step, fell_back, None


@dataclass(frozen=True)
class ConvergenceRate:
    """``e_{k+1} ~ C e_k^order``; ``ratio`` is ``e_{k+1}/e_k`` over the tail."""

    order: float
    ratio: float


def estimate_convergence(errors, floor: float = 1e-12, tail: int = 3) -> ConvergenceRate:
    """Empirical order and ratio of an error sequence: the median over the last ``tail``
    steps above ``floor`` (errors at round-off level would spoil the order). NaN fields
    if there are fewer than three usable errors."""
    e = np.asarray(errors, dtype=float)
    e = e[e > floor]
    if len(e) < 3:
        return ConvergenceRate(float("nan"), float("nan"))
    ratios = e[1:] / e[:-1]
    orders = np.log(e[2:] / e[1:-1]) / np.log(e[1:-1] / e[:-2])
    return ConvergenceRate(float(np.median(orders[-tail:])), float(np.median(ratios[-tail:])))


def time_plan(repeats: int = 200, seed: int = 0) -> dict[str, float]:
    """Benchmark: median wall time (s) of one plan and the mean number of knots.

    * ``planar``: :func:`plan_knots` on the papers' unit 2-link finger (planar
      discrepancy, ~34 knots to 1 µm, i.e. 1e-6 of the finger length);
    * ``allegro_index``: :func:`plan_knots` on the Allegro index finger (spatial momentum,
      quadratic convergence, to 1 µm);
    * ``pinch_2d``: :func:`~drake_grasp.enclose.master_slave.plan_grasp` of the planar
      pinch (Preshape Jacobian at every knot + slave IK), two fingers;
    * ``cylindrical_allegro``: ``plan_grasp`` of the Allegro cylindrical grasp, three fingers.

    Divide the ``plan_grasp`` times by the number of fingers for a per-finger figure.
    """
    from drake_grasp.enclose.allegro_kinematics import allegro_finger
    from drake_grasp.enclose.planar_finger import PlanarFinger
    from drake_grasp.enclose.master_slave import plan_grasp
    from drake_grasp.enclose.preshape2d import pinch, planar_hand
    from drake_grasp.enclose.preshape3d import cylindrical_grasp

    rng = np.random.default_rng(seed)
    planar = PlanarFinger()
    index, middle, ring = (allegro_finger(n) for n in ("index", "middle", "ring"))
    f1, f2 = planar_hand()

    def planar_case():
        q0 = np.array([np.pi / 2, 0.0]) + rng.uniform([-0.6, 0.3], [0.6, 1.5])
        c = planar.point(np.array([np.pi / 2 + 0.5, 1.2]))
        return lambda: plan_knots(planar, q0, c).iterations

    def index_case():
        q0, qc = rng.uniform(index.lower, index.upper), rng.uniform(index.lower, index.upper)
        return lambda: plan_knots(index, q0, index.point(qc)).iterations

    def pinch_case():
        q0 = rng.uniform([1.0, 0.6], [1.3, 1.0])
        c = f1.point(rng.uniform([1.0, 0.6], [1.3, 1.0]))
        return lambda: plan_grasp(f1, c, pinch(f2, q0, q0)).master.iterations

    def cylindrical_case():
        q0 = np.array([0.0, 0.6, 0.5, 0.4]) + rng.uniform(-0.1, 0.1, 4)
        c = index.point(np.array([0.0, 0.85, 0.7, 0.6]) + rng.uniform(-0.1, 0.1, 4))
        ps = cylindrical_grasp([(middle, q0), (ring, q0)], q0)
        return lambda: plan_grasp(index, c, ps).master.iterations

    out: dict[str, float] = {}
    for name, make in (("planar", planar_case), ("allegro_index", index_case),
                       ("pinch_2d", pinch_case), ("cylindrical_allegro", cylindrical_case)):
        times, iters = [], []
        for _ in range(repeats):
            run = make()
            if hasattr(os, "sched_yield"):
                os.sched_yield()  # a fresh scheduler slice, as in tasks.enclose.planning_times
            t0 = time.perf_counter()
            iters.append(run())
            times.append(time.perf_counter() - t0)
        out[f"{name}_s"] = float(np.median(times))
        out[f"{name}_knots"] = float(np.mean(iters))
    return out


def convergence_report() -> dict[str, ConvergenceRate]:
    """Measured convergence of the knot iteration on fixed reference problems.

    ``planar``: the planar discrepancy on the unit 2-link finger (expected order 1,
    position ratio 2/3); ``spatial``: ``G3`` on the Allegro index finger (order 2).
    """
    from drake_grasp.enclose.allegro_kinematics import allegro_finger
    from drake_grasp.enclose.planar_finger import PlanarFinger

    planar = PlanarFinger()
    index = allegro_finger("index")
    res_p = plan_knots(planar, [1.2, 0.8], planar.point(np.array([1.9, 1.1])), tol=1e-9)
    res_s = plan_knots(index, [0.0, 0.4, 0.4, 0.3], index.point(np.array([0.1, 0.9, 0.8, 0.6])), tol=1e-12)
    # the spatial iteration reaches round-off in 7 knots: rate from its last clean step
    return {"planar": estimate_convergence(res_p.errors),
            "spatial": estimate_convergence(res_s.errors, floor=1e-13, tail=1)}


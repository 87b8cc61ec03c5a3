import numpy as np
import pytest

from drake_grasp.enclose import (KnotStatus, MomentumModel, estimate_convergence, field_gradients,
                                 finger_momentum, hand_flux_curl, hook, pinch, plan_clearance,
                                 plan_grasp, planar_hand, preshape_jacobian, unilateral_pinch)
from drake_grasp.enclose.preshape import curl, divergence, spin, sym0
from drake_grasp.enclose.preshape_fields import FieldGradients, assemble_preshape_jacobian, field_derivatives, \
    slave_fields

MODEL = MomentumModel("planar", knot_interval=0.1, curl_ratio=1.0)
F1, F2 = planar_hand()
Q0 = np.array([1.2, 0.9])
CONTACT = F1.point(np.array([1.2, 1.0]))  # tips 0.55 apart: an object between them
PRESHAPES = {"unilateral_pinch": unilateral_pinch(F2, Q0, Q0), "pinch": pinch(F2, Q0, Q0),
             "hook": hook(F2, Q0, Q0)}


def central_fd(f, q, h=1e-6):
    q = np.asarray(q, dtype=float)
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(len(q))], axis=-1)


def fd_gradients(master, q, contact, model, ps):
    Jp = np.linalg.pinv(master.point_jacobian(q))
    A_r, A_v = [], []
    for i in range(ps.fingers):
        A_r.append(central_fd(lambda x: slave_fields(master, x, contact, model, ps)[i][0], q) @ Jp)
        A_v.append(central_fd(lambda x: slave_fields(master, x, contact, model, ps)[i][1], q) @ Jp)
    return FieldGradients(tuple(A_r), tuple(A_v))


@pytest.mark.parametrize("name", list(PRESHAPES))
@pytest.mark.parametrize("q", [[1.25, 0.8], [0.9, 1.6], [2.0, 0.4]])
def test_preshape_jacobian_matches_finite_differences(name, q):
    ps, q = PRESHAPES[name], np.array(q)
    _, _, ders = field_derivatives(F1, q, CONTACT, MODEL, ps)
    for i, (dr, dv) in enumerate(ders):
        np.testing.assert_allclose(dr, central_fd(lambda x: slave_fields(F1, x, CONTACT, MODEL, ps)[i][0], q),
                                   atol=1e-8)
        np.testing.assert_allclose(dv, central_fd(lambda x: slave_fields(F1, x, CONTACT, MODEL, ps)[i][1], q),
                                   rtol=1e-7, atol=1e-6)
    Jx = preshape_jacobian(F1, q, CONTACT, MODEL, ps)
    Jx_fd = assemble_preshape_jacobian(F1, q, CONTACT, MODEL, ps, fd_gradients(F1, q, CONTACT, MODEL, ps))
    np.testing.assert_allclose(Jx, Jx_fd, rtol=1e-6, atol=1e-6 * np.abs(Jx).max())


def test_unilateral_pinch_jacobian_is_the_finger_momentum_jacobian():
    q = np.array([1.5, 0.7])
    Jx = preshape_jacobian(F1, q, CONTACT, MODEL, PRESHAPES["unilateral_pinch"])
    np.testing.assert_allclose(Jx, central_fd(lambda x: finger_momentum(F1, x, CONTACT, MODEL), q), rtol=1e-6)


def test_gradient_split_into_flux_curl_and_shear_is_exact():
    A = np.array([[0.3, -1.2], [0.7, 2.0]])
    np.testing.assert_allclose(divergence(A) / 2 * np.eye(2) + spin(curl(A), 2) + sym0(A), A)


def test_pinch_hand_curls_vanish_and_flux_adds():
    q = np.array([1.4, 0.7])
    h = hand_flux_curl(field_gradients(F1, q, CONTACT, MODEL, PRESHAPES["pinch"]), PRESHAPES["pinch"])
    assert h.curl_v == 0 and h.curl_r == 0
    assert h.div_v == pytest.approx(-2 / MODEL.knot_interval)  # master -2/dt, mirrored slave 0


def test_hook_flux_and_curl_depend_on_the_configuration():
    ps = PRESHAPES["hook"]
    a = hand_flux_curl(field_gradients(F1, np.array([1.2, 0.8]), CONTACT, MODEL, ps), ps)
    b = hand_flux_curl(field_gradients(F1, np.array([1.7, 1.4]), CONTACT, MODEL, ps), ps)
    assert abs(a.curl_r - b.curl_r) > 0.1 and abs(a.div_v - b.div_v) > 0.1


@pytest.mark.parametrize("name", ["pinch", "hook"])
def test_master_slave_plan_keeps_the_coupling(name):
    ps = PRESHAPES[name]
    plan = plan_grasp(F1, CONTACT, ps, MODEL, max_iter=400)
    assert plan.status is KnotStatus.CONVERGED, plan.message
    assert plan.master.errors[-1] <= 1e-6
    coupling = ps.couplings[0]
    x0, p0 = F2.point(coupling.q0), F1.point(Q0, coupling.driver)
    for qm, qs in zip(*plan.knots):
        np.testing.assert_allclose(F2.point(qs) - x0, coupling.P @ (F1.point(qm, coupling.driver) - p0),
                                   atol=1e-7)
    assert plan_clearance([F1, F2], plan, link_radius=0.03, tip_radius=0.05) > 0
    rate = estimate_convergence(plan.master.errors)
    assert rate.order == pytest.approx(1.0, abs=0.1) and rate.ratio < 0.75
    assert plan.master.fallbacks == 0  # every knot used the Preshape Jacobian step


def test_pinch_converges_from_most_starts():
    rng = np.random.default_rng(0)
    ok = 0
    for _ in range(30):
        q0 = rng.uniform([0.8, 0.3], [1.8, 1.5])
        c = F1.point(rng.uniform([0.8, 0.3], [1.8, 1.5]))
        plan = plan_grasp(F1, c, pinch(F2, q0, q0), MODEL)
        ok += plan.converged
        assert np.isfinite(plan.knots[0]).all() and np.isfinite(plan.knots[1]).all()
    assert ok / 30 > 0.9


def test_preshape_inputs_are_checked():
    from drake_grasp.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="master joint in 1..1"):
        hook(F2, Q0, Q0, joint=2)
    with pytest.raises(InvalidInputError, match="2x2"):
        from drake_grasp.enclose.preshape import Coupling, Preshape

        Preshape("bad", (1.0, 1.0), (1.0, 1.0), (1.0, 1.0), (np.eye(2), np.eye(2)),
                 (Coupling(F2, Q0, np.eye(3)),), Q0)

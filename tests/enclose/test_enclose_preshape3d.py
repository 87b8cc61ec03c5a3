import numpy as np
import pytest

from drake_grasp.enclose import (LINK_RADIUS, TIP_RADIUS, KnotStatus, LimitGrasp, MomentumModel,
                                 allegro_finger, capping_rotation, classify_limit_grasp,
                                 cylindrical_grasp, fingertip_grasp, hand_motion, hook_grasp,
                                 plan_clearance, plan_grasp, preshape_jacobian)
from drake_grasp.enclose.preshape_fields import FieldGradients, assemble_preshape_jacobian, field_derivatives, \
    slave_fields
from drake_grasp.errors import InvalidInputError

INDEX, MIDDLE, RING, THUMB = (allegro_finger(n) for n in ("index", "middle", "ring", "thumb"))
QF0 = np.array([0.0, 0.6, 0.5, 0.4])
QT0 = np.array([0.42, 1.07, 0.71, 1.56])
CONTACT = INDEX.point(np.array([0.0, 0.85, 0.7, 0.6]))
MODELS = [MomentumModel("spatial", curl_ratio=0.0),
          MomentumModel("spatial", curl_ratio=0.5, curl_axis=(0.0, 1.0, 0.0))]


def preshapes():
    return {
        "fingertip": (fingertip_grasp([(MIDDLE, QF0), (THUMB, QT0)], QF0, 0.0, np.pi, 0.0, np.pi / 2),
                      [INDEX, MIDDLE, THUMB]),
        "cylindrical": (cylindrical_grasp([(MIDDLE, QF0), (RING, QF0)], QF0), [INDEX, MIDDLE, RING]),
        "hook": (hook_grasp(INDEX, [(MIDDLE, QF0), (RING, QF0)], QF0), [INDEX, MIDDLE, RING]),
    }


def central_fd(f, q, h=1e-6):
    q = np.asarray(q, dtype=float)
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(len(q))], axis=-1)


@pytest.mark.parametrize("name", ["fingertip", "cylindrical", "hook"])
@pytest.mark.parametrize("model", MODELS, ids=["kappa0", "kappa0.5"])
def test_3d_preshape_jacobian_matches_finite_differences(name, model):
    ps, _ = preshapes()[name]
    q = QF0 + np.array([0.05, 0.1, -0.05, 0.1])
    _, Jp, ders = field_derivatives(INDEX, q, CONTACT, model, ps)
    A_r, A_v = [], []
    for i, (dr, dv) in enumerate(ders):
        fr = central_fd(lambda x: slave_fields(INDEX, x, CONTACT, model, ps)[i][0], q)
        fv = central_fd(lambda x: slave_fields(INDEX, x, CONTACT, model, ps)[i][1], q)
        assert np.abs(dr - fr).max() < 1e-9
        assert np.abs(dv - fv).max() < 1e-7 * max(1.0, np.abs(dv).max())
        A_r.append(fr @ Jp)
        A_v.append(fv @ Jp)
    Jx = preshape_jacobian(INDEX, q, CONTACT, model, ps)
    Jx_fd = assemble_preshape_jacobian(INDEX, q, CONTACT, model, ps, FieldGradients(tuple(A_r), tuple(A_v)))
    assert Jx.shape == (3, 4)
    assert np.abs(Jx - Jx_fd).max() < 1e-6 * np.abs(Jx).max()


@pytest.mark.parametrize("name", ["fingertip", "cylindrical", "hook"])
@pytest.mark.parametrize("model", MODELS, ids=["kappa0", "kappa0.5"])
def test_allegro_grasp_plans_keep_couplings_without_collision(name, model):
    ps, fingers = preshapes()[name]
    plan = plan_grasp(INDEX, CONTACT, ps, model)
    assert plan.status is KnotStatus.CONVERGED, plan.message
    assert plan.master.errors[-1] <= 1e-6
    for c, knots in zip(ps.couplings, plan.knots[1:]):
        x0, p0 = c.finger.point(c.q0), INDEX.point(QF0, c.driver)
        for qm, qs in zip(plan.knots[0], knots):
            err = np.linalg.norm(c.finger.point(qs) - x0 - c.P @ (INDEX.point(qm, c.driver) - p0))
            assert err < 1e-7
            assert np.all(qs >= c.finger.lower) and np.all(qs <= c.finger.upper)
    assert plan_clearance(fingers, plan, link_radius=LINK_RADIUS, tip_radius=TIP_RADIUS) > 0


def test_fingertip_grasp_slave_velocity_angles_in_the_capping_surface():
    alpha, beta, delta = 0.0, np.pi, np.pi / 2
    ps, _ = preshapes()["fingertip"]
    plan = plan_grasp(INDEX, CONTACT, ps, MODELS[0])
    R = capping_rotation(0.0, delta)
    n = R[:, 2]
    tips = [np.array([f.point(q) for q in k]) for f, k in zip((INDEX, MIDDLE, THUMB), plan.knots)]
    d = [np.diff(t, axis=0)[0] for t in tips]  # first-knot displacements
    inplane = [x - (x @ n) * n for x in d]
    for a, x in zip((alpha, beta), inplane[1:]):
        cos = inplane[0] @ x / (np.linalg.norm(inplane[0]) * np.linalg.norm(x))
        assert cos == pytest.approx(np.cos(a), abs=1e-6)
    assert d[1] @ n == pytest.approx(d[0] @ n, abs=1e-9) and d[2] @ n == pytest.approx(d[0] @ n, abs=1e-9)


def test_hook_needs_a_valid_joint():
    with pytest.raises(InvalidInputError, match="hook joint"):
        hook_grasp(INDEX, [(MIDDLE, QF0), (RING, QF0)], QF0, joint=0)
    with pytest.raises(InvalidInputError, match="two slaves"):
        cylindrical_grasp([(MIDDLE, QF0)], QF0)


def test_limit_grasp_classification_follows_the_paper():
    assert classify_limit_grasp(0.0, 1.0, 1.0, 1.0) is LimitGrasp.FIST
    assert classify_limit_grasp(0.01, 0.02, 1.0, 1.0) is LimitGrasp.STRETCHED_PINCH
    assert classify_limit_grasp(0.97, 0.01, 1.0, 1.0) is LimitGrasp.PALMAR
    assert classify_limit_grasp(0.5, 0.5, 1.0, 1.0) is LimitGrasp.INTERMEDIATE


def test_limit_grasps_from_hand_motions():
    fingers, qs = [INDEX, MIDDLE, RING], [QF0] * 3
    curling = np.array([0.0, 1.0, 1.0, 1.0])
    v = MIDDLE.point_jacobian(QF0) @ curling
    side = np.cross(v, [0.0, 1.0, 0.0])  # capping normal perpendicular to the fingertip velocity
    fist = hand_motion(fingers, qs, [curling] * 3, normal=side)
    assert fist.classify() is LimitGrasp.FIST
    assert hand_motion(fingers, qs, [np.zeros(4)] * 3).classify() is LimitGrasp.STRETCHED_PINCH
    # counter-rotating joints: the distal links translate (zero curl) along the capping normal
    translate = np.array([0.0, 1.0, -1.0, 0.0])
    vt = MIDDLE.point_jacobian(QF0) @ translate
    palmar = hand_motion(fingers, qs, [translate] * 3, normal=vt)
    assert palmar.curl == pytest.approx(0.0, abs=1e-12)
    assert palmar.classify() is LimitGrasp.PALMAR


@pytest.mark.parametrize("name", ["fingertip", "cylindrical", "hook"])
def test_preshape_gradients_are_the_flux_curl_shear_decomposition(name):
    """The batched ``(R^H, L^H)`` equal the definition term by term (docs/enclose.md §4)."""
    from drake_grasp.enclose.preshape import spin, sym0
    from drake_grasp.enclose.preshape_fields import field_gradients, hand_flux_curl, preshape_gradients

    ps, _ = preshapes()[name]
    q = QF0 + np.array([0.05, 0.1, -0.05, 0.1])
    g = field_gradients(INDEX, q, CONTACT, MODELS[1], ps)
    h = hand_flux_curl(g, ps)
    C = ps.shear_weights
    L_ref = h.div_v / 3 * np.eye(3) + spin(h.curl_v, 3) + sym0(sum(c @ a for c, a in zip(C, g.A_v)))
    R_ref = np.trace(g.A_r[0]) / 3 * np.eye(3) + spin(h.curl_r, 3) + sym0(sum(c @ a for c, a in zip(C, g.A_r)))
    R, L = preshape_gradients(g, ps)
    np.testing.assert_allclose(R, R_ref, atol=1e-12 * np.abs(R_ref).max())
    np.testing.assert_allclose(L, L_ref, atol=1e-12 * np.abs(L_ref).max())

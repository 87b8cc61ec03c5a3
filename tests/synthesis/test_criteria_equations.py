"""The criteria-based planner's equations (Hester et al. Eqs. 6, 9–21): hand-computed cases,
finite differences of the contact Jacobian, and independent references for GQ and JTR."""

import numpy as np
import pytest
from scipy.optimize import linprog

from drake_grasp.errors import InvalidInputError
from drake_grasp.models.allegro_fk import finger_fk
from drake_grasp.synthesis.criteria_grid import _segment_distances, contact_jacobians
from drake_grasp.synthesis.criteria_quality import (grasp_matrix, grasp_objective, grasp_quality,
                                                    joint_torque_ratio, load_task_wrenches, selection_criterion,
                                                    vtr_grasp_matrix)
from drake_grasp.synthesis.criteria_transmission import (contact_maps, finger_criteria, force_ratios,
                                                         hand_criterion, pyramid_edges, transmission_ratio,
                                                         twist_ellipsoid, velocity_ratios)
from drake_grasp.synthesis.quality import contact_wrenches, epsilon


def test_transmission_ratios_of_a_diagonal_jacobian():
    J = np.diag([0.2, 0.5, 1.0])
    assert transmission_ratio(J, np.array([1.0, 0, 0]), "velocity") == pytest.approx(0.2)  # Eq. 9
    assert transmission_ratio(J, np.array([0, 1.0, 0]), "force") == pytest.approx(2.0)  # Eq. 13
    singular = np.diag([0.2, 0.0, 1.0])
    assert transmission_ratio(singular, np.array([0, 1.0, 0]), "velocity") < 1e-5  # cannot move that way
    with pytest.raises(InvalidInputError, match="velocity"):
        transmission_ratio(J, np.ones(3), "speed")


def test_velocity_ratio_of_translations_and_a_rotation():
    J = np.diag([0.2, 0.5, 1.0])
    G = contact_maps(np.array([0.0, 0.3, 0.0]), np.zeros(3), 1.0)
    A = velocity_ratios(J, G, np.eye(6))  # Eq. 10
    assert A[:3] == pytest.approx([0.2, 0.5, 1.0])
    # ω = x moves the contact at r = (0, 0.3, 0) with ω × r = (0, 0, 0.3): A = 1.0 / 0.3
    assert A[3] == pytest.approx(1.0 / 0.3)
    # a contact velocity of G_iᵀ U: [I; [r]×]ᵀ (v, ω) = v + ω × r
    V = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    assert G.T @ V == pytest.approx(V[:3] + np.cross(V[3:], [0.0, 0.3, 0.0]))


def test_force_ratios_of_an_isotropic_finger_and_the_finger_sums():
    n = np.array([0.0, 0.0, 1.0])
    edges = pyramid_edges(n, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), 0.5)  # Eq. 8
    # inward along -n, corners on the cone: tangential part mu times the normal part
    assert np.all(edges[:, 2] < 0)
    assert np.linalg.norm(edges[:, :2], axis=1) / -edges[:, 2] == pytest.approx(np.full(4, 0.5))
    B = force_ratios(0.25 * np.eye(3), edges)  # Eq. 14: (e·(s² I) e)^(-1/2) = 1/s
    assert B == pytest.approx(np.full(4, 4.0))
    e_f, e_v, A, _ = finger_criteria(0.25 * np.eye(3), np.zeros(3) + [0, 0, 0.1], n, np.array([1.0, 0, 0]),
                                     np.array([0, 1.0, 0]), center=np.zeros(3), length=1.0, mu=0.5,
                                     delta=(1, 10, 1, 1, 1, 1))
    assert e_f == pytest.approx(4 * 16.0)  # Eq. 15 over four edges
    assert e_v == pytest.approx(np.dot([1, 10, 1, 1, 1, 1], A ** 2))  # Eq. 11
    assert A[:3] == pytest.approx([0.25] * 3)
    assert hand_criterion(np.array([1.0, 2.0, 6.0])) == pytest.approx(3.0)  # Eqs. 12, 16, w = 1/n
    assert hand_criterion(np.array([1.0, 2.0, 6.0]), (1, 0, 0)) == pytest.approx(1.0)


def test_criteria_are_unitless_under_the_length_scale():
    """Lengths scaled by k with L scaled by k: the same criteria."""
    rng = np.random.default_rng(0)
    J, p = rng.normal(size=(3, 4)) * 0.05, rng.normal(size=3) * 0.04
    n = np.array([0.0, 0.6, 0.8])
    t1 = np.array([1.0, 0, 0])
    t2 = np.cross(-n, t1)
    a = finger_criteria(J, p, n, t1, t2, center=np.zeros(3), length=0.1, mu=0.5)
    b = finger_criteria(10 * J, 10 * p, n, t1, t2, center=np.zeros(3), length=1.0, mu=0.5)
    assert a[0] == pytest.approx(b[0]) and a[1] == pytest.approx(b[1])


def test_contact_jacobian_matches_finite_differences():
    """The contact point is a point of the distal link: its finite-difference velocity is the Jacobian."""
    from drake_grasp.models.allegro_fk import allegro_fingers, finger_chain

    finger = allegro_fingers()["index"]
    q0 = np.array([0.1, 0.6, 0.5, 0.4])
    R_OH = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    normal = np.array([0.3, 0.2, -0.9]) / np.linalg.norm([0.3, 0.2, -0.9])
    contact_H, jac = contact_jacobians("index", q0[None], R_OH, normal[None])
    rot0, _, tip0 = finger_chain(finger, q0[None])
    body = rot0[3][0].T @ (contact_H[0] - tip0[0])  # the contact in the distal link's frame

    def point_O(q):
        rot, _, tip = finger_chain(finger, q[None])
        return R_OH @ (tip[0] + rot[3][0] @ body)

    h = 1e-6
    fd = np.stack([(point_O(q0 + h * e) - point_O(q0 - h * e)) / (2 * h) for e in np.eye(4)], axis=1)
    assert jac[0] == pytest.approx(fd, abs=1e-8)
    assert np.linalg.norm(contact_H[0] - finger_fk("index", q0)[0]) == pytest.approx(0.012)


def _cylinder_triple():
    ang = np.radians([0, 120, 240])
    p = np.stack([0.033 * np.cos(ang), 0.033 * np.sin(ang), np.full(3, 0.06)], 1)
    n = p - [0, 0, 0.06]
    return p, n / np.linalg.norm(n, axis=1, keepdims=True), np.array([0, 0, 0.06])


def _gq_by_lp(w, task):
    """max s with s t = Σ α_k w_k, Σ α <= 1, α >= 0, the smallest over t (Eqs. 17–19, independently)."""
    out = []
    for t in task:
        m = len(w)
        res = linprog(np.r_[np.zeros(m), -1.0], A_eq=np.c_[w.T, -t], b_eq=np.zeros(6),
                      A_ub=np.r_[np.ones(m), 0.0][None], b_ub=[1.0], bounds=(0, None), method="highs")
        out.append(-res.fun)
    return min(out)


def test_gq_agrees_with_a_linear_programme_and_bounds_by_epsilon():
    p, n, c = _cylinder_triple()
    lam = 1 / 0.07
    task = np.random.default_rng(1).normal(size=(5, 6))
    gq = grasp_quality(p[None], n[None], task, mu=0.5, center=c, torque_scale=lam)[0]
    w = contact_wrenches(p, n, mu=0.5, num_edges=4, center=c, torque_scale=lam).reshape(-1, 6)
    scaled = np.c_[task[:, :3], lam * task[:, 3:]]
    assert gq == pytest.approx(_gq_by_lp(w, scaled), rel=1e-6)
    eps = epsilon(p, n, mu=0.5, num_edges=4, center=c, torque_scale=lam)
    assert gq >= eps / np.linalg.norm(scaled, axis=1).max() - 1e-12  # the inscribed ball
    gq2 = grasp_quality(p[None], n[None], 2 * task, mu=0.5, center=c, torque_scale=lam)[0]
    assert gq2 == pytest.approx(gq / 2)  # twice the loads, half the quality (Eq. 19)
    two = grasp_quality(p[None, :2], n[None, :2], task, mu=0.5, center=c, torque_scale=lam)
    assert two[0] == 0.0  # two contacts: no force closure


def test_jtr_balances_the_load_and_scales():
    p, n, c = _cylinder_triple()
    rng = np.random.default_rng(2)
    J = rng.normal(size=(3, 3, 4)) * 0.05
    jtr = joint_torque_ratio(p, n, J, 0.7, mu=0.5, center=c)
    assert 0 < jtr < np.inf
    assert joint_torque_ratio(p, n, J, 1.4, mu=0.5, center=c) == pytest.approx(jtr / 2, rel=1e-6)
    assert joint_torque_ratio(p, n, J, 0.7, 3 * np.eye(6)[:1], mu=0.5, center=c) == pytest.approx(
        3 * joint_torque_ratio(p, n, J, 0.7, np.eye(6)[:1], mu=0.5, center=c), rel=1e-6)
    assert joint_torque_ratio(p[:2], n[:2], J[:2], 0.7, mu=0.5, center=c) == np.inf  # a z force is not balanced


def test_grasp_matrix_maps_consistent_joint_velocities_to_the_object_twist():
    p, _, c = _cylinder_triple()
    J = np.random.default_rng(3).normal(size=(3, 3, 4)) * 0.05
    L = 0.1
    Gh = grasp_matrix(p, J, center=c, length=L)  # Eq. 6
    G = np.concatenate(list(contact_maps(p, c, L)), axis=1)
    Jh = np.zeros((9, 12))
    for i in range(3):
        Jh[3 * i:3 * i + 3, 4 * i:4 * i + 4] = J[i] / L
    V = np.array([0.1, -0.2, 0.3, 0.5, 0.1, -0.4])
    qdot = np.linalg.pinv(Jh) @ (G.T @ V)  # the contacts move with the object (rigid contact)
    assert Gh @ qdot == pytest.approx(V, abs=1e-9)
    u = np.eye(6)[1]
    vtr = vtr_grasp_matrix(Gh, u)  # Eq. 20
    assert vtr == pytest.approx(1 / np.sqrt(u @ np.linalg.solve(Gh @ Gh.T, u)))
    assert vtr_grasp_matrix(np.zeros((6, 12)), u) == 0.0


def test_selection_and_objective_and_their_checks():
    assert selection_criterion(2.0, 4.0, 0.25) == pytest.approx(0.5 + 3.0)
    assert grasp_objective(2.0, 3.0, 0.5, 0.75) == pytest.approx(0.75 * 1.0 + 0.25 * 9.0)  # Eq. 21
    with pytest.raises(InvalidInputError, match="gamma"):
        grasp_objective(1, 1, 1, 1.5)
    with pytest.raises(InvalidInputError, match="delta"):
        twist_ellipsoid((1, 2, 3))


def test_task_wrench_files(tmp_path):
    f = tmp_path / "w.json"
    f.write_text("[[1, 0, 0, 0, 0, 0], [0, 0, -2, 0, 0.1, 0]]")
    assert load_task_wrenches(f).shape == (2, 6)
    t = tmp_path / "w.csv"
    t.write_text("# fx fy fz tx ty tz\n1,0,0,0,0,0\n")
    assert load_task_wrenches(t).shape == (1, 6)
    t.write_text("1,0,0\n")
    with pytest.raises(InvalidInputError, match="six numbers"):
        load_task_wrenches(t)
    with pytest.raises(InvalidInputError, match="does not exist"):
        load_task_wrenches(tmp_path / "missing.json")


def test_segment_distances():
    d = _segment_distances(np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.5, 1.0, 0]),
                           np.array([0.5, 2.0, 0]))
    assert d == pytest.approx(1.0)
    d = _segment_distances(np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([2.0, 0, 1.0]),
                           np.array([3.0, 0, 1.0]))
    assert d == pytest.approx(np.sqrt(2.0))

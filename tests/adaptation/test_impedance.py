"""The virtual-frame impedance law and its LeafSystem on fixed inputs."""

import numpy as np
import pytest

from drake_grasp.adaptation.impedance import (
    DEFAULT_STIFFNESS,
    HandJacobians,
    ImpedanceParams,
    VirtualFrameImpedanceController,
    impedance_forces,
    joint_torques,
)
from drake_grasp.adaptation.virtual_frame import rest_lengths, virtual_frame
from drake_grasp.errors import InvalidInputError

# A fingertip grasp of bottle1 as reached in simulation (rad).
HAND_Q = np.array([-0.01, 0.49, 0.7, 0.75, 0.0, 0.64, 0.65, 0.58, 0.0, 0.05, 0.1, 0.1, 1.36, 0.35, 0.38, 0.74])


@pytest.fixture(scope="module")
def controller():
    return VirtualFrameImpedanceController()


def _context(ctrl, K=DEFAULT_STIFFNESS, squeeze=0.01, gait=(-1, 0, 0, 0), enabled=1.0, q=HAND_Q):
    ctx = ctrl.CreateDefaultContext()
    p, _ = ctrl._jac(q)
    ctrl.GetInputPort("hand_state").FixValue(ctx, np.r_[q, np.zeros(16)])
    ctrl.GetInputPort("stiffness").FixValue(ctx, np.asarray(K, float))
    ctrl.GetInputPort("rest_length").FixValue(ctx, rest_lengths(p) - squeeze)
    ctrl.GetInputPort("gait_target").FixValue(ctx, np.asarray(gait, float))
    ctrl.GetInputPort("enabled").FixValue(ctx, [enabled])
    ctrl.GetInputPort("grasp_centre").FixValue(ctx, np.zeros(4))
    ctrl.ExecuteForcedEvents(ctx)
    return ctx, p


def test_jacobians_match_finite_differences():
    jac = HandJacobians()
    p0, J = jac(HAND_Q)
    eps = 1e-6
    for j in range(16):
        dq = np.zeros(16)
        dq[j] = eps
        fd = (jac(HAND_Q + dq)[0] - jac(HAND_Q - dq)[0]) / (2 * eps)
        np.testing.assert_allclose(J[:, :, j], fd, atol=1e-6)


def test_squeeze_forces_point_inward_and_balance(controller):
    ctx, p = _context(controller)
    F = controller.GetOutputPort("fingertip_forces_desired").Eval(ctx).reshape(3, 3)
    np.testing.assert_allclose(F.sum(axis=0), 0.0, atol=1e-12)  # internal forces only
    inward = p.mean(axis=0) - p
    assert np.all(np.einsum("ij,ij->i", F, inward) > 0)
    # Along v_x (index -> thumb) the thumb is pushed back toward the index with about K_x * depth.
    vx = virtual_frame(p).R[:, 0]
    assert 0.5 * 240 * 0.01 < -F[0] @ vx < 1.5 * 240 * 0.01


def test_torques_are_jt_f_and_reported(controller):
    ctx, p = _context(controller)
    F = controller.GetOutputPort("fingertip_forces_desired").Eval(ctx).reshape(3, 3)
    tau = controller.GetOutputPort("hand_torque_ff").Eval(ctx)
    _, J = controller._jac(HAND_Q)
    np.testing.assert_allclose(tau, np.einsum("fij,fi->j", J, F), atol=1e-12)
    assert np.all(tau[8:12] == 0)  # the ring finger takes no part
    # Closing torques: the index and middle flex (+) to press toward the thumb.
    assert tau[1] > 0 and tau[5] > 0
    np.testing.assert_allclose(controller.GetOutputPort("fingertip_positions").Eval(ctx), p.ravel())


def test_torques_saturate_at_the_effort_limit(controller):
    ctx, _ = _context(controller, K=[5e4, 5e4, 5e4], squeeze=0.05)
    tau = controller.GetOutputPort("hand_torque_ff").Eval(ctx)
    assert np.max(np.abs(tau)) == pytest.approx(0.7)
    assert np.sum(np.isclose(np.abs(tau), 0.7)) >= 3


def test_disabled_or_nan_commands_give_zero_torque(controller):
    ctx, _ = _context(controller, enabled=0.0)
    assert np.all(controller.GetOutputPort("hand_torque_ff").Eval(ctx) == 0)
    ctx, _ = _context(controller, K=[np.nan, 1, 1])
    assert np.all(controller.GetOutputPort("hand_torque_ff").Eval(ctx) == 0)


def test_gaiting_spring_is_gamma_d_squared():
    p = np.array([[0.10, 0.03, 0.06], [0.10, 0.05, 0.15], [0.10, 0.00, 0.15]])
    L = rest_lengths(p)
    target = p[1] + np.array([0.0, 0.02, 0.0])
    base = impedance_forces(p, [0, 0, 0], L)
    F = impedance_forces(p, [0, 0, 0], L, gait_finger=1, gait_target=target, gait_gain=2000.0)
    np.testing.assert_allclose(base, 0.0)
    np.testing.assert_allclose(F[1], [0, 2000.0 * 0.02 * 0.02, 0])
    np.testing.assert_allclose(F[[0, 2]], 0.0)


def test_bad_inputs_are_refused():
    p = np.eye(3) * 0.05
    with pytest.raises(InvalidInputError, match="stiffness must be >= 0"):
        impedance_forces(p, [-1, 0, 0], np.zeros(3))
    with pytest.raises(InvalidInputError, match="gait_finger"):
        impedance_forces(p, [1, 1, 1], np.zeros(3), gait_finger=5, gait_target=np.zeros(3))
    with pytest.raises(InvalidInputError, match="torque_limit"):
        ImpedanceParams(torque_limit=0).validate()
    assert joint_torques(np.ones((3, 3, 16)), np.ones((3, 3)) * 10, 0.7).max() == pytest.approx(0.7)


def test_centre_spring_resists_the_grasp_moving_as_a_whole():
    p = np.array([[0.10, 0.03, 0.06], [0.10, 0.05, 0.15], [0.10, 0.00, 0.15]])
    L = rest_lengths(p) - 0.01
    sag = np.array([0.0, -0.005, 0.0])  # all three tips (and the object) 5 mm down
    free = impedance_forces(p + sag, DEFAULT_STIFFNESS, L)
    np.testing.assert_allclose(free.sum(axis=0), 0.0, atol=1e-12)  # the squeeze alone lets it sink
    held = impedance_forces(p + sag, DEFAULT_STIFFNESS, L, centre=p.mean(axis=0), centre_stiffness=400.0)
    np.testing.assert_allclose(held.sum(axis=0), [0.0, 3 * 400.0 * 0.005, 0.0], atol=1e-12)
    np.testing.assert_allclose(held - free, np.tile([0.0, 2.0, 0.0], (3, 1)), atol=1e-12)  # K untouched
    damped = impedance_forces(p, DEFAULT_STIFFNESS, L, centre_velocity=[0.0, -0.01, 0.0], centre_damping=4.0)
    np.testing.assert_allclose(damped.sum(axis=0), [0.0, 0.12, 0.0], atol=1e-12)


def test_controller_holds_the_centre_only_when_asked(controller):
    ctx, p = _context(controller)
    F0 = controller.GetOutputPort("fingertip_forces_desired").Eval(ctx).reshape(3, 3)
    controller.GetInputPort("grasp_centre").FixValue(ctx, np.r_[1.0, p.mean(axis=0) + [0, 0.01, 0]])
    controller.ExecuteForcedEvents(ctx)
    F = controller.GetOutputPort("fingertip_forces_desired").Eval(ctx).reshape(3, 3)
    np.testing.assert_allclose(F - F0, np.tile([0.0, 4.0, 0.0], (3, 1)), atol=1e-9)


def test_applied_stiffness_is_the_command_clipped_by_the_bound(controller):
    from drake_grasp.adaptation.impedance import ImpedanceParams

    params = ImpedanceParams(max_stiffness=600.0)
    np.testing.assert_allclose(params.applied_stiffness([800.0, 100.0, -5.0]), [600.0, 100.0, 0.0])
    np.testing.assert_allclose(ImpedanceParams(max_stiffness=1200.0).applied_stiffness([800.0, 100.0, 90.0]),
                               [800.0, 100.0, 90.0])
    # The controller applies exactly that: a command beyond its bound acts as the bound.
    ell, gait = np.full(3, 0.03), np.array([-1.0, 0, 0, 0])
    bound = controller.params.max_stiffness
    over = controller.compute(HAND_Q, np.array([bound + 300.0, 40.0, 40.0]), ell, gait, 1.0)
    at = controller.compute(HAND_Q, np.array([bound, 40.0, 40.0]), ell, gait, 1.0)
    np.testing.assert_allclose(over, at)


def test_the_gait_pinch_balances_the_squeeze_between_the_two_holding_fingertips():
    # Without it the lifted tip's squeeze command stays in the mean, so the two holding
    # tips push the object with -F_index; with it they pinch (F_a + F_b = 0).
    p = np.array([[0.10, 0.03, 0.06], [0.10, 0.05, 0.15], [0.10, 0.00, 0.15]])
    L = rest_lengths(p) - 0.01
    K = np.full(3, 1000.0)
    target = p[1] + np.array([0.0, 0.02, 0.0])
    spring = np.array([0, 2000.0 * 0.02 * 0.02, 0])
    plain = impedance_forces(p, K, L, gait_finger=1, gait_target=target)
    np.testing.assert_allclose(plain[0] + plain[2], -(plain[1] - spring), atol=1e-12)
    assert np.linalg.norm(plain[0] + plain[2]) > 5.0  # ~10 mm x 1000 N/m: a net push on the object
    pinch = impedance_forces(p, K, L, gait_finger=1, gait_target=target, gait_pinch=True)
    np.testing.assert_allclose(pinch[0] + pinch[2], 0.0, atol=1e-12)
    np.testing.assert_allclose(pinch[1], spring, atol=1e-12)  # the gaiting tip: the gait spring only
    assert np.linalg.norm(pinch[0]) > 5.0  # still a squeeze
    sag = np.array([0.0, -0.005, 0.0])
    held = impedance_forces(p + sag, K, L, gait_finger=1, gait_target=target + sag, gait_pinch=True,
                            centre=p.mean(axis=0), centre_stiffness=400.0)
    np.testing.assert_allclose(held[[0, 2]].sum(axis=0), [0.0, 3 * 400.0 * 0.005, 0.0], atol=1e-9)
    np.testing.assert_allclose(held[1], spring, atol=1e-12)  # the load is on the two holding tips
    # no gait, or the pinch off: the three-fingertip law, to the bit
    from drake_grasp.adaptation.virtual_frame import virtual_frame

    frame = virtual_frame(p + sag)
    offset = p + sag - frame.origin
    d = np.linalg.norm(offset, axis=1)
    F = ((L - d)[:, None] * (offset / d[:, None])) @ (frame.R @ np.diag(K) @ frame.R.T).T
    F -= F.mean(axis=0)
    F += 400.0 * (p.mean(axis=0) - frame.origin)
    for pinch in (False, True):
        np.testing.assert_array_equal(impedance_forces(p + sag, K, L, gait_pinch=pinch, centre=p.mean(axis=0),
                                                       centre_stiffness=400.0), F)

"""The supervisor's phase machine, one pure step at a time."""

import numpy as np
import pytest

from drake_grasp.adaptation.grasp import HAND_PRESHAPE
from drake_grasp.adaptation.stability import ADAPT, GAIT, STABLE
from drake_grasp.adaptation.supervisor import PHASES, Supervisor, SupervisorConfig, SupervisorState, step
from drake_grasp.errors import UnknownNameError

CFG = SupervisorConfig(close_start=0.1, close_duration=0.5, monitor_delay=0.0)
TIPS = np.array([[0.10, 0.03, 0.06], [0.10, 0.05, 0.15], [0.10, 0.00, 0.15]]).ravel()


def _inputs(**kw):
    base = dict(hand_q=HAND_PRESHAPE.copy(), tip_force=np.zeros(3), tactile_valid=np.ones(3),
                rest_length=np.full(3, 0.05), stability=np.array([0.0, 0.0, 0.0, STABLE]),
                estimate=np.r_[400.0, 60.0, 60.0, 0.05, 0.05, 0.05], plan=np.r_[0, -1, np.zeros(6)],
                fingertips=TIPS, dt=0.01)
    base.update(kw)
    return base


def _phase(s):
    return PHASES[s.phase]


def _in_hold(cfg=CFG):
    s = step(SupervisorState(), cfg, 0.2, **_inputs())
    return step(s, cfg, 0.3, **_inputs(tip_force=np.ones(3)))


def test_position_control_to_contact_then_impedance():
    s = step(SupervisorState(), CFG, 0.05, **_inputs())
    assert _phase(s) == "approach"
    s = step(s, CFG, 0.2, **_inputs())
    assert _phase(s) == "close"
    s = step(s, CFG, 0.3, **_inputs())
    assert np.all(s.q_target[[1, 5, 14]] > HAND_PRESHAPE[[1, 5, 14]])  # closing
    q_contact = s.q_target.copy()
    q_contact[0:4] += 0.01
    s = step(s, CFG, 0.31, **_inputs(hand_q=q_contact, tip_force=np.array([0.0, 1.0, 0.0])))
    assert s.frozen.tolist() == [False, True, False]
    np.testing.assert_allclose(s.q_target[0:4], q_contact[0:4])  # the index stopped where it touched
    s = step(s, CFG, 0.32, **_inputs(tip_force=np.ones(3), rest_length=np.array([0.06, 0.04, 0.04])))
    assert _phase(s) == "hold"
    np.testing.assert_allclose(s.rest_length, [0.05, 0.03, 0.03])  # L - squeeze depth
    np.testing.assert_allclose(s.stiffness, CFG.stiffness)
    assert [e[2] for e in s.log] == ["close", "hold"]


def test_unstable_grasp_adapts_the_stiffness_at_a_bounded_rate():
    s = _in_hold()
    s = step(s, CFG, 0.4, **_inputs(stability=np.array([-50.0, 1.0, 0, ADAPT])))
    assert _phase(s) == "adapt"
    assert s.stiffness[0] == pytest.approx(CFG.stiffness[0] + CFG.stiffness_rate * 0.01)
    for k in range(200):
        s = step(s, CFG, 0.41 + 0.01 * k, **_inputs(stability=np.array([-50.0, 1.0, 0, ADAPT])))
    np.testing.assert_allclose(s.stiffness, [400, 60, 60])  # reached E[K | L, S]
    s = step(s, CFG, 3.0, **_inputs())
    assert _phase(s) == "adapt"  # one stable sample is not enough (no flicker)
    s = step(s, CFG, 3.0 + CFG.stable_time, **_inputs())
    assert _phase(s) == "hold" and s.stiffness[0] == pytest.approx(400)  # K is kept


def test_an_unstable_grasp_never_gets_softer():
    s = _in_hold()
    soft = np.r_[50.0, 10.0, 10.0, 0.05, 0.05, 0.05]
    for k in range(20):
        s = step(s, CFG, 0.4 + 0.01 * k, **_inputs(stability=np.array([-50.0, 1.0, 0, ADAPT]), estimate=soft))
    np.testing.assert_allclose(s.stiffness, CFG.stiffness)


def test_gaiting_request_plan_and_completion():
    s = _in_hold()
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    s = step(s, CFG, 0.4, **_inputs(stability=unstable))
    assert _phase(s) == "adapt" and s.request_id == 1
    np.testing.assert_allclose(s.request_target, [0.05, 0.05, 0.05])
    p_hat = TIPS.reshape(3, 3)[1] + [0, 0.01, 0]
    plan = np.r_[1, 1, p_hat, 0.01, 2.0, 100]
    s = step(s, CFG, 0.41, **_inputs(stability=unstable, plan=plan))
    assert _phase(s) == "gait" and s.gait[0] == 1
    np.testing.assert_allclose(s.gait[1:], p_hat)
    reached = TIPS.reshape(3, 3).copy()
    reached[1] = p_hat
    s = step(s, CFG, 0.6, **_inputs(stability=unstable, plan=plan, fingertips=reached.ravel()))
    assert _phase(s) == "hold" and s.gait[0] == -1 and s.log[-1][3] == "reached"


def test_force_only_mode_never_gaits_and_none_never_adapts():
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    force = SupervisorConfig(close_start=0.1, close_duration=0.5, monitor_delay=0.0, adaptation="force")
    s = step(_in_hold(force), force, 0.4, **_inputs(stability=unstable))
    assert _phase(s) == "adapt" and s.request_id == 0
    none = SupervisorConfig(close_start=0.1, close_duration=0.5, monitor_delay=0.0, adaptation="none")
    s = step(_in_hold(none), none, 0.4, **_inputs(stability=unstable))
    assert _phase(s) == "hold" and np.allclose(s.stiffness, none.stiffness)


def test_invalid_tactile_degrades_to_a_safe_hold_and_recovers():
    s = _in_hold()
    K = s.stiffness.copy()
    s = step(s, CFG, 0.4, **_inputs(tactile_valid=np.array([1.0, 0.0, 1.0]),
                                    stability=np.array([-80.0, 9.0, 1, GAIT])))
    assert _phase(s) == "safe_hold"
    s = step(s, CFG, 0.5, **_inputs(tactile_valid=np.ones(3), stability=np.array([-80.0, 9.0, 1, ADAPT])))
    assert _phase(s) == "safe_hold"  # waits recover_time before trusting the sensors again
    np.testing.assert_allclose(s.stiffness, K)
    s = step(s, CFG, 0.75, **_inputs())
    assert _phase(s) == "hold" and s.log[-1][3] == "tactile valid again"


def test_system_ports_and_config_checks():
    sup = Supervisor(CFG)
    names = [sup.get_output_port(i).get_name() for i in range(sup.num_output_ports())]
    assert names == ["hand_state_desired", "stiffness", "rest_length", "gait_target", "impedance_enabled",
                     "grasp_centre", "gait_request", "phase", "switch_log"]
    with pytest.raises(UnknownNameError, match="valid: force, gait, none"):
        SupervisorConfig(adaptation="always").validate()

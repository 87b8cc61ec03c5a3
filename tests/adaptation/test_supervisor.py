"""The supervisor's phase machine, one pure step at a time."""

import dataclasses

import numpy as np
import pytest

from drake_grasp.adaptation.grasp import HAND_PRESHAPE
from drake_grasp.adaptation.controller_config import ControllerConfig
from drake_grasp.adaptation.impedance import ImpedanceParams, impedance_forces
from drake_grasp.adaptation.stability_model import ADAPT, GAIT, STABLE
from drake_grasp.adaptation.supervisor import (PHASES, Supervisor, SupervisorConfig, SupervisorState, gait_goal,
                                               grasp_stiffness, lifted_target, step)
from drake_grasp.errors import InvalidInputError, UnknownNameError

CFG = SupervisorConfig(close_start=0.1, close_duration=0.5, monitor_delay=0.0, gait_when_stiffness=0.0)
IMP = ImpedanceParams()  # the impedance controller's bound on K (max_stiffness) and centre spring
TIPS = np.array([[0.10, 0.03, 0.06], [0.10, 0.05, 0.15], [0.10, 0.00, 0.15]]).ravel()


def _inputs(**kw):
    base = dict(hand_q=HAND_PRESHAPE.copy(), tip_force=np.zeros(3), tactile_valid=np.ones(3),
                rest_length=np.full(3, 0.05), stability=np.array([0.0, 0.0, 0.0, STABLE]),
                estimate=np.r_[400.0, 60.0, 60.0, 0.05, 0.05, 0.05], plan=np.r_[0, -1, np.zeros(6)],
                fingertips=TIPS, dt=0.01, impedance=IMP)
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
    cfg = dataclasses.replace(CFG, escalate=False)
    s = _in_hold(cfg)
    s = step(s, cfg, 0.4, **_inputs(stability=np.array([-50.0, 1.0, 0, ADAPT])))
    assert _phase(s) == "adapt"
    assert s.stiffness[0] == pytest.approx(cfg.stiffness[0] + cfg.stiffness_rate * 0.01)
    for k in range(200):
        s = step(s, cfg, 0.41 + 0.01 * k, **_inputs(stability=np.array([-50.0, 1.0, 0, ADAPT])))
    np.testing.assert_allclose(s.stiffness, [400, 60, 60])  # reached E[K | L, S]
    s = step(s, cfg, 3.0, **_inputs())
    assert _phase(s) == "adapt"  # one stable sample is not enough (no flicker)
    s = step(s, cfg, 3.0 + cfg.stable_time, **_inputs())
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
    assert _phase(s) == "gait" and s.gait[0] == -1  # first the other two squeeze harder
    s = step(s, CFG, 0.41 + CFG.gait_pregrip, **_inputs(stability=unstable, plan=plan))
    assert _phase(s) == "gait" and s.gait[0] == 1
    np.testing.assert_allclose(s.gait[1:], p_hat)
    reached = TIPS.reshape(3, 3).copy()
    reached[1] = p_hat
    s = step(s, CFG, 0.7, **_inputs(stability=unstable, plan=plan, fingertips=reached.ravel()))
    assert _phase(s) == "hold" and s.gait[0] == -1 and s.log[-1][3] == "reached"
    s = step(s, CFG, 0.8, **_inputs(stability=unstable, plan=np.r_[2, 2, p_hat, 0.01, 2.0, 100]))
    assert _phase(s) != "gait"  # no second gait within gait_refractory


def _gaiting(cfg=CFG, ll0=-80.0):
    s = _in_hold(cfg)
    unstable = np.array([ll0, 9.0, 1, GAIT])
    s = step(s, cfg, 0.4, **_inputs(stability=unstable))
    plan = np.r_[1, 1, TIPS.reshape(3, 3)[1] + [0, 0.02, 0], 0.01, 2.0, 100]
    return step(s, cfg, 0.41, **_inputs(stability=unstable, plan=plan)), plan


def test_the_other_two_fingertips_grip_harder_before_the_gaiting_one_moves():
    s0 = _in_hold()
    s, plan = _gaiting()
    p = TIPS.reshape(3, 3)
    before = np.linalg.norm(impedance_forces(p, s0.stiffness, s0.rest_length), axis=1)
    during = np.linalg.norm(impedance_forces(p, s.stiffness, s.rest_length, gait_finger=int(s.gait[0]),
                                             gait_target=s.gait[1:]), axis=1)
    assert s.gait[0] == -1  # no gait spring yet
    assert during[0] > before[0] + 0.5 and during[2] > before[2] + 0.3  # thumb and middle: + K * 3 mm
    np.testing.assert_allclose(s.rest_length[[0, 2]], s0.rest_length[[0, 2]] - CFG.gait_extra_squeeze)


def test_the_grasp_centre_follows_the_gaiting_fingertip():
    s, plan = _gaiting()
    c0 = s.centre[1:].copy()
    moved = TIPS.reshape(3, 3).copy()
    moved[1] += [0, 0.012, 0]
    s = step(s, CFG, 0.7, **_inputs(stability=np.array([-80.0, 9.0, 1, GAIT]), plan=plan, fingertips=moved.ravel()))
    assert _phase(s) == "gait"
    np.testing.assert_allclose(s.centre[1:], c0 + [0, 0.004, 0])  # a third of its displacement


def test_a_gait_aborts_when_the_likelihood_falls():
    s, plan = _gaiting(ll0=-20.0)
    fallen = np.array([-20.0 - CFG.gait_abort_drop - 1, 9.0, 1, GAIT])
    s = step(s, CFG, 0.5, **_inputs(stability=fallen, plan=plan))
    assert _phase(s) == "gait"  # a brief dip is not enough
    s = step(s, CFG, 0.5 + CFG.gait_abort_time, **_inputs(stability=fallen, plan=plan))
    assert _phase(s) == "hold" and s.log[-1][3] == "aborted: stability fell" and s.gait[0] == -1


def test_escalation_raises_k_when_the_regression_answers_the_current_k():
    s = _in_hold()
    K0 = s.stiffness.copy()
    same = np.r_[K0, 0.05, 0.05, 0.05]
    unstable = np.array([-50.0, 1.0, 0, ADAPT])
    for k in range(int(CFG.escalate_after / 0.01) + 50):
        s = step(s, CFG, 0.4 + 0.01 * k, **_inputs(stability=unstable, estimate=same))
    assert s.stiffness[0] > K0[0] + 100
    np.testing.assert_allclose(s.stiffness / s.stiffness[0], K0 / K0[0])  # the shape of K is kept
    for k in range(300):
        s = step(s, CFG, 1.4 + 0.01 * k, **_inputs(stability=unstable, estimate=same))
    assert s.stiffness[0] == pytest.approx(IMP.max_stiffness)


def test_gaiting_waits_until_force_adaptation_is_exhausted():
    cfg = dataclasses.replace(CFG, gait_when_stiffness=0.9, escalate=False)
    s = _in_hold(cfg)
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    firm = np.r_[IMP.max_stiffness, 150.0, 150.0, 0.05, 0.05, 0.05]
    s = step(s, cfg, 0.4, **_inputs(stability=unstable, estimate=firm))
    assert _phase(s) == "adapt" and s.request_id == 0  # K0 is far below the bound: adapt the force first
    k = 0
    while s.stiffness[0] < 0.9 * IMP.max_stiffness:
        k += 1
        s = step(s, cfg, 0.4 + 0.01 * k, **_inputs(stability=unstable, estimate=firm))
    s = step(s, cfg, 0.41 + 0.01 * k, **_inputs(stability=unstable, estimate=firm))
    assert s.request_id == 1  # now a gait is requested


def test_no_gait_when_two_fingertips_cannot_carry_the_load():
    s = _in_hold()
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    s = step(s, CFG, 0.4, **_inputs(stability=unstable))
    sagged = TIPS.reshape(3, 3) - [0, 0.01, 0]  # 10 mm below the centre reference: 12 N carried
    plan = np.r_[1, 1, sagged[1] + [0, 0.02, 0], 0.01, 2.0, 100]
    s = step(s, CFG, 0.41, **_inputs(stability=unstable, plan=plan, fingertips=sagged.ravel(),
                                     tip_force=np.full(3, 2.0)))  # 0.5 x (2 + 2) N = 2 N < 12 N
    assert _phase(s) == "adapt" and "gait refused" in s.log[-1][3]
    s = step(s, CFG, 0.42, **_inputs(stability=unstable, plan=plan, fingertips=sagged.ravel(),
                                     tip_force=np.full(3, 15.0)))  # 15 N > 12 N, but this plan was refused
    assert _phase(s) == "adapt"
    s = step(s, CFG, 1.0, **_inputs(stability=unstable, plan=plan, fingertips=sagged.ravel(),
                                    tip_force=np.full(3, 15.0)))
    assert s.request_id == 2  # asked again after the cooldown
    s = step(s, CFG, 1.01, **_inputs(stability=unstable, plan=np.r_[2, plan[1:]], fingertips=sagged.ravel(),
                                     tip_force=np.full(3, 15.0)))
    assert _phase(s) == "gait"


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
    assert names == ["hand_state_desired", "stiffness", "grasp_stiffness", "rest_length", "gait_target", "gait_goal",
                     "impedance_enabled", "grasp_centre", "gait_request", "phase", "switch_log"]
    with pytest.raises(UnknownNameError, match="valid: force, gait, none"):
        SupervisorConfig(adaptation="always").validate()
    grip = Supervisor(CFG, start_phase=4)  # the pipeline's: started by its sequencer's phase
    inputs = [grip.get_input_port(i).get_name() for i in range(grip.num_input_ports())]
    assert inputs == ["hand_state", "tactile", "tactile_valid", "rest_length_measured", "fingertip_positions",
                      "stability", "stiffness_adapted", "rest_length_target", "gait_plan", "pipeline_phase"]
    assert [grip.get_output_port(i).get_name() for i in range(grip.num_output_ports())] == names
    assert sup.num_input_ports() == len(inputs) - 1


def test_the_weight_experiments_escalation_reaches_the_bound_within_a_third_of_a_second():
    from drake_grasp.experiments.weight import weight_controller

    controller = weight_controller()
    cfg = dataclasses.replace(controller.supervisor, close_start=CFG.close_start, close_duration=CFG.close_duration,
                              monitor_delay=CFG.monitor_delay, gait_when_stiffness=CFG.gait_when_stiffness)
    imp = controller.impedance
    s = _in_hold(cfg)
    same = np.r_[s.stiffness, 0.05, 0.05, 0.05]  # the regression answers the current K
    unstable = np.array([-50.0, 1.0, 0, ADAPT])
    t = 0.4
    while s.stiffness[0] < imp.max_stiffness and t < 2.0:
        s = step(s, cfg, t, **_inputs(stability=unstable, estimate=np.r_[s.stiffness, 0.05, 0.05, 0.05],
                                      impedance=imp))
        t += 0.01
    assert s.stiffness[0] == pytest.approx(imp.max_stiffness) and t - 0.4 <= 0.35
    assert same[0] < s.stiffness[0]


def test_escalation_keeps_the_shape_of_k_at_the_bound():
    # Scaling on and clipping each component drove K_y, K_z to the bound as well
    # (spray: K = (1000, 1000, 1000) N/m, then stopped by the 2 s rule at ~400 g).
    s = _in_hold()
    unstable = np.array([-50.0, 1.0, 0, ADAPT])
    for k in range(1000):
        s = step(s, CFG, 0.4 + 0.01 * k, **_inputs(stability=unstable, estimate=np.r_[s.stiffness, 0.05, 0.05, 0.05]))
    K0 = np.asarray(CFG.stiffness)
    assert s.stiffness[0] == pytest.approx(IMP.max_stiffness)
    np.testing.assert_allclose(s.stiffness, K0 * IMP.max_stiffness / K0[0])


def test_a_gaiting_decision_with_force_exhausted_asks_for_a_gait_at_once():
    # Beyond 2 sigma with K at the bound, the first gaiting decision asks for a plan; brief
    # flickers of "stable" shorter than stable_time do not leave "adapt".
    beyond = np.array([-50.0, 5.0, 0, GAIT])
    within = np.array([-50.0, 1.0, 0, ADAPT])
    firm = np.r_[IMP.max_stiffness, 150.0, 150.0, 0.05, 0.05, 0.05]
    cfg = dataclasses.replace(CFG, gait_when_stiffness=0.9)
    s = _in_hold(cfg)
    t, requested, entered = 0.4, None, None
    for k in range(250):
        stab = beyond if k % 2 else within
        if 60 <= k < 65:  # 0.05 s of "stable": not a break (stable_time 0.2 s)
            stab = np.array([5.0, 1.0, 0, STABLE])
        s = step(s, cfg, t, **_inputs(stability=stab, estimate=firm))
        entered = s.phase_start if entered is None and _phase(s) == "adapt" else entered
        if requested is None and s.request_id > 0:
            requested = t
        t += 0.01
    assert _phase(s) == "adapt" and s.stiffness[0] == pytest.approx(IMP.max_stiffness)
    assert requested is not None and requested - entered < 0.5


def test_a_plan_for_the_other_fingertip_switches_the_gait():
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    for switch, finger in ((True, 2),):
        cfg = CFG
        s, plan = _gaiting(cfg)
        assert _phase(s) == "gait" and int(s.gait_plan[0]) == 1
        s = step(s, cfg, 1.0, **_inputs(stability=unstable, plan=plan))  # a new request (cooldown over)
        other = np.r_[s.request_id, 2, TIPS.reshape(3, 3)[2] + [0, -0.02, 0], 0.01, 2.0, 100]
        s = step(s, cfg, 1.01, **_inputs(stability=unstable, plan=other))
        assert _phase(s) == "gait" and int(s.gait_plan[0]) == finger, switch


def test_a_gait_commands_an_isotropic_k_and_restores_it_afterwards():
    """While one fingertip gaits the other two carry the grasp off the index-thumb axis v_x,
    so K is max(K) on every axis until the gait ends (and after a tactile dropout)."""
    s, plan = _gaiting()
    K_before = s.stiffness_before_gait.copy()
    assert np.all(np.isfinite(K_before)) and np.ptp(K_before) > 0  # K had its 6 : 1 : 1 shape
    np.testing.assert_allclose(s.stiffness, np.full(3, K_before.max()))
    # The estimator and the records see the grasp's K, not the temporary isotropic command.
    np.testing.assert_allclose(grasp_stiffness(s), K_before)
    reached = TIPS.reshape(3, 3).copy()
    reached[1] = plan[2:5]
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    s = step(s, CFG, 0.41 + CFG.gait_pregrip, **_inputs(stability=unstable, plan=plan))
    s = step(s, CFG, 0.8, **_inputs(stability=unstable, plan=plan, fingertips=reached.ravel()))
    assert _phase(s) == "hold" and s.log[-1][3] == "reached"
    np.testing.assert_allclose(s.stiffness, K_before)
    np.testing.assert_allclose(grasp_stiffness(s), K_before)
    assert not np.any(np.isfinite(s.stiffness_before_gait))
    # A dropout during the gait cancels it: K back too (safe hold freezes the pre-gait K).
    s, _ = _gaiting()
    s = step(s, CFG, 0.45, **_inputs(tactile_valid=np.array([1.0, 0.0, 1.0]), stability=unstable))
    assert _phase(s) == "safe_hold"
    np.testing.assert_allclose(s.stiffness, K_before)
    # Off: the gait keeps K's shape.
    s, _ = _gaiting(dataclasses.replace(CFG, gait_isotropic=False))
    np.testing.assert_allclose(s.stiffness, K_before)


def test_a_gait_without_stability_estimates_ends_and_restores_k():
    """No estimate (decision no_data) during a gait for gait_abort_time: the gait ends, the
    gait spring is released and K is back to its pre-gait value."""
    from drake_grasp.adaptation.stability_model import NO_DATA

    s, plan = _gaiting()
    K_before = s.stiffness_before_gait.copy()
    none = np.array([-1e9, 1e9, -1, NO_DATA])
    s = step(s, CFG, 0.5, **_inputs(stability=none, plan=plan))
    assert _phase(s) == "gait"  # one missing estimate is not enough
    s = step(s, CFG, 0.5 + CFG.gait_abort_time, **_inputs(stability=none, plan=plan))
    assert _phase(s) == "hold" and s.log[-1][3] == "aborted: no stability estimate" and s.gait[0] == -1
    np.testing.assert_allclose(s.stiffness, K_before)


def _gaiting_with(cfg, force):
    """A gait of the index started with tactile sums ``force`` (thumb, index, middle), N."""
    s = _in_hold(cfg)
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    s = step(s, cfg, 0.4, **_inputs(stability=unstable, tip_force=force))
    plan = np.r_[1, 1, TIPS.reshape(3, 3)[1] + [0, 0.02, 0], 0.01, 2.0, 100]
    s = step(s, cfg, 0.41, **_inputs(stability=unstable, plan=plan, tip_force=force))
    assert _phase(s) == "gait"
    return s, plan, unstable


def test_a_plan_asked_for_during_a_gait_never_starts_the_next_one():
    """With a short gait_refractory, a plan answering a request made during the previous gait
    is stale once that gait has ended: a new request is made instead (review finding)."""
    cfg = dataclasses.replace(CFG, gait_refractory=0.3)
    s, plan = _gaiting(cfg)
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    s = step(s, cfg, 0.41 + cfg.gait_cooldown + 0.01, **_inputs(stability=unstable, plan=plan))  # asks again
    rid = s.request_id
    assert rid == 2
    s = step(s, cfg, 0.95, **_inputs(plan=plan))  # stable: the gait ends
    assert _phase(s) == "hold"
    answer = np.r_[rid, 2, TIPS.reshape(3, 3)[2] + [0, -0.02, 0], 0.01, 2.0, 100]
    s = step(s, cfg, 0.95 + cfg.gait_refractory + 0.01, **_inputs(stability=unstable, plan=answer))
    assert _phase(s) == "adapt" and s.gaits == 1  # the stale plan started nothing...
    s = step(s, cfg, 0.92 + cfg.gait_cooldown + 0.01, **_inputs(stability=unstable, plan=answer))
    assert _phase(s) == "adapt" and s.gaits == 1 and s.request_id == rid + 1  # ...and a new request goes out


def test_a_gait_cancelled_by_a_dropout_still_counts_for_the_refractory_time():
    s, plan = _gaiting()
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    s = step(s, CFG, 0.45, **_inputs(tactile_valid=np.array([1.0, 0.0, 1.0]), stability=unstable))
    assert _phase(s) == "safe_hold" and s.gait_end == pytest.approx(0.45)


def test_k0_above_the_bound_is_refused_when_force_adaptation_runs():
    from drake_grasp.errors import InvalidInputError

    bound = ImpedanceParams(max_stiffness=600.0)
    with pytest.raises(InvalidInputError, match="exceeds max_stiffness"):
        ControllerConfig(supervisor=SupervisorConfig(stiffness=[900.0, 150.0, 150.0]), impedance=bound).validate()
    with pytest.raises(InvalidInputError, match="exceeds max_stiffness"):
        Supervisor(SupervisorConfig(stiffness=[900.0, 150.0, 150.0]), impedance=bound)
    ControllerConfig(supervisor=SupervisorConfig(stiffness=[900.0, 150.0, 150.0], adaptation="none"),
                     impedance=bound).validate()


def test_a_proactive_gait_starts_early_runs_to_its_end_and_is_the_only_one():
    cfg = dataclasses.replace(CFG, gait_proactive=0.1, gait_reactive=False, gait_when_stiffness=0.9)
    s = _in_hold(cfg)
    stable = np.array([5.0, 1.0, 0, STABLE])
    s = step(s, cfg, 0.35, **_inputs(stability=stable, tip_force=np.ones(3)))
    assert _phase(s) == "hold" and s.request_id == 1  # asked although the grasp is stable, K far from the bound
    p_hat = TIPS.reshape(3, 3)[2] + [0, -0.01, 0]
    plan = np.r_[1, 2, p_hat, -1.5, 200.0, 100]
    s = step(s, cfg, 0.36, **_inputs(stability=stable, plan=plan, tip_force=np.ones(3)))
    assert _phase(s) == "gait" and s.log[-1][3] == "gait middle (proactive)" and s.proactive == 1
    t = 0.37
    while t < 0.36 + cfg.gait_pregrip + 0.3:  # "stable" and a fallen score do not end it
        s = step(s, cfg, t, **_inputs(stability=np.array([-500.0, 9.0, 0, STABLE]), plan=plan,
                                      tip_force=np.ones(3)))
        t += 0.01
    assert _phase(s) == "gait" and s.gait[0] == 2
    reached = TIPS.reshape(3, 3).copy()
    reached[2] = p_hat
    s = step(s, cfg, t, **_inputs(stability=stable, plan=plan, fingertips=reached.ravel()))
    assert _phase(s) == "hold" and s.log[-1][3] == "reached" and s.proactive == 2
    # later gaiting decisions adapt the force (gait_reactive=False): no request, no gait
    beyond = np.array([-80.0, 9.0, 1, GAIT])
    firm = np.r_[IMP.max_stiffness, 150.0, 150.0, 0.05, 0.05, 0.05]
    k0 = s.stiffness.copy()
    for k in range(300):
        t += 0.01
        s = step(s, cfg, t, **_inputs(stability=beyond, estimate=firm, plan=np.r_[2, 1, p_hat, -2.0, 1.0, 1]))
    assert _phase(s) == "adapt" and s.request_id == 1 and s.gaits == 1
    assert s.stiffness[0] > k0[0]


def test_the_proactive_window_closes_without_an_improving_plan_or_an_answer():
    cfg = dataclasses.replace(CFG, gait_proactive=0.3, gait_proactive_window=0.2)  # from t = 0.3 to 0.5
    s = _in_hold(cfg)
    stable = np.array([5.0, 1.0, 0, STABLE])
    s = step(s, cfg, 0.35, **_inputs(stability=stable))
    s = step(s, cfg, 0.36, **_inputs(stability=stable, plan=np.r_[1, -1, np.zeros(6)]))
    assert s.proactive == 2 and s.log[-1][3] == "no proactive gait: no plan improves" and _phase(s) == "hold"
    s = _in_hold(cfg)
    for k in range(30):  # never answered
        s = step(s, cfg, 0.35 + 0.01 * k, **_inputs(stability=stable))
    assert s.proactive == 2 and s.log[-1][3] == "no proactive gait: window over" and s.gaits == 0
    with pytest.raises(InvalidInputError, match="gait_proactive"):
        SupervisorConfig(gait_proactive=-1.0).validate()
    with pytest.raises(InvalidInputError, match="gait_proactive"):
        SupervisorConfig(gait_proactive_window=0.0).validate()
    with pytest.raises(InvalidInputError, match="gait_reactive"):
        SupervisorConfig(gait_reactive="false").validate()


def _proactive_gait(cfg, plan_finger=2):
    s = _in_hold(cfg)
    stable = np.array([5.0, 1.0, 0, STABLE])
    s = step(s, cfg, 0.35, **_inputs(stability=stable, tip_force=np.ones(3)))
    p_hat = TIPS.reshape(3, 3)[plan_finger] + [0, -0.01, 0]
    plan = np.r_[s.request_id, plan_finger, p_hat, -1.5, 200.0, 100]
    s = step(s, cfg, 0.36, **_inputs(stability=stable, plan=plan, tip_force=np.ones(3)))
    assert _phase(s) == "gait" and s.proactive == 1
    return s, plan


def test_a_proactive_gait_is_not_redirected_asks_nothing_and_a_dropout_ends_it_for_good():
    cfg = dataclasses.replace(CFG, gait_proactive=0.1)  # reactive gaits on
    s, plan = _proactive_gait(cfg)
    beyond = np.array([-80.0, 9.0, 1, GAIT])
    moved = np.r_[plan[0], 2, plan[2:5] + [0, -0.02, 0], -3.0, 1.0, 1]  # an answer to its id with a new p̂
    for k in range(60):
        s = step(s, cfg, 0.37 + 0.01 * k, **_inputs(stability=beyond, plan=moved, tip_force=np.ones(3)))
    assert _phase(s) == "gait" and s.request_id == 1  # no request from the gaiting decisions
    np.testing.assert_allclose(s.gait_plan[1:], plan[2:5])  # still the first p̂
    s = step(s, cfg, 1.0, **_inputs(tactile_valid=np.array([1.0, 0.0, 1.0])))
    assert _phase(s) == "safe_hold" and s.proactive == 2
    for k in range(40):
        s = step(s, cfg, 1.01 + 0.01 * k, **_inputs(stability=np.array([5.0, 1.0, 0, STABLE]), tip_force=np.ones(3)))
    assert s.gaits == 1 and s.request_id == 1  # not retried


def test_a_refused_proactive_plan_is_asked_again_after_the_cooldown():
    cfg = dataclasses.replace(CFG, gait_proactive=0.1, gait_proactive_window=2.0)
    s = _in_hold(cfg)
    assert s.centre[0] > 0.5  # the grasp centre was taken at contact: the load check is on
    sagged = (TIPS.reshape(3, 3) + [0, -0.02, 0]).ravel()  # the centroid 2 cm under the centre: ~24 N of load
    stable = np.array([5.0, 1.0, 0, STABLE])
    s = step(s, cfg, 0.35, **_inputs(stability=stable, tip_force=np.ones(3), fingertips=sagged))
    plan = np.r_[1, 1, TIPS.reshape(3, 3)[1], -1.5, 200.0, 100]
    s = step(s, cfg, 0.36, **_inputs(stability=stable, tip_force=np.ones(3), fingertips=sagged, plan=plan))
    assert _phase(s) == "hold" and "refused" in s.log[-1][3] and s.refused_id == 1
    t = 0.37
    while t < 0.35 + cfg.gait_cooldown - 0.005:  # the cooldown counts from the request (as for reactive gaits)
        s = step(s, cfg, t, **_inputs(stability=stable, tip_force=np.ones(3), fingertips=sagged, plan=plan))
        t += 0.01
    assert s.request_id == 1
    s = step(s, cfg, 0.35 + cfg.gait_cooldown + 0.02, **_inputs(stability=stable, tip_force=np.ones(3),
                                                                 fingertips=sagged, plan=plan))
    assert s.request_id == 2 and s.proactive_request == 2  # asked again


def test_the_lifted_path_leaves_the_old_contact_peaks_off_the_line_and_meets_p_hat_from_outside():
    origin = np.zeros(3)
    tip0, p_hat = np.array([0.04, 0.0, 0.0]), np.array([0.0, 0.04, 0.0])  # a quarter turn on a 4 cm circle
    np.testing.assert_allclose(lifted_target(tip0, p_hat, origin, 0.008, 0.0), tip0)
    np.testing.assert_allclose(lifted_target(tip0, p_hat, origin, 0.008, -1.0), tip0)  # clipped
    np.testing.assert_allclose(lifted_target(tip0, p_hat, origin, 0.008, 1.0), p_hat)
    np.testing.assert_allclose(lifted_target(tip0, p_hat, origin, 0.008, 3.0), p_hat)
    mid = lifted_target(tip0, p_hat, origin, 0.008, 0.5)
    np.testing.assert_allclose(mid, 0.048 * np.array([1.0, 1.0, 0.0]) / np.sqrt(2))  # on the bisector, 8 mm out
    path = np.array([lifted_target(tip0, p_hat, origin, 0.008, u) for u in np.linspace(0, 1, 41)])
    radius = np.linalg.norm(path, axis=1)
    assert np.all(radius[1:-1] > 0.04) and np.all(np.isfinite(path))  # never inside the 4 cm circle
    sigma = np.array([u ** 3 * (10 - 15 * u + 6 * u * u) for u in np.linspace(0, 1, 41)])
    np.testing.assert_allclose(radius, 0.04 + 0.008 * np.sin(np.pi * sigma), atol=1e-12)
    # the same spot: straight out and back; degenerate inputs: the straight line, no NaN
    np.testing.assert_allclose(lifted_target(tip0, tip0, origin, 0.008, 0.5), tip0 + [0.008, 0, 0])
    np.testing.assert_allclose(lifted_target(origin, p_hat, origin, 0.008, 0.5), p_hat / 2)
    # (nearly) opposite directions: the straight line for the whole path, no flip across the object
    opposite = np.array([-0.04, 0.002, 0.0])
    path = np.array([lifted_target(tip0, opposite, origin, 0.008, u) for u in np.linspace(0, 1, 201)])
    assert np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) < 0.0015  # 8 cm in 200 steps, smooth
    np.testing.assert_allclose(path[100], (tip0 + opposite) / 2)
    np.testing.assert_allclose(lifted_target([np.nan, 0, 0], p_hat, origin, 0.008, 0.5), p_hat)  # no NaN out


def test_a_lifted_gait_follows_the_path_and_ends_where_the_tip_touches_past_the_peak():
    cfg = dataclasses.replace(CFG, gait_lift=0.008, gait_transit=0.6)
    s, plan = _gaiting(cfg)  # index toward p-hat 2 cm along y, plan at t = 0.41
    engage = 0.41 + cfg.gait_pregrip
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    p = TIPS.reshape(3, 3)
    origin = p.mean(axis=0)
    for t, force in ((engage, 1.0), (engage + 0.15, 1.0), (engage + 0.3, 0.0)):
        touch = np.ones(3)
        touch[1] = force  # the index still feels its old contact early on: that does not end the gait
        s = step(s, cfg, t, **_inputs(stability=unstable, plan=plan, tip_force=touch))
        assert _phase(s) == "gait" and s.gait[0] == 1
        np.testing.assert_allclose(s.gait[1:], lifted_target(p[1], plan[2:5], origin, 0.008, (t - engage) / 0.6),
                                   atol=1e-12)
    assert np.linalg.norm(s.gait[1:] - (p[1] + plan[2:5]) / 2) > 0.0079  # 8 mm off the straight line at the peak
    np.testing.assert_allclose(gait_goal(s), np.r_[1, plan[2:5]])  # the statistics' goal stays p-hat
    touch = np.ones(3)
    s = step(s, cfg, engage + 0.4, **_inputs(stability=unstable, plan=plan, tip_force=touch))
    assert _phase(s) == "hold" and s.log[-1][3] == "placed" and s.gait[0] == -1 and gait_goal(s)[0] == -1
    # without the lift the same touch does not end the gait: it pulls on toward p-hat
    s, plan = _gaiting()
    for t in (engage, engage + 0.4):
        s = step(s, CFG, t, **_inputs(stability=unstable, plan=plan, tip_force=np.ones(3)))
    assert _phase(s) == "gait"
    np.testing.assert_allclose(s.gait[1:], plan[2:5])
    for bad in (dict(gait_lift=-0.001), dict(gait_lift=np.inf), dict(gait_transit=0.0), dict(gait_transit=np.nan)):
        with pytest.raises(InvalidInputError, match="gait_lift"):
            dataclasses.replace(CFG, **bad).validate()


def test_a_lifted_gait_whose_tip_never_lets_go_is_not_placed():
    cfg = dataclasses.replace(CFG, gait_lift=0.008, gait_transit=0.6)
    s, plan = _gaiting(cfg)
    engage = 0.41 + cfg.gait_pregrip
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    for t in np.arange(engage, engage + 0.8, 0.05):  # pressed the whole way (e.g. no gait pinch)
        s = step(s, cfg, t, **_inputs(stability=unstable, plan=plan, tip_force=np.ones(3)))
        assert _phase(s) == "gait"
    np.testing.assert_allclose(s.gait[1:], plan[2:5])  # the path is over: the spring pulls at p-hat


def test_a_redirected_lifted_gait_starts_a_new_path_from_its_anchor():
    cfg = dataclasses.replace(CFG, gait_lift=0.008, gait_transit=0.6)
    s, plan = _gaiting(cfg)
    engage = 0.41 + cfg.gait_pregrip
    unstable = np.array([-80.0, 9.0, 1, GAIT])
    lifted = np.r_[1.0, 0.0, 1.0]  # the index has let go
    s = step(s, cfg, engage + 0.45, **_inputs(stability=unstable, plan=plan, tip_force=lifted))
    anchor = s.gait[1:].copy()
    s = step(s, cfg, engage + 0.46, **_inputs(stability=np.array([-80.0, 9.0, 1, GAIT]), plan=plan, tip_force=lifted))
    s = step(s, cfg, engage + 0.5, **_inputs(stability=unstable, plan=plan, tip_force=lifted))
    new_target = TIPS.reshape(3, 3)[1] + [0, 0.02, 0.01]
    redirect = np.r_[s.request_id, 1, new_target, 0.01, 2.0, 100]
    before = s.gait[1:].copy()
    s = step(s, cfg, engage + 0.55, **_inputs(stability=unstable, plan=redirect, tip_force=lifted))
    assert _phase(s) == "gait" and np.allclose(s.gait_plan[1:], new_target)
    # the new path starts where the anchor was (no jump to the new p-hat) and the old tip is not "placed"
    assert np.linalg.norm(s.gait[1:] - before) < 1e-9 and np.linalg.norm(anchor) > 0
    s = step(s, cfg, engage + 0.55 + 0.35, **_inputs(stability=unstable, plan=redirect, tip_force=np.ones(3)))
    assert _phase(s) == "hold" and s.log[-1][3] == "placed"


def test_a_lifted_gait_without_pre_grip_starts_at_the_tip():
    cfg = dataclasses.replace(CFG, gait_lift=0.008, gait_pregrip=0.0)
    s, plan = _gaiting(cfg)
    assert _phase(s) == "gait" and s.gait[0] == 1
    np.testing.assert_allclose(s.gait[1:], TIPS.reshape(3, 3)[1])  # not a pull straight at p-hat

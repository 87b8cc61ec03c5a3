"""EncloseKnotPlanner on fixed inputs, the whole-hand plan and the Drake inter-finger check."""

import numpy as np
import pytest

from drake_grasp.enclose import allegro_finger
from drake_grasp.enclose.collision import FingerCollisionChecker
from drake_grasp.enclose.hand_plan import FINGER_SLICES, PRESHAPE_TYPES, make_preshape, path_constraint_error, \
    plan_enclose
from drake_grasp.errors import InvalidInputError, UnknownNameError

INDEX = allegro_finger("index")
Q0 = np.array([0.0, 0.6, 0.5, 0.4] * 3 + [0.42, 1.07, 0.71, 1.56])
CONTACT = INDEX.point(np.array([0.0, 0.85, 0.7, 0.6]))


@pytest.fixture(scope="module")
def checker():
    return FingerCollisionChecker()


def _planner(**kw):
    from drake_grasp.enclose.system import EncloseKnotPlanner

    return EncloseKnotPlanner(**kw)


def _initialized(system, kind, contact, q0):
    from pydrake.systems.analysis import Simulator

    ctx = system.CreateDefaultContext()
    system.GetInputPort("preshape").FixValue(ctx, kind)
    system.GetInputPort("master_contact").FixValue(ctx, np.asarray(contact, float))
    system.GetInputPort("hand_state").FixValue(ctx, np.concatenate([q0, np.zeros(16)]))
    sim = Simulator(system, ctx)
    sim.Initialize()
    return sim, ctx


def test_planner_ports_in_declared_order():
    s = _planner()
    assert [s.get_input_port(i).get_name() for i in range(s.num_input_ports())] == \
        ["preshape", "master_contact", "hand_state"]
    assert [s.get_output_port(i).get_name() for i in range(s.num_output_ports())] == \
        ["hand_trajectory", "hand_state_desired", "plan_status"]


def test_planner_output_reaches_contact_at_rest():
    s = _planner(duration=0.4)
    sim, ctx = _initialized(s, "cylindrical", CONTACT, Q0)
    status = s.GetOutputPort("plan_status").Eval(ctx)
    assert status.ok, status.message
    traj = s.GetOutputPort("hand_trajectory").Eval(ctx)
    assert traj.rows() == 16 and traj.end_time() == pytest.approx(0.4)
    x0 = s.GetOutputPort("hand_state_desired").Eval(ctx)
    np.testing.assert_allclose(x0[:16], Q0, atol=1e-12)
    sim.AdvanceTo(0.45)
    x = s.GetOutputPort("hand_state_desired").Eval(ctx)
    np.testing.assert_allclose(INDEX.point(x[:4]), CONTACT, atol=1e-6)
    assert np.all(x[16:] == 0)  # at rest after the end
    assert np.all(x[12:16] == Q0[12:16])  # the thumb takes no part in a cylindrical grasp


def test_planner_replans_only_when_inputs_change():
    s = _planner(duration=0.3)
    sim, ctx = _initialized(s, "hook", CONTACT, Q0)
    sim.AdvanceTo(0.05)
    assert s.GetOutputPort("plan_status").Eval(ctx).start_time == 0.0
    s.GetInputPort("master_contact").FixValue(ctx, CONTACT + [0.0, 0.0, 0.003])
    sim.AdvanceTo(0.1)
    status = s.GetOutputPort("plan_status").Eval(ctx)
    assert status.ok and 0.05 <= status.start_time <= 0.1


def test_enable_port_holds_the_initial_configuration_then_plans_once():
    from pydrake.systems.analysis import Simulator

    q_hold = Q0 + 0.05
    s = _planner(duration=0.3, enable_port=True, initial_q=q_hold, plan_once=True, check_collisions=False)
    assert s.get_input_port(s.num_input_ports() - 1).get_name() == "enabled"
    ctx = s.CreateDefaultContext()
    s.GetInputPort("preshape").FixValue(ctx, "hook")
    s.GetInputPort("master_contact").FixValue(ctx, CONTACT)
    s.GetInputPort("hand_state").FixValue(ctx, np.concatenate([Q0, np.zeros(16)]))
    s.GetInputPort("enabled").FixValue(ctx, [0.0])
    sim = Simulator(s, ctx)
    sim.AdvanceTo(0.05)
    np.testing.assert_array_equal(s.GetOutputPort("hand_state_desired").Eval(ctx)[:16], q_hold)
    assert s.GetOutputPort("plan_status").Eval(ctx).plan is None
    s.GetInputPort("enabled").FixValue(ctx, [1.0])
    sim.AdvanceTo(0.1)
    status = s.GetOutputPort("plan_status").Eval(ctx)
    assert status.ok and 0.05 <= status.start_time <= 0.1
    s.GetInputPort("master_contact").FixValue(ctx, CONTACT + [0.0, 0.0, 0.003])  # plan_once: not replanned
    s.GetInputPort("enabled").FixValue(ctx, [0.0])
    sim.AdvanceTo(0.2)
    assert s.GetOutputPort("plan_status").Eval(ctx).start_time == status.start_time


def test_held_and_timed_fingers_replace_the_planned_rows():
    thumb = Q0[12:16] + [0.1, 0.0, 0.1, -0.1]
    s = _planner(duration=0.3, check_collisions=False, held_fingers=("ring",), timed_fingers={"thumb": thumb})
    _, _, status, traj = s.plan("cylindrical", CONTACT, Q0, t0=1.0)
    assert status.ok, status.message
    q_end = traj.value(1.3).ravel()
    np.testing.assert_allclose(INDEX.point(q_end[:4]), CONTACT, atol=1e-6)
    np.testing.assert_array_equal(q_end[8:12], Q0[8:12])
    np.testing.assert_allclose(q_end[12:16], thumb, atol=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"held_fingers": ("index",)}, "master"),
    ({"held_fingers": ("ring",), "timed_fingers": {"ring": Q0[8:12]}}, "both held and timed"),
    ({"timed_fingers": {"thumb": [0.0, 0.1]}}, "4 finite"),
    ({"initial_q": np.zeros(3)}, "initial_q"),
    ({"fallbacks": ("fist",)}, "fist"),
])
def test_planner_options_are_checked(kwargs, message):
    with pytest.raises(InvalidInputError, match=message):
        _planner(**kwargs)


def test_planner_holds_on_unreachable_contact_and_rejects_nan():
    s = _planner()
    sim, ctx = _initialized(s, "cylindrical", [0.0, 0.0, 1.0], Q0)
    status = s.GetOutputPort("plan_status").Eval(ctx)
    assert status.status == "unreachable" and "reachable" in status.message
    x = s.GetOutputPort("hand_state_desired").Eval(ctx)
    np.testing.assert_allclose(x[:16], Q0)
    assert np.isfinite(x).all()
    with pytest.raises(InvalidInputError, match="master_contact"):
        _initialized(_planner(), "cylindrical", [np.nan, 0.0, 0.1], Q0)
    with pytest.raises(InvalidInputError, match="preshape"):
        _initialized(_planner(), "fist", CONTACT, Q0)


def test_preshape_codes_and_names():
    assert make_preshape(3, Q0).name == "hook"
    with pytest.raises(UnknownNameError, match="cylindrical"):
        make_preshape("power", Q0)
    with pytest.raises(InvalidInputError):
        make_preshape(7, Q0)


@pytest.mark.parametrize("kind", ["cylindrical", "hook", "fingertip"])
def test_slave_constraints_hold_along_the_planned_path(kind):
    plan = plan_enclose(kind, Q0, CONTACT, samples=60)
    assert plan.converged, plan.message
    assert plan.constraint_error < 1e-6
    again = path_constraint_error(make_preshape(kind, Q0), plan.trajectory.positions)
    assert again == pytest.approx(plan.constraint_error)
    # the baselines end where the knots end, but do not keep the coupling on the way
    lin = plan_enclose(kind, Q0, CONTACT, profile="linear", samples=60)
    np.testing.assert_allclose(lin.final, plan.final, atol=1e-12)


@pytest.mark.parametrize("kind", ["fingertip", "cylindrical"])
def test_planned_grasp_has_no_inter_finger_collision(kind, checker):
    plan = plan_enclose(kind, Q0, CONTACT, samples=40)
    assert plan.converged, plan.message
    clear = checker.path_clearance(plan.trajectory.positions)
    assert not clear.collides(), clear


def test_collision_checker_finds_crossed_fingers(checker):
    q = Q0.copy()
    q[FINGER_SLICES["index"]] = [-0.47, 0.3, 0.3, 0.3]
    q[FINGER_SLICES["middle"]] = [0.47, 0.3, 0.3, 0.3]
    clear = checker.clearance(q)
    assert clear.collides() and set(clear.pair) <= {f"link_{k}" for k in range(8)}


def test_planner_rejects_colliding_plan_with_status():
    q = Q0.copy()
    q[FINGER_SLICES["middle"]] = [0.47, 0.6, 0.5, 0.4]  # middle leaning onto the index
    s = _planner(collision_margin=0.05)
    _, ctx = _initialized(s, "cylindrical", CONTACT, q)
    status = s.GetOutputPort("plan_status").Eval(ctx)
    assert status.status == "collision" and "mm close" in status.message


@pytest.mark.parametrize("kind", PRESHAPE_TYPES)
def test_every_preshape_plans_or_says_why(kind):
    plan = plan_enclose(kind, Q0, CONTACT, samples=10)
    assert plan.converged or plan.message
    assert np.isfinite(plan.trajectory.positions).all()


# a cylindrical plan whose middle finger runs into the index near the end of the path
Q_CROSSING = np.array([-0.186, 0.792, 0.69, 0.249, 0.254, 0.355, 0.348, 0.509] + [0.0, 0.6, 0.5, 0.4]
                      + [0.42, 1.07, 0.71, 1.56])
CONTACT_CROSSING = np.array([0.09384, 0.02977, 0.08249])


def test_avoidance_steers_the_slave_clear_instead_of_rejecting(checker):
    from drake_grasp.enclose.collision import plan_avoiding_collisions

    raw = plan_enclose("cylindrical", Q_CROSSING, CONTACT_CROSSING, samples=40)
    assert raw.converged and checker.path_clearance(raw.trajectory.positions[::2]).collides()
    plan, clear, note = plan_avoiding_collisions("cylindrical", Q_CROSSING, CONTACT_CROSSING, checker,
                                                 samples=40, stride=2)
    assert plan.converged and not clear.collides(), clear
    assert not checker.path_clearance(plan.trajectory.positions).collides()  # every sample, not the stride
    assert "middle" in note and 0 < np.linalg.norm(plan.slave_offsets[0]) <= 0.012 + 1e-12
    # the master's path, and so its contact and arrival, are untouched; the start is the measured one
    np.testing.assert_allclose(plan.trajectory.positions[:, :4], raw.trajectory.positions[:, :4], atol=1e-12)
    np.testing.assert_allclose(plan.trajectory.positions[0], Q_CROSSING, atol=1e-12)
    assert plan.constraint_error < 1e-6  # the coupling holds up to the blended offset


def test_planner_reports_the_avoidance_in_its_status():
    s = _planner(samples=40)
    _, ctx = _initialized(s, "cylindrical", CONTACT_CROSSING, Q_CROSSING)
    status = s.GetOutputPort("plan_status").Eval(ctx)
    assert status.ok and "middle offset" in status.message and status.clearance > 0

"""The station builds, holds its commands, carries the object's weight, and refuses bad input."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_grasp.errors import InvalidInputError, UnknownNameError
from drake_grasp.station import Scenario, load_scenario, make_station
from drake_grasp.station.scenario import apply_overrides

Q_ARM = np.array([0.0, 0.4, 0.0, -1.4, 0.0, 1.0, 0.0])
Q_HAND = np.array([0, 0.2, 0.2, 0.2] * 3 + [0.8, 0.3, 0.2, 0.2])


@pytest.fixture(scope="module")
def station():
    return make_station(scenario=Scenario())


def _context(station, arm=Q_ARM, hand=Q_HAND, hand_cmd=None, arm_cmd=None):
    d = station.diagram
    ctx = d.CreateDefaultContext()
    station.set_initial_state(ctx, iiwa_q=arm, hand_q=hand)
    d.GetInputPort("iiwa_state_desired").FixValue(ctx, np.r_[arm if arm_cmd is None else arm_cmd, np.zeros(7)])
    d.GetInputPort("hand_state_desired").FixValue(ctx, np.r_[hand if hand_cmd is None else hand_cmd, np.zeros(16)])
    d.GetInputPort("hand_torque_ff").FixValue(ctx, np.zeros(16))
    return ctx


def test_ports(station):
    d = station.diagram
    sizes = {"iiwa_state_desired": 14, "hand_state_desired": 32, "hand_torque_ff": 16}
    for name, n in sizes.items():
        assert d.GetInputPort(name).size() == n
    assert d.GetOutputPort("iiwa_state_measured").size() == 14
    assert d.GetOutputPort("hand_state_measured").size() == 32
    assert d.GetOutputPort("object_state").size() == 13
    for name in ("plant_state", "body_poses", "contact_results", "query_object"):
        d.GetOutputPort(name)


def test_gravity_compensated_arm_holds_still(station):
    ctx = _context(station)
    Simulator(station.diagram, ctx).AdvanceTo(0.5)
    q = station.diagram.GetOutputPort("iiwa_state_measured").Eval(ctx)
    np.testing.assert_allclose(q[:7], Q_ARM, atol=1e-4)
    np.testing.assert_allclose(q[7:], 0, atol=1e-3)


def test_pd_tracks_commands(station):
    arm_goal = Q_ARM + 0.1
    hand_goal = Q_HAND + 0.15
    ctx = _context(station, hand_cmd=hand_goal, arm_cmd=arm_goal)
    Simulator(station.diagram, ctx).AdvanceTo(1.0)
    arm = station.diagram.GetOutputPort("iiwa_state_measured").Eval(ctx)[:7]
    hand = station.diagram.GetOutputPort("hand_state_measured").Eval(ctx)[:16]
    np.testing.assert_allclose(arm, arm_goal, atol=2e-3)
    np.testing.assert_allclose(hand, hand_goal, atol=2e-2)


def test_hand_command_is_clamped_to_joint_limits(station):
    bad = Q_HAND.copy()
    bad[12] = 0.0  # thumb joint 12 lower limit is 0.263
    ctx = _context(station, hand_cmd=bad)
    Simulator(station.diagram, ctx).AdvanceTo(0.5)
    hand = station.diagram.GetOutputPort("hand_state_measured").Eval(ctx)[:16]
    assert hand[12] == pytest.approx(0.263, abs=0.01)


def _table_normal_force(station, ctx):
    cr = station.diagram.GetOutputPort("contact_results").Eval(ctx)
    plant = station.plant
    total = 0.0
    for i in range(cr.num_point_pair_contacts()):
        info = cr.point_pair_contact_info(i)
        names = {plant.get_body(info.bodyA_index()).name(), plant.get_body(info.bodyB_index()).name()}
        if names == {"table_top", station.object_body.name()}:
            total += abs(info.contact_force()[2])
    return total


def _mean_table_force(station, sim, ctx, until):
    forces, speeds = [], []
    t0 = ctx.get_time()
    for t in np.linspace(t0 + 0.002, until, 50):
        sim.AdvanceTo(t)
        forces.append(_table_normal_force(station, ctx))
        speeds.append(np.linalg.norm(station.diagram.GetOutputPort("object_state").Eval(ctx)[10:]))
    return np.mean(forces), max(speeds)


def test_object_mass_changes_during_simulation(station):
    ctx = _context(station)
    sim = Simulator(station.diagram, ctx)
    sim.AdvanceTo(0.3)
    m0 = station.object_mass(ctx)
    assert m0 == pytest.approx(station.grasp_object.mass)
    force, speed = _mean_table_force(station, sim, ctx, 0.5)
    assert force == pytest.approx(m0 * 9.81, rel=0.01)
    assert speed < 1e-3  # resting without chatter (m/s)
    station.set_object_mass(ctx, 3 * m0)
    sim.AdvanceTo(0.8)
    assert station.object_mass(ctx) == pytest.approx(3 * m0)
    force, speed = _mean_table_force(station, sim, ctx, 1.0)
    assert force == pytest.approx(3 * m0 * 9.81, rel=0.01)
    assert speed < 1e-3
    with pytest.raises(InvalidInputError, match="mass"):
        station.set_object_mass(ctx, float("nan"))


@pytest.mark.parametrize("port, size", [("hand_torque_ff", 16), ("hand_state_desired", 32), ("iiwa_state_desired", 14)])
def test_nan_command_raises_clear_error(station, port, size):
    ctx = _context(station)
    value = station.diagram.GetInputPort(port).Eval(ctx).copy()
    value[size // 4] = np.nan
    station.diagram.GetInputPort(port).FixValue(ctx, value)
    with pytest.raises(RuntimeError, match="contains NaN"):
        Simulator(station.diagram, ctx).AdvanceTo(0.01)


def test_hydroelastic_station_builds_and_steps():
    scenario = apply_overrides(Scenario(), {"plant.contact_model": "hydroelastic"})
    station = make_station(scenario=scenario)
    ctx = _context(station)
    Simulator(station.diagram, ctx).AdvanceTo(0.05)
    assert np.all(np.isfinite(station.diagram.GetOutputPort("plant_state").Eval(ctx)))


def test_user_mesh_station(tmp_path):
    import trimesh

    path = tmp_path / "block.obj"
    trimesh.creation.box([0.05, 0.05, 0.1]).export(path)
    scenario = apply_overrides(Scenario(), {"object.mesh": str(path), "object.mass": 0.2})
    station = make_station(scenario=scenario)
    assert station.grasp_object.mass == pytest.approx(0.2)


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"plant.time_step": -1.0}, "time_step"),
        ({"plant.contact_model": "magic"}, "contact model"),
        ({"plant.friction": float("nan")}, "friction"),
        ({"object.position": [0.5, 0.0]}, "position"),
        ({"object.mesh": "x.obj"}, "mass"),
        ({"models": "nope"}, "model set"),
        ({"gains.arm_kp": [1.0]}, "arm_kp"),
    ],
)
def test_bad_scenarios(overrides, match):
    with pytest.raises(InvalidInputError, match=match):
        apply_overrides(Scenario(), overrides).validate()


def test_scenario_yaml(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("plant: {friction: 0.6}\nobject: {name: jug, position: [0.6, 0.1, 0.0]}\n")
    s = load_scenario(path)
    assert s.plant.friction == 0.6 and s.object.name == "jug" and s.plant.time_step == 0.001
    path.write_text("plant: {frictoin: 0.6}\n")
    with pytest.raises(InvalidInputError, match="schema"):
        load_scenario(path)
    with pytest.raises(InvalidInputError, match="does not exist"):
        load_scenario(tmp_path / "missing.yaml")


def test_unknown_object_lists_valid_names():
    scenario = apply_overrides(Scenario(), {"object.name": "teapot"})
    with pytest.raises(UnknownNameError, match="bottle1.*spray"):
        make_station(scenario=scenario)


def test_nan_initial_state_is_refused(station):
    ctx = station.diagram.CreateDefaultContext()
    bad = Q_ARM.copy()
    bad[2] = np.nan
    with pytest.raises(InvalidInputError, match="finite"):
        station.set_initial_state(ctx, iiwa_q=bad, hand_q=Q_HAND)


def test_gravity_compensation_refuses_a_diverged_state(station):
    from drake_grasp.errors import TaskFailedError

    gravity = station.diagram.GetSubsystemByName("gravity_compensation")
    ctx = gravity.CreateDefaultContext()
    x = np.zeros(gravity.get_input_port().size())
    x[0] = np.nan
    gravity.get_input_port().FixValue(ctx, x)
    with pytest.raises(TaskFailedError, match="diverged"):
        Simulator(gravity, ctx).Initialize()


def test_gravity_compensation_matches_the_plant(station):
    ctx = _context(station)
    sim = Simulator(station.diagram, ctx)
    sim.Initialize()
    gravity = station.diagram.GetSubsystemByName("gravity_compensation")
    tau = gravity.get_output_port().Eval(gravity.GetMyContextFromRoot(ctx))
    expected = -station.plant.CalcGravityGeneralizedForces(station.plant_context(ctx))
    np.testing.assert_allclose(tau, expected, atol=1e-9)

"""The enclose experiment in the station: one short run per profile (cylindrical grasp
of the cylinder, T = 0.4 s): the master touches first, nothing pushed the object before,
and the minimum-momentum arrival is below half of linear's."""

import numpy as np
import pytest


@pytest.fixture(scope="module")
def runs(kinematics):
    from drake_grasp.enclose.hand_plan import PROFILES
    from drake_grasp.station import load_scenario, make_station
    from drake_grasp.experiments.enclose import enclose_setup, run_enclose

    scenario = load_scenario(overrides={"object.name": "cylinder"})
    setup = enclose_setup(make_station(scenario=scenario), kinematics, "cylindrical")
    trials = {p: run_enclose(scenario, preshape="cylindrical", profile=p, duration=0.4, kin=kinematics, setup=setup)
              for p in PROFILES}
    return setup, trials


def test_every_profile_touches_with_a_converged_plan(runs):
    _, trials = runs
    for profile, trial in trials.items():
        assert trial.plan_status == "converged", profile
        assert trial.touched, profile
        assert np.isfinite([trial.momentum, trial.impulse, trial.tracking_error_max]).all()
        assert trial.tracking_error_max < 0.05  # rad: velocity feedforward keeps the PD close
        assert trial.slave_constraint_error < 1e-6 or profile != "min_momentum"


def test_the_master_touches_first_and_the_object_was_not_pushed(runs):
    from drake_grasp.experiments.enclose import SQUEEZE

    setup, trials = runs
    assert setup.remaining <= 3 * SQUEEZE + 1e-9  # aimed at where its path meets the surface
    for profile, trial in trials.items():
        assert trial.first_touch_bodies == ("link_3",), (profile, trial.first_touch_bodies)
        assert trial.first_touch_time == trial.t_contact
        assert trial.object_displacement < 5e-4, profile  # m
        assert trial.master_remaining_path < 0.005, profile  # m of planned path left at the touch


def test_min_momentum_arrives_with_less_than_half_of_linear(runs):
    _, trials = runs
    mm, lin = trials["min_momentum"], trials["linear"]
    assert mm.momentum < 0.5 * lin.momentum
    assert mm.impulse < lin.impulse


def test_arrival_cosine_is_the_chord_over_the_last_millimetres():
    from drake_grasp.enclose import allegro_finger
    from drake_grasp.enclose.master_slave import solve_ik
    from drake_grasp.experiments.enclose import ARRIVAL_LENGTH, arrival_cosine

    index = allegro_finger("index")
    q_c = np.array([0.0, 0.85, 0.7, 0.6])
    contact = index.point(q_c)
    direction = np.array([0.6, 0.0, 0.8])
    knots = [solve_ik(index, q_c, contact + d * direction, tol=1e-12)[0] for d in (0.03, 0.01, 0.003, 0.0005, 0.0)]
    assert ARRIVAL_LENGTH < 0.003
    assert arrival_cosine(index, knots, contact, direction) == pytest.approx(1.0, abs=1e-9)
    assert arrival_cosine(index, knots, contact, np.array([0.0, 0.0, 1.0])) == pytest.approx(0.8, abs=1e-9)


@pytest.mark.slow
def test_fingertip_grasp_of_the_box_uses_the_front_palm_pose(kinematics):
    from drake_grasp.station import load_scenario, make_station
    from drake_grasp.experiments.enclose import enclose_setup, run_enclose

    scenario = load_scenario(overrides={"object.name": "box"})
    setup = enclose_setup(make_station(scenario=scenario), kinematics, "fingertip")
    assert setup.palm_pose == "front"  # the thumb cannot reach a coupled start at the side pose
    mm, lin = (run_enclose(scenario, preshape="fingertip", profile=p, kin=kinematics, setup=setup)
               for p in ("min_momentum", "linear"))
    assert mm.first_touch_bodies == ("link_3",) and lin.first_touch_bodies == ("link_3",)
    assert mm.momentum < 0.5 * lin.momentum

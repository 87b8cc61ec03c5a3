"""The enclose experiment in the station: one short run per profile (cylindrical grasp
of the cylinder, T = 0.4 s): the master touches first, nothing pushed the object before,
and the minimum-momentum arrival is below half of linear's."""

import numpy as np
import pytest


@pytest.fixture(scope="module")
def runs(kinematics):
    from drake_grasp.enclose.hand_plan import PROFILES
    from drake_grasp.station import load_scenario, make_station
    from drake_grasp.tasks.enclose import enclose_setup, run_enclose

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
    from drake_grasp.tasks.enclose import SQUEEZE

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

"""The enclose experiment in the station: one short run per profile (cylindrical grasp
of the cylinder, T = 0.4 s), and the minimum-momentum arrival below linear's."""

import numpy as np
import pytest


@pytest.fixture(scope="module")
def runs(kinematics):
    from drake_grasp.enclose.hand_plan import PROFILES
    from drake_grasp.station import load_scenario, make_station
    from drake_grasp.tasks.enclose import enclose_setup, run_enclose

    scenario = load_scenario(overrides={"object.name": "cylinder"})
    setup = enclose_setup(make_station(scenario=scenario), kinematics, "cylindrical")
    return {p: run_enclose(scenario, preshape="cylindrical", profile=p, duration=0.4, kin=kinematics, setup=setup)
            for p in PROFILES}


def test_every_profile_touches_with_a_converged_plan(runs):
    for profile, trial in runs.items():
        assert trial.plan_status == "converged", profile
        assert trial.touched, profile
        assert np.isfinite([trial.momentum, trial.impulse, trial.tracking_error_max]).all()
        assert trial.tracking_error_max < 0.05  # rad: velocity feedforward keeps the PD close
        assert trial.slave_constraint_error < 1e-6 or profile != "min_momentum"


def test_min_momentum_arrives_with_less_momentum_than_linear(runs):
    mm, lin = runs["min_momentum"], runs["linear"]
    assert mm.momentum < 0.7 * lin.momentum
    assert mm.impulse < lin.impulse

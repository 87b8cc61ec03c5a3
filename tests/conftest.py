"""Shared fixtures: expensive things are built once per session."""

import os

import pytest
from hypothesis import settings

# Property tests draw the same examples on every run (a test suite must not be flaky);
# run with HYPOTHESIS_PROFILE=explore to search afresh.
settings.register_profile("deterministic", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.fixture(scope="session")
def kinematics():
    from drake_grasp.station.kinematics import RobotKinematics

    return RobotKinematics()

"""Shared fixtures: expensive things are built once per session."""

import pytest


@pytest.fixture(scope="session")
def kinematics():
    from drake_grasp.station.kinematics import RobotKinematics

    return RobotKinematics()

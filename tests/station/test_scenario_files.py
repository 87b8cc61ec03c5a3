"""Every shipped scenario file loads and validates."""

from pathlib import Path

import pytest

from drake_grasp.station import load_scenario
from drake_grasp.station.scenario import SCENARIO_DIR

FILES = sorted(Path(SCENARIO_DIR).glob("*.yaml"))


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_scenario_file_loads(path):
    scenario = load_scenario(path)
    assert scenario.plant.time_step <= 0.001


def test_long_hold_uses_half_millisecond():
    assert load_scenario(SCENARIO_DIR / "long_hold.yaml").plant.time_step == 0.0005

"""The scripted demo lifts and holds the default object, and writes its replay."""

import json

import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.station import Scenario
from drake_grasp.station.scenario import apply_overrides
from drake_grasp.experiments.station_check import DemoTiming, grasp_frame, run_demo


@pytest.fixture(scope="module")
def demo_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    return run_demo(Scenario(), timing=DemoTiming(hold=1.0), out_dir=out, replay=True), out


def test_demo_lifts_and_holds(demo_result):
    result, _ = demo_result
    assert result.lifted_height_m >= 0.08
    assert result.held
    assert result.creep_mm < 5.0
    assert result.tilt_deg < 10.0
    assert result.sim_time_s == pytest.approx(DemoTiming(hold=1.0).total)


def test_demo_writes_replay_and_diagram(demo_result):
    result, out = demo_result
    html = (out / "demo.html").read_text()
    assert result.replay == str(out / "demo.html")
    assert "<html" in html.lower() and len(html) > 100_000  # the recording is embedded
    dot = (out / "demo_diagram.dot").read_text()
    assert "digraph" in dot and "station" in dot
    json.dumps(result.to_json())  # serialisable


def test_object_too_close_to_the_base_is_refused():
    scenario = apply_overrides(Scenario(), {"object.position": [0.05, 0.0, 0.0]})
    from drake_grasp.objects import get_object

    with pytest.raises(InvalidInputError, match="arm base"):
        grasp_frame(scenario, get_object("bottle1"))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bottle2", "jug", "rivella", "milk", "spray", "box", "cylinder", "sphere"])
def test_demo_every_object(name):
    scenario = apply_overrides(Scenario(), {"object.name": name})
    result = run_demo(scenario, timing=DemoTiming(hold=1.0), out_dir=None, replay=False)
    assert result.held, result

"""The whole chain once, in one diagram and one simulation, on the easiest object."""

import json

import numpy as np
import pytest

from drake_grasp.pipeline import PHASES

# Not marked slow: ~20 s (build ~5-12 s, 7 s of simulation at ~1x real time) on the shared 2-core machine.


@pytest.fixture(scope="module")
def bottle1_run(tmp_path_factory):
    from drake_grasp.cli import main

    out = tmp_path_factory.mktemp("pipeline")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["pipeline", "--object", "bottle1", "--seed", "0", "--json", "--dot", str(out / "d.dot")])
    return code, json.loads(buf.getvalue().splitlines()[-1]), out


def test_bottle1_is_lifted_and_held(bottle1_run):
    code, r, _ = bottle1_run
    assert code == 0 and r["success"]
    assert r["final_phase"] == "done" and r["held"]
    assert r["lifted_m"] >= 0.08
    assert not r["obstacle_touched"] and not r["target_touched_in_reach"]


def test_phase_log_goes_through_every_phase_in_order(bottle1_run):
    _, r, _ = bottle1_run
    visited = [r["phase_log"][0][1]] + [e[2] for e in r["phase_log"]]
    assert visited == [p for p in PHASES if p not in ("failed", "turn")]  # no joint-space turn: 23 deg from the start
    assert r["grasp_record"]["reach_turn"]["joint_space"] is False
    times = [e[0] for e in r["phase_log"]]
    assert times == sorted(times) and times[-1] == pytest.approx(r["sim_time_s"], abs=0.02)
    # the enclose plan ran, and the supervisor went from its close to the impedance hold
    assert r["enclose_status"] == "converged"
    assert [e[2] for e in r["supervisor_log"]][:2] == ["close", "hold"]


def test_diagram_is_one_diagram_with_every_phase(bottle1_run):
    _, _, out = bottle1_run
    dot = (out / "d.dot").read_text()
    for name in ("station", "perception", "reach_field", "diff_ik", "sequencer", "enclose_planner", "tactile",
                 "impedance", "supervisor", "stability", "gaiting"):
        assert name in dot, name


@pytest.mark.slow  # HFTS planner set-up (~10 s) + ~9 s simulated
def test_hfts_bottle1_turns_in_joint_space_then_is_held(capsys):
    from drake_grasp.cli import main

    code = main(["pipeline", "--object", "bottle1", "--grasp", "hfts", "--seed", "0", "--json"])
    r = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert code == 0 and r["success"] and r["lifted_m"] >= 0.08
    turn = r["grasp_record"]["reach_turn"]
    assert turn["joint_space"] and turn["turn_deg"] > 150 and turn["min_margin_m"] >= 0
    first, second = r["phase_log"][:2]
    assert first[:3] == [0.0, "reach", "turn"] and "joint-space move" in first[3] and "palm turn" in first[3]
    assert second[1:3] == ["turn", "reach"] and second[0] == pytest.approx(turn["duration_s"] + 0.1, abs=0.02)
    assert not r["obstacle_touched"]


@pytest.fixture(scope="module")
def bottle1_recorded():
    """The same run as ``bottle1_run``, stepped with a record, the object filled from the hold on."""
    from drake_grasp.objects import get_object
    from drake_grasp.pipeline import load_pipeline_scenario, run_pipeline

    m0 = get_object("bottle1").mass
    records = []
    result = run_pipeline(load_pipeline_scenario(None, object_name="bottle1").validate(), seed=0,
                          record=records.append, mass_schedule=lambda h: m0 + 0.1 * max(h, 0.0))
    return result, records[0], m0


def test_a_recorded_run_is_the_same_run_until_the_filling_begins(bottle1_run, bottle1_recorded):
    _, plain, _ = bottle1_run
    result, rec, _ = bottle1_recorded
    assert result.phase_log == plain["phase_log"]  # stepping the simulator in 0.05 s chunks changes nothing
    before = [e for e in plain["supervisor_log"] if e[0] < rec.hold_start]
    assert [e for e in result.supervisor_log if e[0] < rec.hold_start] == before and len(before) >= 2


def test_the_record_samples_the_hold_and_the_filling(bottle1_recorded):
    result, rec, m0 = bottle1_recorded
    assert result.success and rec.finite and not rec.dropped
    assert rec.hold_start == pytest.approx([e[0] for e in result.phase_log if e[2] == "hold"][0])
    assert rec.t[0] == pytest.approx(0.05) and np.allclose(np.diff(rec.t[:-1]), 0.05)  # the last: the run's end
    assert rec.stiffness.shape == (len(rec.t), 3) and rec.tactile.shape == (len(rec.t), 57)
    hold = rec.t >= rec.hold_start
    np.testing.assert_allclose(rec.mass[~hold], m0)
    # 2 s of filling at 0.1 kg/s: ~0.2 kg more at the end (set for each 0.05 s step at its start)
    assert rec.mass[-1] == pytest.approx(m0 + 0.1 * (rec.t[-1] - rec.hold_start), abs=0.006)
    assert rec.mass[-1] > m0 + 0.19
    assert np.all(rec.contacts[hold] == 3) and rec.displacement[hold].max() < 0.02
    assert set(np.unique(rec.stability[hold, 3])) <= {0.0, 1.0, 2.0}  # estimates throughout the hold

"""The whole chain once, in one diagram and one simulation, on the easiest object."""

import json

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

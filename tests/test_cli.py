"""Every CLI path: success, task failure and each kind of bad input, with its exit code."""

import json
import subprocess
import sys

import pytest

from drake_grasp.cli import main


def run(argv, capsys):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_objects_lists_every_object(capsys):
    code, out, _ = run(["objects", "--json"], capsys)
    rows = [json.loads(line) for line in out.splitlines()]
    assert code == 0
    assert {r["name"] for r in rows} == {"bottle1", "bottle2", "jug", "rivella", "milk", "spray", "box", "cylinder", "sphere"}
    masses = {r["name"]: r["mass_kg"] for r in rows}
    assert masses["jug"] == pytest.approx(0.112)


def test_module_entry_point():
    done = subprocess.run([sys.executable, "-m", "drake_grasp", "objects"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0
    assert "bottle1" in done.stdout and "volume" in done.stdout


def test_demo_success_prints_json(capsys, tmp_path):
    code, out, _ = run(["demo", "--duration", "0.3", "--no-replay", "--json", "--out", str(tmp_path)], capsys)
    record = json.loads(out.splitlines()[-1])
    assert code == 0
    assert set(record) >= {"object", "lifted_height_m", "held", "sim_time_s", "wall_time_s", "realtime_factor", "replay"}
    assert record["held"] and record["lifted_height_m"] >= 0.08 and record["replay"] is None


def test_demo_dropped_object_exits_1(capsys, tmp_path):
    # The power grasp holds about 3 kg at mu = 1 (measured); 15 kg slips out.
    code, out, _ = run(["demo", "--object", "bottle1", "--mass", "15", "--duration", "0.3", "--no-replay", "--out", str(tmp_path)], capsys)
    assert code == 1
    assert json.loads(out.splitlines()[0])["held"] is False


@pytest.mark.parametrize(
    "argv, message",
    [
        (["demo", "--object", "teapot"], "valid: bottle1"),
        (["demo", "--mesh", "missing.obj", "--mass", "0.1"], "no such mesh file"),
        (["demo", "--mesh", "x.obj"], "needs --mass"),
        (["demo", "--object", "jug", "--mass", "-1"], "--mass must be > 0"),
        (["demo", "--duration", "-2"], "--duration"),
        (["demo", "--mass", "nan"], "must be finite"),
        (["demo", "--scenario", "missing.yaml"], "does not exist"),
        (["nope"], "invalid choice"),
    ],
)
def test_bad_input_exits_2(argv, message, capsys):
    code, _, err = run(argv, capsys)  # argparse's errors too: main returns their code
    assert code == 2
    assert message in err


def test_bad_mesh_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "garbage.obj"
    bad.write_text("this is not a mesh\n")
    code, _, err = run(["demo", "--mesh", str(bad), "--mass", "0.1"], capsys)
    assert code == 2 and "garbage.obj" in err


def test_bad_scenario_field_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("plant: {time_step: 5.0}\n")
    code, _, err = run(["demo", "--scenario", str(path)], capsys)
    assert code == 2 and "time_step" in err


def test_offline_drake_models_exit_2(tmp_path, capsys):
    from drake_grasp.errors import ModelUnavailableError
    from drake_grasp.station import require_drake_models

    try:
        require_drake_models(timeout_s=20)
    except ModelUnavailableError:
        pass
    else:
        pytest.skip("this machine can fetch drake_models")
    path = tmp_path / "drake.yaml"
    path.write_text("models: drake\n")
    code, _, err = run(["demo", "--scenario", str(path), "--no-replay"], capsys)
    assert code == 2 and "models: local" in err

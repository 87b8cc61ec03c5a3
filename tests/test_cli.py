"""Every CLI path: success, task failure and each kind of bad input, with its exit code."""

import json
import subprocess
import sys

import pytest

from drake_grasp.cli import main


def run(argv, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors, --help, --version
        code = exc.code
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
    code, _, err = run(argv, capsys)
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


def test_version(capsys):
    from drake_grasp import __version__

    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.strip() == f"drake-grasp {__version__}"


def test_objects_json_is_rounded_to_the_stored_precision(capsys):
    code, out, _ = run(["objects", "--json"], capsys)
    rows = {r["name"]: r for r in map(json.loads, out.splitlines())}
    assert code == 0
    assert rows["bottle1"]["size_m"][:2] == [0.066, 0.066]  # not 0.06599999964237213
    assert all(len(repr(v)) <= 12 for r in rows.values() for v in r["size_m"])


def test_demo_replay_does_not_overwrite_the_pipeline_demo():
    """`make demo` writes the pipeline's replay to out/demo.html; `drake-grasp demo` writes to out/demo/."""
    from drake_grasp.cli import build_parser

    parser, _ = build_parser()
    assert str(parser.parse_args(["demo"]).out) == "out/demo"


def test_pipeline_says_when_the_target_is_also_an_obstacle(capsys):
    from drake_grasp.commands.pipeline import _notes
    from drake_grasp.pipeline import load_pipeline_scenario

    _notes(load_pipeline_scenario(object_name="milk"))
    err = capsys.readouterr().err
    assert "obstacles[0] is also a milk, at [0.72, 0.22]; the target is the one at [0.62, 0.0]" in err
    _notes(load_pipeline_scenario(object_name="bottle1"))
    assert capsys.readouterr().err == ""


def test_pipeline_announces_the_hfts_setup(capsys):
    from drake_grasp.commands.pipeline import _notes
    from drake_grasp.pipeline import load_pipeline_scenario

    scenario = load_pipeline_scenario(object_name="jug")
    scenario.grasp = "hfts"
    _notes(scenario)
    assert "building the HFTS grasp data for jug" in capsys.readouterr().err


def test_warnings_are_one_line(tmp_path, capsys):
    """A repaired mesh's warning: one `drake-grasp demo: warning:` line, no source line."""
    import trimesh

    a = trimesh.creation.box([0.06, 0.06, 0.15])
    a.apply_translation([0, 0, 0.075])
    b = trimesh.creation.box([0.1, 0.06, 0.04])
    b.apply_translation([0.03, 0, 0.02])
    trimesh.util.concatenate([a, b]).export(tmp_path / "l.obj")
    code, _, err = run(["demo", "--mesh", str(tmp_path / "l.obj"), "--mass", "0.15", "--duration", "0.1",
                        "--no-replay", "--json", "--out", str(tmp_path)], capsys)
    lines = [line for line in err.splitlines() if "warning" in line]
    assert lines == [f"drake-grasp demo: warning: {tmp_path / 'l.obj'}: 2 closed parts overlap (120.0 ml shared); "
                     "using their union"]
    assert code in (0, 1)  # the run ends; whether the scripted grasp holds an L is not the point

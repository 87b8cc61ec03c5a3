"""Every subcommand with careless inputs: each gets its exit code and a one-line message,
never a traceback (docs/cli.md lists the same table).

The CLI runs in-process (``drake_grasp.cli.main``): each input is refused before anything is
simulated, so the table runs in seconds. Ctrl-C and the process exit codes are checked in
subprocesses at the end.
"""

import os
import signal
import subprocess
import sys
import time

import pytest
import trimesh

from drake_grasp.cli import main


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return make_files(tmp_path_factory.mktemp("bad_inputs"))


def make_files(d):
    """Writes the input files of the table into the folder ``d``; returns it."""
    box = trimesh.creation.box([60.0, 60.0, 120.0])  # millimetres
    box.apply_translation([0, 0, 60.0])
    box.export(d / "mm_box.obj")
    (d / "garbage.obj").write_text("this is not a mesh\n")
    (d / "a_file").write_text("a file where a folder is expected\n")
    for name, text in {
        "far.yaml": "object: {name: jug, position: [5.0, 0.0, 0.0]}\n",
        "raised.yaml": "object: {name: jug, position: [0.62, 0.0, 0.5]}\n",
        "near.yaml": "object: {name: jug, position: [0.1, 0.0, 0.0]}\n",
        "scaled_builtin.yaml": "object: {name: jug, scale: 0.5}\n",
        "unknown_key.yaml": "object: {name: jug, colour: red}\n",
        "far_scene.yaml": "target: {name: jug, position: [5.0, 0.0, 0.0]}\n",
        "two_frames.json": '{"t": [0, 1]}\n',
    }.items():
        (d / name).write_text(text)
    return d


def _fill(argv, d):
    return [a.replace("{d}", str(d)) for a in argv]


# (argv, exit code, a piece of the message). {d} is the folder of the `files` fixture.
TABLE = [
    # the top level
    ([], 2, "the following arguments are required: command"),
    (["nope"], 2, "invalid choice: 'nope'"),
    (["--version"], 0, "drake-grasp 0.1.0"),
    # demo (and the object options shared with enclose and synthesize)
    (["demo", "--seed", "-5"], 2, "--seed: must be an integer >= 0, got -5"),
    (["demo", "--seed", "x"], 2, "--seed: not an integer"),
    (["demo", "--object", "teapot"], 2, "unknown object 'teapot'; valid: bottle1"),
    (["demo", "--mesh", "missing.obj", "--mass", "0.1"], 2, "no such mesh file"),
    (["demo", "--mesh", "{d}/mm_box.obj"], 2, "--mesh needs --mass"),
    (["demo", "--mesh", "{d}/garbage.obj", "--mass", "0.1"], 2, "garbage.obj"),
    (["demo", "--mesh", "{d}/mm_box.obj", "--mass", "0.1"], 2, "try scale=0.001 (--scale 0.001"),
    (["demo", "--mesh", "{d}/mm_box.obj", "--mass", "0.1", "--scale", "0"], 2, "--scale must be > 0"),
    (["demo", "--object", "jug", "--scale", "0.001"], 2, "applies to a user mesh"),
    (["demo", "--object", "jug", "--mass", "-1"], 2, "--mass must be > 0"),
    (["demo", "--mass", "nan"], 2, "must be finite"),
    (["demo", "--duration", "-2"], 2, "--duration must be in (0, 600] s"),
    (["demo", "--scenario", "missing.yaml"], 2, "does not exist"),
    (["demo", "--scenario", "{d}/far.yaml"], 2, "5.00 m from the arm base; place it 0.35-0.85 m away"),
    (["demo", "--scenario", "{d}/near.yaml"], 2, "place it 0.35-0.85 m away"),
    (["demo", "--scenario", "{d}/raised.yaml"], 2, "object.position z = 0.5 m: the object must stand on the table"),
    (["demo", "--scenario", "{d}/scaled_builtin.yaml"], 2, "object.scale applies to a user mesh"),
    (["demo", "--scenario", "{d}/unknown_key.yaml"], 2, "colour"),
    (["demo", "--out", "{d}/a_file/sub"], 2, "--out {d}/a_file/sub: {d}/a_file is a file, not a folder"),
    # objects
    (["objects", "--bogus"], 2, "unrecognized arguments: --bogus"),
    # reach
    (["reach", "--seed", "-5"], 2, "--seed: must be an integer >= 0"),
    (["reach", "--scene", "missing.yaml"], 2, "does not exist"),
    (["reach", "--scene", "{d}/far_scene.yaml"], 2, "place it 0.35-0.85 m away"),
    (["reach", "--out", "{d}/a_file/sub"], 2, "is a file, not a folder"),
    (["reach", "--out", "/proc/no/such/folder"], 2, "--out /proc/no/such/folder: cannot create the folder"),
    # enclose
    (["enclose", "--duration", "0"], 2, "--duration must be in (0, 10] s"),
    (["enclose", "--duration", "inf"], 2, "must be finite"),
    (["enclose", "--preshape", "fist"], 2, "invalid choice: 'fist'"),
    (["enclose", "--scenario", "{d}/raised.yaml"], 2, "must stand on the table"),
    # synthesize
    (["synthesize", "--seed", "-5"], 2, "--seed: must be an integer >= 0"),
    (["synthesize", "--object", "teapot"], 2, "unknown object 'teapot'"),
    (["synthesize", "--scenario", "{d}/far.yaml"], 2, "place it 0.35-0.85 m away"),
    # criteria-study
    (["criteria-study", "--seed", "-5"], 2, "--seed: must be an integer >= 0"),
    (["criteria-study", "--object", "teapot"], 2, "unknown object 'teapot'"),
    # map-grasp
    (["map-grasp", "{d}/no_such_demo.npz"], 2, "demo file not found"),
    (["map-grasp", "{d}/two_frames.json"], 2, "demo field 't' must be strictly increasing"),
    # train-stability
    (["train-stability", "--seed", "-5"], 2, "--seed: must be an integer >= 0"),
    (["train-stability", "--grasps", "0", "--out", "{d}/ts"], 2, "--grasps must be >= 1"),
    # experiment
    (["experiment", "bogus"], 2, "invalid choice: 'bogus'"),
    (["experiment", "weight", "--objects", "teapot", "--out", "{d}/ex"], 2, "unknown object 'teapot'"),
    # pipeline
    (["pipeline", "--seed", "-5"], 2, "--seed: must be an integer >= 0"),
    (["pipeline", "--object", "teapot"], 2, "unknown object 'teapot'"),
    (["pipeline", "--model", "{d}/mm_box.obj"], 2, "is not an .npz file"),
    (["pipeline", "--model", "missing.npz"], 2, "stability model missing.npz does not exist"),
    (["pipeline", "--hold", "0"], 2, "--hold must be in (0, 600] s"),
    (["pipeline", "--replay", "out/x.txt"], 2, "--replay must name an .html file"),
    (["pipeline", "--replay", "{d}/a_file/x.html"], 2, "--replay {d}/a_file: {d}/a_file is a file, not a folder"),
    (["pipeline", "--scene", "{d}/far_scene.yaml"], 2, "place it 0.35-0.85 m away"),
    (["pipeline", "--grasp", "magic"], 2, "invalid choice: 'magic'"),
]


def _main(argv) -> int:
    """The exit code of ``main(argv)``: its return value, or argparse's SystemExit code."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


@pytest.mark.parametrize("argv, code, message", TABLE, ids=[" ".join(r[0]) or "(none)" for r in TABLE])
def test_bad_input_gets_its_exit_code_and_one_message(argv, code, message, files, capsys):
    got = _main(_fill(argv, files))  # any other exception escaping main fails the test
    out = capsys.readouterr()
    text = out.err + out.out
    assert got == code, text
    assert _fill([message], files)[0] in text
    assert "Traceback" not in text


def test_the_table_covers_every_subcommand():
    from drake_grasp.cli import build_parser

    _, modules = build_parser()
    assert set(modules) <= {argv[0] for argv, _, _ in TABLE if argv}


def test_verbose_is_accepted_after_the_subcommand(capsys):
    assert main(["objects", "--verbose", "--json"]) == 0
    assert main(["--verbose", "objects", "--json"]) == 0
    assert capsys.readouterr().out.count("bottle1") == 2


def _cli(*argv, **kw):
    # SIGINT back to its default in the child: a shell starts background jobs (a CI runner's
    # `cmd &`) with SIGINT ignored, and the child would inherit that.
    return subprocess.Popen([sys.executable, "-m", "drake_grasp", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kw)


def test_process_exit_codes(files):
    for argv, code in ((["objects"], 0), (["demo", "--seed", "-5"], 2), (["demo", "--scenario", str(files / "far.yaml")], 2)):
        child = _cli(*argv)
        out, err = child.communicate(timeout=120)
        assert child.returncode == code, err
        assert "Traceback" not in err


@pytest.mark.parametrize("argv", [
    ["demo", "--duration", "60", "--no-replay", "--out", "{d}/demo"],
    pytest.param(["pipeline", "--hold", "60", "--dot", "{d}/p.dot"], marks=pytest.mark.slow),
])
def test_ctrl_c_prints_one_line_and_exits_130(argv, tmp_path):
    """SIGINT in the middle of a simulation: "interrupted" on stderr, exit 130, no traceback."""
    child = _cli(*_fill(argv, tmp_path))
    time.sleep(8)  # into the run (the imports and the station take ~5 s)
    assert child.poll() is None, child.communicate()[1]
    os.kill(child.pid, signal.SIGINT)
    _, err = child.communicate(timeout=60)
    assert child.returncode == 130
    assert err.strip().splitlines()[-1] == f"drake-grasp {argv[0]}: interrupted"
    assert "Traceback" not in err and "KeyboardInterrupt" not in err


def test_docs_cli_lists_every_row():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "cli.md").read_text()
    for argv, code, _ in TABLE:
        shown = " ".join(["drake-grasp", *argv]).replace("{d}", "DIR")
        assert f"| `{shown}` | {code} |" in doc, shown

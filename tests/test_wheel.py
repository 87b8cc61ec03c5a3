"""A plain (non-editable) install works: a wheel built from the working tree, installed into a
fresh venv, runs ``drake-grasp objects`` and a short ``drake-grasp demo`` outside the repository.

Slow (minutes): it builds the wheel and installs the dependencies from the package index, with
``constraints.txt`` when the repository has one.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _run(args, *, cwd, env, timeout=1800) -> subprocess.CompletedProcess:
    out = subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, f"{args} exited {out.returncode}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    return out


def _copy_working_tree(dest: Path) -> None:
    """The tracked and untracked (not ignored) files, so the build leaves nothing in the repository."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=REPO, check=True,
                           capture_output=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = REPO / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_repository(tmp_path):
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "DRAKE_GRASP_MODELS", "VIRTUAL_ENV", "PYTHONHOME")}
    env["DRAKE_GRASP_CACHE"] = str(tmp_path / "cache")
    source, wheels, work = tmp_path / "src", tmp_path / "wheels", tmp_path / "work"
    work.mkdir()
    _copy_working_tree(source)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", ".", "-w", wheels], cwd=source, env=env)
    (wheel,) = wheels.glob("drake_grasp-*.whl")

    venv.create(tmp_path / "venv", with_pip=True)
    bin_dir = tmp_path / "venv" / ("Scripts" if os.name == "nt" else "bin")
    python = bin_dir / "python"
    install = [python, "-m", "pip", "install", "--quiet", wheel]
    if (REPO / "constraints.txt").is_file():
        install += ["-c", REPO / "constraints.txt"]
    _run(install, cwd=work, env=env)

    where = _run([python, "-c", "import drake_grasp; print(drake_grasp.__file__)"], cwd=work, env=env).stdout
    assert Path(where.strip()).is_relative_to(tmp_path / "venv"), where  # the installed copy, not the repo

    objects = _run([bin_dir / "drake-grasp", "objects"], cwd=work, env=env).stdout
    for name in ("bottle1", "box", "cylinder", "jug", "milk", "rivella", "sphere", "spray"):
        assert name in objects, objects

    demo = _run([bin_dir / "drake-grasp", "demo", "--duration", "0.2", "--no-replay", "--json",
                 "--out", work / "out"], cwd=work, env=env)
    record = json.loads(demo.stdout.strip().splitlines()[-1])
    assert record["object"] == "bottle1"  # the demo's default object
    assert record["held"] is True
    assert record["lifted_height_m"] > 0.05  # m, the scripted lift is 10 cm

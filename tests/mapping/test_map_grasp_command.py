"""The ``map-grasp`` subcommand module: JSON on success, the bad field named, a task failure
without a grasp (run through its own parser: the module is not yet listed in COMMANDS)."""

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from drake_grasp.commands import map_grasp
from drake_grasp.errors import InvalidInputError, TaskFailedError
from drake_grasp.mapping import load_demo, save_demo

DEMOS = Path(__file__).resolve().parents[2] / "drake_grasp" / "mapping" / "demos"


def _run(*argv):
    p = argparse.ArgumentParser()
    map_grasp.add_arguments(p)
    return map_grasp.run(p.parse_args([str(a) for a in argv]))


def test_shipped_demo_maps(capsys):
    assert _run(DEMOS / "tripod_bottle1.npz", "--json", "--contacts") == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["grasped_object"] == "bottle1"
    assert out["grasp_class"] == "tripod"
    assert len(out["segments"]["breakpoints_s"]) == 3
    assert out["allegro_mapping"][0]["allegro"] == ["thumb"]
    assert {c["finger"] for c in out["contacts"]} >= {"thumb", "index"}


def test_bad_field_is_named(tmp_path):
    with np.load(DEMOS / "pinch_box.npz") as z:
        fields = {k: z[k] for k in z.files}
    fields["object_pose"] = np.zeros((4, 4))
    np.savez(tmp_path / "bad.npz", **fields)
    with pytest.raises(InvalidInputError, match="'object_pose'"):
        _run(tmp_path / "bad.npz")


def test_no_grasp_is_a_task_failure(tmp_path):
    demo = load_demo(DEMOS / "pinch_box.npz")
    kp = np.repeat(demo.keypoints[:1], len(demo.t), axis=0) + np.linspace(0, 0.3, len(demo.t))[:, None, None]
    save_demo(tmp_path / "moving.npz", {"t": demo.t, "keypoints": kp, "object": "box", "object_pose": np.eye(4)})
    with pytest.raises(TaskFailedError, match="still interval"):
        _run(tmp_path / "moving.npz", "--json")

"""Demonstration files: every bad field is named; dropouts are filled; shipped demos load."""

import json
from pathlib import Path

import numpy as np
import pytest

from drake_grasp.errors import InvalidInputError
from drake_grasp.mapping import forward_keypoints, load_demo, save_demo, validate_demo

DEMOS = Path(__file__).resolve().parents[2] / "drake_grasp" / "mapping" / "demos"


def _fields(T=20):
    X = np.tile(np.eye(4), (T, 1, 1))
    X[:, 2, 3] = 0.3
    glove = np.zeros((T, 20))
    return {"t": np.arange(T) / 20.0, "keypoints": forward_keypoints(glove, X), "object": "box",
            "object_pose": np.eye(4)}


@pytest.mark.parametrize("change, field", [
    ({"t": np.zeros(20)}, "'t'"),
    ({"keypoints": np.zeros((20, 20, 3))}, "'keypoints'"),
    ({"keypoints": np.full((20, 21, 3), np.inf)}, "'keypoints'"),
    ({"object": "teapot"}, "'object'"),
    ({"object": {"mesh": "x.obj"}}, "'object'"),
    ({"object_pose": np.zeros((4, 4))}, "'object_pose'"),
    ({"object_pose": np.eye(3)}, "'object_pose'"),
    ({"hand": "middle"}, "'hand'"),
    ({"glove": np.zeros((20, 20))}, "'glove' and 'wrist'"),
    ({"hand_length": 2.0}, "'hand_length'"),
    ({"distractors": [{"object": "box"}]}, "'distractors"),
])
def test_bad_fields_are_named(change, field):
    with pytest.raises(InvalidInputError, match=field):
        validate_demo({**_fields(), **change})


def test_missing_fields_are_named():
    for name in ("t", "object"):
        f = _fields()
        del f[name]
        with pytest.raises(InvalidInputError, match=f"'{name}'"):
            validate_demo(f)


def test_dropouts_are_interpolated():
    f = _fields()
    truth = f["keypoints"].copy()
    truth[:, :, 0] += np.linspace(0, 0.1, 20)[:, None]  # a linear motion: interpolation is exact
    kp = truth.copy()
    kp[5:8] = np.nan
    kp[12, 3, 1] = np.nan
    demo = validate_demo({**f, "keypoints": kp})
    assert np.allclose(demo.keypoints, truth)
    assert demo.dropped.tolist() == [i in (5, 6, 7, 12) for i in range(20)]
    kp[:11] = np.nan
    with pytest.raises(InvalidInputError, match="12 of 20 frames"):
        validate_demo({**f, "keypoints": kp})


def test_glove_only_demo_and_round_trips(tmp_path):
    f = _fields()
    X = np.tile(np.eye(4), (20, 1, 1))
    glove = np.zeros((20, 20))
    demo = validate_demo({"t": f["t"], "glove": glove, "wrist": X, "object": "box", "object_pose": np.eye(4)})
    assert np.allclose(demo.keypoints, forward_keypoints(glove, X))
    path = save_demo(tmp_path / "d.npz", {**f, "labels": {"grasp_class": "pinch"}})
    assert load_demo(path).labels == {"grasp_class": "pinch"}
    js = tmp_path / "d.json"
    kp = f["keypoints"].tolist()
    kp[3] = [[None] * 3] * 21  # JSON null is a dropout
    js.write_text(json.dumps({**f, "t": f["t"].tolist(), "keypoints": kp, "object_pose": np.eye(4).tolist()}))
    d = load_demo(js)
    assert d.dropped[3] and np.allclose(d.keypoints[3], f["keypoints"][3], atol=1e-9)
    with pytest.raises(InvalidInputError, match="not found"):
        load_demo(tmp_path / "missing.npz")
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(InvalidInputError, match="must hold an object"):
        load_demo(tmp_path / "bad.json")


def test_shipped_demos_load_and_are_small():
    files = sorted(DEMOS.glob("*.npz"))
    assert len(files) >= 10
    assert sum(p.stat().st_size for p in files) < 400_000
    classes = {load_demo(p).labels["grasp_class"] for p in files}
    assert len(classes) == len(files)

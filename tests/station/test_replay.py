"""Replays open on their subject, and the recording server logs nothing."""

import base64
import re
import struct

import numpy as np
import pytest

from drake_grasp.station.replay import aim_camera, frame_hand, frame_station, start_meshcat


def camera_in(html: str) -> dict:
    """The camera position and target a static Meshcat page opens with, read from its embedded
    msgpack commands ({"position": (3,), "target": (3,)}, in Meshcat's y-up frame)."""
    found = {}
    for chunk in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html):
        raw = base64.b64decode(chunk)
        if b"set_target" in raw:
            key = "target"
        elif b"/Cameras/default/rotated/<object>" in raw and b"\xa8position" in raw:
            key = "position"
        else:
            continue
        j = raw.find(b"\xa5value\x93\xcb")  # "value": a 3-array of float64
        found[key] = np.array(struct.unpack(">xdxdxd", raw[j + 7:j + 34]))
    return found


def _z_up(v):
    """Meshcat's camera frame is y up: (x, z, -y) of the world's (x, y, z)."""
    return np.array([v[0], -v[2], v[1]])


def test_aim_camera_is_in_the_static_page():
    meshcat = start_meshcat()
    aim_camera(meshcat, [0.6, 0.0, 0.1], [0.5, -1.0, 0.5])
    camera = camera_in(meshcat.StaticHtml())
    assert _z_up(camera["position"]) == pytest.approx([1.1, -1.0, 0.6])
    assert _z_up(camera["target"]) == pytest.approx([0.6, 0.0, 0.1])


@pytest.mark.parametrize("frame, most", [(frame_station, 1.5), (frame_hand, 0.7)])
def test_frames_look_at_the_object_from_close(frame, most):
    meshcat = start_meshcat()
    p = np.array([0.62, 0.1, 0.0])
    frame(meshcat, p)
    camera = camera_in(meshcat.StaticHtml())
    target, position = _z_up(camera["target"]), _z_up(camera["position"])
    assert np.linalg.norm(target[:2] - p[:2]) < 0.25 and 0 <= target[2] <= 0.25
    assert 0.3 < np.linalg.norm(position - target) < most
    assert position[2] > target[2]  # from above the table


def test_meshcat_listening_line_is_not_logged(caplog):
    import logging

    with caplog.at_level(logging.INFO, logger="drake"):
        start_meshcat()
        assert logging.getLogger("drake").level == logging.INFO  # restored after the server starts
    assert not [r for r in caplog.records if "listening" in r.getMessage()]


def test_a_station_removes_its_temporary_asset_folder():
    """No assets/ folder beside a replay: the object files live in a temporary folder while the
    station exists (the replay embeds the meshes it draws)."""
    import gc

    from drake_grasp.station import Scenario, make_station

    station = make_station(scenario=Scenario())
    folder = station.asset_dir
    assert (folder / "bottle1.sdf").is_file()
    del station
    gc.collect()
    assert not folder.exists()


def test_given_asset_folder_is_kept(tmp_path):
    import gc

    from drake_grasp.station import Scenario, make_station

    station = make_station(scenario=Scenario(), asset_dir=tmp_path / "a")
    del station
    gc.collect()
    assert (tmp_path / "a" / "bottle1.sdf").is_file()

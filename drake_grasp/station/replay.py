"""Headless Meshcat recording to standalone HTML, and the diagram as Graphviz."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path


def start_meshcat():
    """A Meshcat server on a free local port; nothing is opened or fetched.

    Drake's "Meshcat listening for connections at ..." line is not logged: the server only
    records replays to HTML, nobody connects to it.
    """
    import logging

    from pydrake.geometry import Meshcat, MeshcatParams

    log = logging.getLogger("drake")
    level = log.level
    log.setLevel(max(logging.WARNING, level))
    try:
        return Meshcat(MeshcatParams(host="localhost", port=0, show_stats_plot=False))
    finally:
        log.setLevel(level)


def aim_camera(meshcat, target, offset) -> None:
    """Opens the viewer (and every replay recorded from it) looking at ``target`` (m, world)
    from ``target + offset``. Meshcat's default camera sits far from the origin, where a
    hand or a point cloud is a few pixels wide."""
    import numpy as np

    target = np.asarray(target, float)
    meshcat.SetCameraPose(target + np.asarray(offset, float), target)


def frame_station(meshcat, p_object) -> None:
    """The robot and the object on the table: from the front right, above the table."""
    import numpy as np

    p = np.asarray(p_object, float)
    aim_camera(meshcat, p + [-0.2, 0.0, 0.2], [0.6, -1.1, 0.6])


def frame_hand(meshcat, p_object) -> None:
    """A close-up of the hand at the object (the enclose and grasp replays)."""
    import numpy as np

    p = np.asarray(p_object, float)
    aim_camera(meshcat, p + [-0.05, 0.0, 0.1], [0.35, -0.5, 0.3])


def save_replay(meshcat, visualizer, path: str | Path) -> Path:
    """Publishes the recorded animation and writes it as one standalone HTML file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    visualizer.StopRecording()
    visualizer.PublishRecording()
    path.write_text(meshcat.StaticHtml())
    return path


def save_diagram(diagram, path: str | Path, *, max_depth: int = 1) -> dict[str, str]:
    """Writes the diagram's Graphviz text to ``path`` (.dot) and an SVG next to it when
    the ``dot`` program exists. Returns the paths written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(diagram.GetGraphvizString(max_depth=max_depth))
    written = {"dot": str(path)}
    dot = shutil.which("dot")
    if dot:
        svg = path.with_suffix(".svg")
        done = subprocess.run([dot, "-Tsvg", str(path), "-o", str(svg)], capture_output=True, timeout=60)
        if done.returncode == 0:
            written["svg"] = str(svg)
    return written

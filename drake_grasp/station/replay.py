"""Headless Meshcat recording to standalone HTML, and the diagram as Graphviz."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path


def start_meshcat():
    """A Meshcat server on a free local port; nothing is opened or fetched."""
    from pydrake.geometry import Meshcat, MeshcatParams

    return Meshcat(MeshcatParams(host="localhost", port=0, show_stats_plot=False))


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

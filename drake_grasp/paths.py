"""Where the package finds its model files and writes its outputs."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent


def models_dir() -> Path:
    """The folder holding ``iiwa14/``, ``allegro_right/`` and ``table/``.

    ``$DRAKE_GRASP_MODELS`` overrides the default (the repository's ``models/``,
    which an editable install keeps next to the package).
    """
    env = os.environ.get("DRAKE_GRASP_MODELS")
    path = Path(env) if env else REPO_DIR / "models"
    if not (path / "iiwa14").is_dir():
        raise FileNotFoundError(
            f"model folder {path} has no iiwa14/; install drake_grasp in editable mode "
            "(pip install -e .) or set DRAKE_GRASP_MODELS to the repository's models/ folder"
        )
    return path


def cache_dir() -> Path:
    """A folder for cached datasets and tables (``$DRAKE_GRASP_CACHE`` or ``~/.cache/drake_grasp``)."""
    env = os.environ.get("DRAKE_GRASP_CACHE")
    path = Path(env) if env else Path.home() / ".cache" / "drake_grasp"
    path.mkdir(parents=True, exist_ok=True)
    return path

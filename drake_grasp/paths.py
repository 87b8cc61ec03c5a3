"""Where the package finds its model files and writes its outputs."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def models_dir() -> Path:
    """The folder holding ``iiwa14/``, ``allegro_right/`` and ``table/``.

    ``$DRAKE_GRASP_MODELS`` overrides the default, the package's own ``drake_grasp/models/``
    (the SDF files ship inside the package, so any install has them).
    """
    env = os.environ.get("DRAKE_GRASP_MODELS")
    path = Path(env) if env else PACKAGE_DIR / "models"
    if not (path / "iiwa14").is_dir():
        raise FileNotFoundError(
            f"model folder {path} has no iiwa14/; unset DRAKE_GRASP_MODELS to use the package's "
            "models, or point it at a folder with iiwa14/, allegro_right/ and table/"
        )
    return path


def cache_dir() -> Path:
    """A folder for cached datasets and tables (``$DRAKE_GRASP_CACHE`` or ``~/.cache/drake_grasp``)."""
    env = os.environ.get("DRAKE_GRASP_CACHE")
    path = Path(env) if env else Path.home() / ".cache" / "drake_grasp"
    path.mkdir(parents=True, exist_ok=True)
    return path

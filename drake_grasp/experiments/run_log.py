"""An experiment's finished runs as a JSON-lines file, so an interrupted experiment resumes:
the weight (:mod:`~drake_grasp.experiments.weight`) and shaking
(:mod:`~drake_grasp.experiments.shake`) experiments append each run as it ends and skip the
runs already in the file when they are started again."""

from __future__ import annotations

import json
from pathlib import Path


class RunLog:
    """``out_dir/name``, one ``run.to_json()`` per line; ``out_dir`` None keeps nothing.

    Args:
        out_dir: the experiment's folder (created), or None.
        name: the file name, e.g. ``weight_runs.jsonl``.
        cls: the run dataclass (``cls(**record)`` reads a line back).
        key: run → the job it answers (what a rerun skips).
    """

    def __init__(self, out_dir, name: str, cls, key):
        self.path = None if out_dir is None else Path(out_dir) / name
        self._cls, self._key = cls, key
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)

    def done(self, accept=None) -> dict:
        """{job: run} of the runs already in the file (the last one per job), only those
        for which ``accept(run)`` is true if it is given."""
        if self.path is None or not self.path.exists():
            return {}
        runs = (self._cls(**json.loads(line)) for line in self.path.read_text().splitlines() if line.strip())
        return {self._key(r): r for r in runs if accept is None or accept(r)}

    def append(self, run) -> None:
        if self.path is not None:
            with self.path.open("a") as f:
                f.write(json.dumps(run.to_json()) + "\n")

"""Work items, their outcomes and keys, and the registry of the jobs they name.

An :class:`Item` is a plain record — a job name, a JSON config and a seed — so it crosses
a process or a cluster node as it is; the worker builds what the job needs from it. Its
key (:func:`item_key`) is a content hash of (code version, job, config, seed): a results
folder keeps one record per key, so a rerun with the same code and inputs skips the item
and anything else (another seed, a changed config, edited code) is computed again.

A job is a function ``fn(config: dict, seed: int, keep: bool) -> Outcome | dict``, named in
:data:`JOBS` by a ``"module:function"`` string imported only when an item of that job
runs (the batch layer does not import the experiments), or given as such a string directly.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
from functools import lru_cache
from pathlib import Path

from drake_grasp.errors import InvalidInputError, UnknownNameError

__all__ = ["JOBS", "Item", "Outcome", "code_version", "item_key", "resolve_job"]

JOBS = {
    "weight": "drake_grasp.experiments.weight:weight_item",
    "shake": "drake_grasp.experiments.shake:shake_item",
    "stability-episode": "drake_grasp.experiments.training_data:episode_item",
    "probe": "drake_grasp.batch.probe:probe_item",
}
# What the code version reads: the package's sources and the data shipped with it, less the
# command line (it never runs inside an item).
_CODE_SUFFIXES = (".py", ".yaml", ".json", ".npz", ".sdf", ".obj")
_NOT_CODE = ("commands", "cli.py", "__main__.py")


@dataclasses.dataclass(frozen=True)
class Item:
    """One unit of work.

    Args:
        job: a name in :data:`JOBS` or a ``"module:function"`` string.
        config: the job's inputs, JSON-serialisable (numbers, strings, lists, dicts, None).
        seed: the item's seed (what the job seeds its random choices with).
        keep: ask the job for its arrays too (saved beside the record); not part of the key.
    """

    job: str
    config: dict
    seed: int
    keep: bool = False

    def __post_init__(self):
        if not isinstance(self.job, str) or not self.job:
            raise InvalidInputError(f"an item's job must be a non-empty string, got {self.job!r}")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise InvalidInputError(f"an item's seed must be an integer >= 0, got {self.seed!r}")
        try:
            canonical(self.config)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(f"item config of job {self.job!r} is not plain JSON: {exc}") from None

    def to_json(self) -> dict:
        return {"job": self.job, "config": self.config, "seed": self.seed, "keep": self.keep}


@dataclasses.dataclass
class Outcome:
    """What a job returns: ``result`` (JSON, deterministic: it is the record compared across
    backends), ``timing`` (JSON, wall and CPU times that vary from run to run, kept apart) and
    ``arrays`` (name → numpy array, saved as one ``.npz`` per item when the item asked to keep them)."""

    result: dict
    timing: dict = dataclasses.field(default_factory=dict)
    arrays: dict | None = None


def canonical(value) -> str:
    """The one JSON text of ``value`` (sorted keys, no spaces): what keys and records are made of."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


@lru_cache(maxsize=1)
def code_version() -> str:
    """12 hex digits of the SHA-1 of the package's sources and shipped data (every file under
    ``drake_grasp/`` with a suffix in ``_CODE_SUFFIXES``, by relative path, but the command line's),
    read once per process."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha1()
    for f in sorted(p for p in root.rglob("*") if p.suffix in _CODE_SUFFIXES and "__pycache__" not in p.parts
                    and p.relative_to(root).parts[0] not in _NOT_CODE):
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:12]


def item_key(item: Item, code: str | None = None) -> str:
    """16 hex digits naming (code version, job, config, seed): equal keys, equal results."""
    text = canonical({"code": code or code_version(), "job": item.job, "config": item.config, "seed": item.seed})
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def resolve_job(job: str):
    """The function a job name or ``"module:function"`` string names (imported now)."""
    target = JOBS.get(job, job)
    module, _, name = target.partition(":")
    if not name:
        raise UnknownNameError("batch job", job, sorted(JOBS))
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise InvalidInputError(f"batch job {job!r}: cannot import {target} ({exc})") from None

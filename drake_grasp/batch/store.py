"""A results folder: one JSON line per finished item, written as it completes.

``DIR/<job>.jsonl`` holds the records (``key``, ``job``, ``seed``, ``config``, ``code``,
``status`` ``ok`` or ``failed``, ``result`` or ``error``), one canonical JSON line each, so the
same item gives the same bytes whatever backend ran it. ``DIR/<job>.timing.jsonl`` holds what
varies from run to run (wall and CPU time, the worker, a failure's traceback), and
``DIR/<job>.arrays/<key>.npz`` the arrays of the items that asked to keep them.

A line is appended with one write and flushed; a process killed mid-write leaves at most
one partial last line, which the reader skips and the next append ends first. The last
record of a key wins.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from drake_grasp.batch.items import canonical
from drake_grasp.errors import InvalidInputError

__all__ = ["ResultStore", "read_records"]


def _safe_name(job: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in job)


def read_records(path) -> dict:
    """{key: record} of a records file (the last line per key; unreadable lines skipped)."""
    path = Path(path)
    out: dict = {}
    if not path.is_file():
        return out
    for line in path.read_text().splitlines():
        try:
            record = json.loads(line)
        except ValueError:
            continue  # a line cut by a killed process
        if isinstance(record, dict) and "key" in record:
            out[record["key"]] = record
    return out


def _append(path: Path, text: str) -> None:
    with path.open("a+b") as f:
        f.seek(0, 2)
        if f.tell() > 0:
            f.seek(-1, 2)
            if f.read(1) != b"\n":  # a partial line left by a killed writer: end it first
                f.write(b"\n")
        f.write(text.encode() + b"\n")
        f.flush()


class ResultStore:
    """The records of one job in a results folder (None: keep nothing, nothing is done).

    Args:
        folder: the results folder (created), or None.
        job: the job whose files these are.
        arrays_path: (item, key) -> where an item's arrays go (default ``<job>.arrays/<key>.npz``
            in the folder).
    """

    def __init__(self, folder, job: str, arrays_path=None):
        self.folder = None if folder is None else Path(folder)
        name = _safe_name(job)
        if self.folder is not None:
            try:
                self.folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise InvalidInputError(f"cannot create the results folder {self.folder}: {exc.strerror}") from None
            if not self.folder.is_dir():
                raise InvalidInputError(f"the results folder {self.folder} is not a folder")
        self.path = None if self.folder is None else self.folder / f"{name}.jsonl"
        self.timing_path = None if self.folder is None else self.folder / f"{name}.timing.jsonl"
        self.arrays_dir = None if self.folder is None else self.folder / f"{name}.arrays"
        self._records = read_records(self.path) if self.path is not None else {}
        self._arrays_path = arrays_path

    def get(self, key: str) -> dict | None:
        return self._records.get(key)

    def arrays_file(self, item, key: str) -> Path | None:
        if self.folder is None:
            return None
        return Path(self._arrays_path(item, key)) if self._arrays_path else self.arrays_dir / f"{key}.npz"

    def has_arrays(self, item, key: str) -> bool:
        path = self.arrays_file(item, key)
        return path is not None and path.is_file()

    def arrays(self, item, key: str) -> dict | None:
        """The kept arrays of an item ({name: array}), or None."""
        if not self.has_arrays(item, key):
            return None
        with np.load(self.arrays_file(item, key), allow_pickle=False) as f:
            return {k: f[k] for k in f.files}

    def write(self, item, record: dict, timing: dict, arrays: dict | None = None) -> None:
        """Stores one finished item: its arrays first (atomically), then its record (so a record
        on disk means its arrays are there too), then its timing."""
        self._records[record["key"]] = record
        if self.folder is None:
            return
        if arrays:
            import os

            path = self.arrays_file(item, record["key"])
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp.npz")
            np.savez_compressed(tmp, **arrays)
            os.replace(tmp, path)
        _append(self.path, canonical(record))
        _append(self.timing_path, json.dumps({"key": record["key"], **timing}, sort_keys=True))

    def timings(self) -> dict:
        """{key: timing} (the last line per key)."""
        return read_records(self.timing_path) if self.timing_path is not None else {}

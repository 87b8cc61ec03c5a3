"""The batch runner: items in, one record per item out, with resume, progress and a clean stop.

:func:`run_batch` skips the items whose record is already in the results folder (same key:
same code, config and seed; a failed one too unless ``retry_failed``), runs the rest on the
chosen backend, writes each record as it completes and shows one tqdm bar (done, failed,
rate, ETA). Ctrl-C stops the workers and raises :class:`BatchInterrupted` (a
KeyboardInterrupt) whose message says what was kept; the commands print it and exit 130.
"""

from __future__ import annotations

import dataclasses
import time

from drake_grasp.batch.backends import BACKENDS, make_backend
from drake_grasp.batch.items import Item, code_version, item_key
from drake_grasp.batch.store import ResultStore
from drake_grasp.errors import InvalidInputError, UnknownNameError

__all__ = ["BatchInterrupted", "BatchOptions", "BatchReport", "run_batch"]

MAX_WORKERS = 1024


@dataclasses.dataclass
class BatchOptions:
    """Where and how a batch runs: ``backend`` (serial, process, ray), ``workers`` (processes,
    or Ray tasks in flight), ``address`` (an existing Ray cluster; None: a local one) and
    ``results`` (the results folder; None: the job's default); ``retry_failed``: run again the
    items recorded as failed (by default a failed record counts as done, like a result)."""

    backend: str = "serial"
    workers: int = 1
    address: str | None = None
    results: object = None
    retry_failed: bool = False

    def validate(self) -> "BatchOptions":
        if self.backend not in BACKENDS:
            raise UnknownNameError("batch backend", self.backend, BACKENDS)
        if not isinstance(self.workers, int) or not 1 <= self.workers <= MAX_WORKERS:
            raise InvalidInputError(f"--workers must be in [1, {MAX_WORKERS}], got {self.workers}")
        if self.address and self.backend != "ray":
            raise InvalidInputError(f"--address is a Ray cluster's; it needs --backend ray, not {self.backend}")
        if self.backend == "serial" and self.workers > 1:
            raise InvalidInputError(f"--workers {self.workers} needs --backend process or ray (serial runs one)")
        return self

    @classmethod
    def from_args(cls, args, default_results=None) -> "BatchOptions":
        """From the CLI's :func:`~drake_grasp.commands.common.add_batch_arguments` options; ``--workers``
        above 1 without ``--backend`` means ``process``."""
        backend = args.backend or ("process" if args.workers > 1 else "serial")
        return cls(backend=backend, workers=args.workers, address=args.address,
                   results=args.results if args.results is not None else default_results,
                   retry_failed=bool(getattr(args, "retry_failed", False))).validate()


@dataclasses.dataclass
class BatchReport:
    """A finished batch: ``records`` in the items' order, and what this call did."""

    records: list
    store: ResultStore
    ran: int
    skipped: int
    failed: int
    wall_s: float
    backend: str

    @property
    def results(self) -> list:
        """The result of every item that succeeded, in the items' order."""
        return [r["result"] for r in self.records if r["status"] == "ok"]

    def failures(self) -> list:
        return [r for r in self.records if r["status"] != "ok"]


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C during a batch: the workers were stopped and the finished records kept."""


def _is_done(store: ResultStore, item: Item, key: str, retry_failed: bool) -> bool:
    record = store.get(key)
    if record is None or (retry_failed and record["status"] != "ok"):
        return False
    return not item.keep or record["status"] != "ok" or store.has_arrays(item, key)


def run_batch(items, *, options: BatchOptions | None = None, job: str | None = None, progress: bool = True,
              desc: str | None = None, arrays_path=None) -> BatchReport:
    """Runs ``items`` (:class:`Item`, all of one job) and returns their records.

    Args:
        items: the work.
        options: backend, workers, address, results folder (default: serial, nothing kept).
        job: the job's name for the results files (default the items' job).
        progress: show the bar. desc: its label (default the job).
        arrays_path: (item, key) -> the file where a kept item's arrays go (default
            ``<results>/<job>.arrays/<key>.npz``); a kept item is done only once that file exists.
    """
    options = (options or BatchOptions()).validate()
    items = list(items)
    jobs = {it.job for it in items}
    if len(jobs) > 1:
        raise InvalidInputError(f"a batch runs one job, got {sorted(jobs)}")
    job = job or (items[0].job if items else "batch")
    store = ResultStore(options.results, job, arrays_path)
    code = code_version()
    keys = [item_key(it, code) for it in items]
    todo = [i for i, (it, k) in enumerate(zip(items, keys)) if not _is_done(store, it, k, options.retry_failed)]
    from tqdm import tqdm

    pending = set(todo)
    failed = sum(store.get(k)["status"] != "ok" for i, k in enumerate(keys) if i not in pending)
    bar = tqdm(total=len(items), initial=len(items) - len(todo), desc=desc or job, unit="item",
               disable=not progress, dynamic_ncols=True)
    bar.set_postfix_str(f"failed {failed}")
    backend = make_backend(options.backend, options.workers, options.address)
    start, ran = time.perf_counter(), 0
    try:
        for j, (record, timing, arrays) in backend.run([items[i].to_json() for i in todo], code):
            store.write(items[todo[j]], record, timing | {"backend": options.backend}, arrays)
            ran += 1
            failed += record["status"] != "ok"
            bar.set_postfix_str(f"failed {failed}", refresh=False)
            bar.update(1)
    except KeyboardInterrupt:
        backend.stop()
        bar.close()
        where = f"kept in {store.path}" if store.path is not None else "discarded (no results folder)"
        raise BatchInterrupted(f"interrupted: {len(items) - len(todo) + ran} of {len(items)} items done, {where}; "
                               "run the same command again to resume") from None
    finally:
        bar.close()
    records = [store.get(k) for k in keys]
    return BatchReport(records=records, store=store, ran=ran, skipped=len(items) - len(todo), failed=failed,
                       wall_s=time.perf_counter() - start, backend=options.backend)

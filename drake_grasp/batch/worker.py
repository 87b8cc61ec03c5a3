"""What runs one item wherever it runs (the driver, a pool process, a Ray worker).

:func:`execute` resolves the item's job, calls it, and turns whatever happens into a plain
record: the job's result, or the error it raised (a crashing item is recorded, not raised,
so it never stops the batch). :func:`single_thread_env` is the environment every worker
starts with: one BLAS/OpenMP thread (the workers are the parallelism, and a
multi-threaded BLAS could round differently from the serial run).
"""

from __future__ import annotations

import os
import socket
import time
import traceback

from drake_grasp.batch.items import Item, Outcome, code_version, item_key, resolve_job

__all__ = ["THREAD_VARIABLES", "execute", "init_worker", "single_thread_env"]

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                    "NUMEXPR_NUM_THREADS", "BLIS_NUM_THREADS")


def single_thread_env() -> dict:
    """{variable: "1"} for every BLAS/OpenMP thread-count variable."""
    return {v: "1" for v in THREAD_VARIABLES}


def init_worker(ignore_sigint: bool = True) -> None:
    """A pool process's start: one BLAS thread (also for libraries loaded already), Drake's log
    at warnings, and Ctrl-C left to the driver (it stops the pool; a worker never prints a
    KeyboardInterrupt traceback)."""
    import logging
    import signal

    os.environ.update(single_thread_env())
    if ignore_sigint:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # threadpoolctl comes with scikit-learn; without it the variables still apply
        pass
    logging.getLogger("drake").setLevel(logging.WARNING)


def execute(item: dict, code: str) -> tuple[dict, dict, dict | None]:
    """Runs one item (``Item.to_json()``); returns (record, timing, arrays or None).

    ``code`` is the driver's code version: the record is keyed with it, and a worker whose
    own sources differ (a cluster node with other code) records the item as failed rather
    than mixing results of two versions under one key.
    """
    it = Item(**item)
    key = item_key(it, code)
    record = {"key": key, "job": it.job, "seed": it.seed, "config": it.config, "code": code}
    timing = {"host": socket.gethostname(), "pid": os.getpid()}
    wall, cpu = time.perf_counter(), time.process_time()
    arrays = None
    try:
        if code_version() != code:
            raise RuntimeError(f"this worker's code version {code_version()} is not the driver's {code}: "
                               "install the same drake_grasp on every node")
        out = resolve_job(it.job)(it.config, it.seed, it.keep)
        if not isinstance(out, Outcome):
            out = Outcome(result=out)
        record.update(status="ok", result=out.result)
        timing.update(out.timing)
        arrays = out.arrays if it.keep else None
    except Exception as exc:  # recorded: a crashing item does not stop the batch
        record.update(status="failed", error=f"{type(exc).__name__}: {exc}")
        timing["traceback"] = traceback.format_exc(limit=-8)
    timing.update(wall_s=round(time.perf_counter() - wall, 4), cpu_s=round(time.process_time() - cpu, 4))
    return record, timing, arrays

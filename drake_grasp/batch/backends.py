"""Where items run: in this process (``serial``), in a pool of spawned processes (``process``),
or on a Ray cluster (``ray``). Each backend yields ``(index, (record, timing, arrays))`` as items
complete, in completion order, and turns a worker that dies under an item into a failed record.

``process`` uses the ``spawn`` start method: forking a process that has loaded Drake is not
safe. Its workers start with one BLAS/OpenMP thread and ignore Ctrl-C (the driver stops them).
``ray`` connects to ``address`` (an existing cluster) or starts a local one bound to
127.0.0.1 (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, Ray's single-machine mode) with ``workers``
CPUs and no dashboard; usage statistics are off (``RAY_USAGE_STATS_ENABLED=0`` is set before
Ray is imported); at most ``workers`` items are in flight at once.
"""

from __future__ import annotations

import os

from drake_grasp.batch.worker import execute, init_worker, single_thread_env

__all__ = ["BACKENDS", "make_backend"]

BACKENDS = ("serial", "process", "ray")


def _died(item: dict, code: str, why: str):
    from drake_grasp.batch.items import Item, item_key

    it = Item(**item)
    record = {"key": item_key(it, code), "job": it.job, "seed": it.seed, "config": it.config, "code": code,
              "status": "failed", "error": why}
    return record, {}, None


class Serial:
    """Items one after another in this process (with one BLAS thread, as a worker has)."""

    def __init__(self, workers: int = 1, address=None):
        self.workers = 1

    def run(self, items, code):
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
            threadpool_limits = None
        limit = threadpool_limits(1) if threadpool_limits else None
        try:
            for i, item in enumerate(items):
                yield i, execute(item, code)
        finally:
            if limit is not None:
                limit.restore_original_limits()

    def stop(self):
        pass


class Process:
    """A ``spawn`` process pool of ``workers``; a pool whose worker died is replaced, and an item
    in flight through two such deaths is recorded as failed."""

    def __init__(self, workers: int, address=None):
        self.workers = workers
        self._pool, self._before, self._saved_env = None, set(), {}

    def _start(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        from concurrent.futures.process import BrokenProcessPool

        self._before = set(multiprocessing.active_children())
        # The workers are spawned on demand, so the variables stay set until the pool ends: each
        # worker inherits them before it imports numpy.
        self._saved_env = {v: os.environ.get(v) for v in single_thread_env()}
        os.environ.update(single_thread_env())
        self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=init_worker)
        try:
            self._pool.submit(int).result()
        except BrokenProcessPool as exc:
            self._shutdown(terminate=True)
            raise RuntimeError(f"the process pool could not start its workers ({exc}); a script that runs a "
                               "batch on the process backend needs `if __name__ == '__main__':`") from None

    def run(self, items, code):
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        todo, deaths = dict(enumerate(items)), {}
        while todo:
            self._start()
            futures = {self._pool.submit(execute, item, code): i for i, item in todo.items()}
            broken = False
            while futures and not broken:
                finished, _ = wait(futures, return_when=FIRST_COMPLETED)
                for f in finished:
                    i = futures.pop(f)
                    try:
                        out = f.result()
                    except BrokenProcessPool:
                        broken = True
                        futures[f] = i
                        continue
                    del todo[i]
                    yield i, out
            if broken:
                self._shutdown(terminate=True)
                for i in list(todo):
                    deaths[i] = deaths.get(i, 0) + 1
                    if deaths[i] >= 2:
                        yield i, _died(todo.pop(i), code, "the worker process died while running this item")
        self._shutdown(terminate=False)

    def _shutdown(self, terminate: bool):
        """Ends the pool: its workers exit when idle, or (``terminate``: Ctrl-C, a broken pool) are
        terminated now — only the pool's own processes."""
        import multiprocessing

        if self._pool is None:
            return
        children = set(multiprocessing.active_children()) - self._before  # the pool's own processes
        self._pool.shutdown(wait=not terminate, cancel_futures=True)
        if terminate:
            for p in children:
                if p.is_alive():
                    p.terminate()
            for p in children:
                p.join(timeout=10)
        for v, value in self._saved_env.items():
            if value is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = value
        self._pool = None

    def stop(self):
        self._shutdown(terminate=True)


class Ray:
    """Items as Ray tasks (one CPU each, no retries), at most ``workers`` in flight."""

    def __init__(self, workers: int, address: str | None = None):
        self.workers, self.address = workers, address
        self._ray, self._started, self._pending = None, False, {}

    def _connect(self, paths=()):
        import logging

        os.environ["RAY_USAGE_STATS_ENABLED"] = "0"  # nothing leaves the machine
        if not self.address:
            # Ray's own switch for a single-machine cluster: every server binds to the loopback
            # address (Ray otherwise replaces 127.0.0.1 by the machine's external address).
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        import ray

        self._ray = ray
        if ray.is_initialized():
            return
        env = single_thread_env()
        if paths:  # a job module outside the installed packages (a benchmark script's folder)
            env["PYTHONPATH"] = os.pathsep.join([*paths, *filter(None, [os.environ.get("PYTHONPATH")])])
        common = dict(runtime_env={"env_vars": env}, include_dashboard=False,
                      logging_level=logging.ERROR, log_to_driver=False)
        if self.address:
            ray.init(address=self.address, **common)
        else:
            ray.init(num_cpus=self.workers, _node_ip_address="127.0.0.1", **common)
            self._started = True

    def run(self, items, code):
        self._connect(_job_paths(items))
        ray = self._ray
        task = ray.remote(num_cpus=1, max_retries=0)(execute)
        queue = list(enumerate(items))[::-1]
        while queue or self._pending:
            while queue and len(self._pending) < self.workers:
                i, item = queue.pop()
                self._pending[task.remote(item, code)] = (i, item)
            done, _ = ray.wait(list(self._pending), num_returns=1)
            for ref in done:
                i, item = self._pending.pop(ref)
                try:
                    out = ray.get(ref)
                except ray.exceptions.RayError as exc:  # the worker died (a crash in Drake, out of memory)
                    out = _died(item, code, f"the Ray worker failed: {type(exc).__name__}: {str(exc)[:300]}")
                yield i, out
        self.stop()

    def stop(self):
        if self._ray is None:
            return
        for ref in list(self._pending):
            self._ray.cancel(ref, force=True)
        self._pending.clear()
        if self._started:
            self._ray.shutdown()
            self._started = False


def _job_paths(items) -> list[str]:
    """The folders of the items' job modules that are not inside an installed package (e.g.
    ``benchmarks/`` for ``hfts_table:object_rows``): Ray's workers need them on their path."""
    import importlib.util
    from pathlib import Path

    from drake_grasp.batch.items import JOBS

    paths = []
    for job in {it["job"] for it in items}:
        module = JOBS.get(job, job).partition(":")[0]
        spec = importlib.util.find_spec(module) if module else None
        if spec is not None and spec.origin and "." not in module:
            folder = str(Path(spec.origin).parent)
            if not any(part in folder for part in ("site-packages", "dist-packages")):
                paths.append(folder)
    return paths


def make_backend(name: str, workers: int, address: str | None = None):
    return {"serial": Serial, "process": Process, "ray": Ray}[name](workers, address)

"""One batch layer for every many-simulation job: plain work items run serially, in a process
pool or on a Ray cluster, one JSON record per item in a results folder, resumable, and the
same records whatever the backend.

- work items, outcomes, keys and the job registry (:mod:`items`);
- the results folder (:mod:`store`);
- running one item anywhere (:mod:`worker`) and the backends (:mod:`backends`);
- the runner with its progress bar, resume and clean Ctrl-C (:mod:`runner`).

This layer sits beside :mod:`drake_grasp.experiments` and does not import it: a job is named
by a ``"module:function"`` string imported in the worker. Usage and the cluster set-up are in
docs/batch.md.
"""

from drake_grasp.batch.backends import BACKENDS
from drake_grasp.batch.items import JOBS, Item, Outcome, code_version, item_key, resolve_job
from drake_grasp.batch.runner import BatchInterrupted, BatchOptions, BatchReport, run_batch
from drake_grasp.batch.store import ResultStore, read_records

__all__ = ["BACKENDS", "JOBS", "BatchInterrupted", "BatchOptions", "BatchReport", "Item", "Outcome", "ResultStore",
           "code_version", "item_key", "read_records", "resolve_job", "run_batch"]

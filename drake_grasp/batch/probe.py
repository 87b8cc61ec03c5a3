"""The ``probe`` job: a small deterministic numpy computation that checks a backend or a
cluster end to end (each worker's host, process and BLAS thread setting) and measures the
layer's own cost per item with no simulation in it.

Config: ``size`` (the matrix side, default 64), ``repeat`` (products, default 1), ``fail``
(raise InvalidInputError, to see a failed record) and ``die`` (end the worker process
abruptly, as a crash inside Drake would).
"""

from __future__ import annotations

import os

import numpy as np

from drake_grasp.batch.items import Outcome
from drake_grasp.errors import InvalidInputError

__all__ = ["probe_item"]


def probe_item(config: dict, seed: int, keep: bool) -> Outcome:
    """A seeded random matrix's repeated self-product: its trace (result) and where it ran (timing)."""
    size, repeat = int(config.get("size", 64)), int(config.get("repeat", 1))
    if config.get("fail"):
        raise InvalidInputError(f"probe item {seed} was asked to fail")
    if config.get("die"):
        os._exit(3)
    a = np.random.default_rng(seed).standard_normal((size, size)) / np.sqrt(size)
    m = a
    for _ in range(repeat):
        m = np.tanh(m @ a)
    arrays = {"matrix": m} if keep else None
    return Outcome(result={"trace": float(np.trace(m)), "size": size},
                   timing={"omp_threads": os.environ.get("OMP_NUM_THREADS")}, arrays=arrays)

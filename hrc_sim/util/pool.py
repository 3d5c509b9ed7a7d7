"""Worker processes for cache fills: spawned fresh, one BLAS thread each, one per core.

Spawned, not forked, so that no thread of the parent (a MuJoCo or torch pool) is inherited;
one BLAS thread each, so that ``n`` workers use ``n`` cores.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

ONE_THREAD = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""The variables that hold a worker's BLAS to one thread (set where the caller has not)."""


def spawn_pool(jobs: int) -> ProcessPoolExecutor:
    """``jobs`` worker processes started fresh, each with one BLAS thread."""
    for var in ONE_THREAD:
        os.environ.setdefault(var, "1")
    return ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))


def fill_workers(todo: int, least: int) -> int:
    """How many workers a fill of ``todo`` new items should start: one per core, none (0) where
    fewer than ``least`` are new (each worker costs seconds to start), on one core, or inside a
    daemon worker (which may not start processes)."""
    workers = min(todo, os.cpu_count() or 1)
    if todo < least or workers < 2 or multiprocessing.current_process().daemon:
        return 0
    return workers


__all__ = ["ONE_THREAD", "fill_workers", "spawn_pool"]

"""Worker processes for cache fills: spawned fresh, one BLAS thread each, one per core.

Spawned, not forked, so that no thread of the parent (a MuJoCo or torch pool) is inherited;
one BLAS thread each, so that ``n`` workers use ``n`` cores.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from hrc_sim.util.cli import progress_bar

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


def fill_in_workers(job: Callable[..., None], todo: Sequence[tuple[Any, ...]], least: int,
                    desc: str) -> bool:
    """``job(*args)`` for every ``args`` of ``todo`` on :func:`fill_workers` spawned workers,
    with a bar ``desc``; the first error is raised. False (nothing done) where it starts none:
    the caller does the work itself."""
    workers = fill_workers(len(todo), least)
    if not workers:
        return False
    bar = progress_bar(len(todo), desc, unit="session")
    with spawn_pool(workers) as pool:
        for done in [pool.submit(job, *args) for args in todo]:
            done.result()
            bar.update(1)
    bar.close()
    return True


__all__ = ["ONE_THREAD", "fill_in_workers", "fill_workers", "spawn_pool"]

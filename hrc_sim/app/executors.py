"""Run calls in local worker processes or as Ray tasks, each result handed back as it ends.

The one executor layer under the sweep and the trial pool: ``process`` runs each call in a
spawned process (:func:`hrc_sim.app.processes.run_in_processes`, ``jobs`` at a time); ``ray`` runs
each as a one-CPU Ray task on the cluster at ``address`` (a local instance when None). Either way
``on_done(index, result, error)`` runs in the driver, and a stop or an error ends the unfinished
work before it propagates. docs/design.md §13, "Executors".
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from hrc_sim.app.processes import run_in_processes

EXECUTORS = ("process", "ray")
ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""The BLAS/OpenMP thread variables a worker of one CPU starts with."""


def check_executor(executor: str) -> None:
    """Refuse an unknown executor name in one line."""
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; expected process or ray")


def import_ray() -> Any:
    """The ``ray`` module, or a one-line error naming the extra that installs it."""
    try:
        import ray
    except ImportError:
        raise ValueError("--executor ray needs Ray: pip install 'hrc_sim[ray]'") from None
    return ray


@contextlib.contextmanager
def one_thread_env(enabled: bool = True) -> Iterator[None]:
    """Within the block, processes started inherit one BLAS/OpenMP thread (the variables of
    :data:`ONE_THREAD`; this process's own pools are unchanged); restored after."""
    old = {k: os.environ.get(k) for k in ONE_THREAD}
    if enabled:
        os.environ.update({k: "1" for k in ONE_THREAD})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def run_calls(calls: Sequence[tuple[Callable[..., Any], tuple]], executor: str, jobs: int,
              on_done: Callable[[int, Any, BaseException | None], None],
              address: str | None = None) -> None:
    """Run ``fn(*args)`` of every call on ``executor``; ``on_done`` as each ends (see the module
    docstring). ``jobs`` bounds the local processes; Ray's scheduler places its tasks."""
    check_executor(executor)
    if executor == "process":
        run_in_processes(calls, jobs, on_done)
    elif calls:
        _run_ray(calls, address, on_done)


def _run_ray(calls: Sequence[tuple[Callable[..., Any], tuple]], address: str | None,
             on_done: Callable[[int, Any, BaseException | None], None]) -> None:
    ray = import_ray()
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remotes: dict[Any, Any] = {}
    refs = {}
    for i, (fn, args) in enumerate(calls):
        if fn not in remotes:
            remotes[fn] = ray.remote(num_cpus=1)(fn)
        refs[remotes[fn].remote(*args)] = i
    pending = list(refs)
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            try:
                result = ray.get(done[0])
            except Exception as exc:  # a failed task re-raises its error here
                on_done(refs[done[0]], None, exc)
                continue
            on_done(refs[done[0]], result, None)
    except BaseException:
        # a stop (SIGTERM/SIGINT as Stopped, Ctrl-C) or a driver error: kill the unfinished
        # tasks (force: their workers end) and a local instance this call started (a connected
        # cluster stays up)
        for ref in pending:
            try:
                ray.cancel(ref, force=True)
            except Exception:  # finished meanwhile: nothing to end
                pass
        if started:
            ray.shutdown()
        raise


__all__ = ["EXECUTORS", "check_executor", "import_ray", "one_thread_env", "run_calls"]

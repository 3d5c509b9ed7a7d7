"""Worker processes that never outlive their driver: the sweep's local executor.

Runs calls in spawned processes, ``jobs`` at a time, hands each result (or error) back as it
finishes, and ends every worker, with its whole process group, when the driver stops: SIGTERM
or SIGINT (:class:`Stopped`, :func:`stop_on_signals`), Ctrl-C or an exception of the caller.
Why not ``ProcessPoolExecutor``: docs/design.md §14, "Worker processes".
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any


class Stopped(KeyboardInterrupt):
    """The driver received a stop signal (a ``KeyboardInterrupt``, so ``except Exception``
    blocks do not swallow it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def stop_on_signals(signums: Sequence[int] = (signal.SIGTERM, signal.SIGINT)) -> Iterator[None]:
    """Within the block, the signals raise :class:`Stopped` in the main thread (the previous
    handlers come back after it)."""

    def handler(signum: int, _frame: Any) -> None:
        raise Stopped(signum)

    old = {s: signal.signal(s, handler) for s in signums}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _child(conn: Connection, fn: Callable[..., Any], args: tuple) -> None:
    """Worker body: own process group, run ``fn(*args)``, send ``(ok, result or error)``."""
    os.setpgid(0, 0)
    try:
        out: tuple[bool, Any] = (True, fn(*args))
    except BaseException as exc:  # sent to the driver, which decides
        out = (False, exc)
    try:
        conn.send(out)
    except Exception as exc:  # an unpicklable result or error
        conn.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    conn.close()


def _end(proc: mp.process.BaseProcess, grace_s: float) -> None:
    """SIGTERM the worker's process group, SIGKILL it after ``grace_s``, reap the worker."""
    for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGKILL, 5.0)):
        if not proc.is_alive():
            break
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):  # not yet its own group leader
            os.kill(proc.pid, sig)
        proc.join(wait_s)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)  # whatever the worker started, if it is gone
    proc.join()


def run_in_processes(calls: Sequence[tuple[Callable[..., Any], tuple]], jobs: int,
                     on_done: Callable[[int, Any, BaseException | None], None],
                     grace_s: float = 5.0) -> None:
    """Run ``fn(*args)`` of every call in a spawned process, ``jobs`` at a time.

    ``on_done(index, result, error)`` runs in the driver as each call ends (``error`` None on
    success; a worker that died without answering gives a ``RuntimeError`` with its exit code).
    On any exception in here or in ``on_done`` (a :class:`Stopped` included) every running
    worker is ended (see the module docstring) before the exception propagates.
    """
    ctx = mp.get_context("spawn")
    queue = list(enumerate(calls))
    running: dict[Connection, tuple[int, mp.process.BaseProcess]] = {}
    try:
        while queue or running:
            while queue and len(running) < jobs:
                i, (fn, args) = queue.pop(0)
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_child, args=(send, fn, args), daemon=False)
                proc.start()
                send.close()
                running[recv] = (i, proc)
            for conn in wait(list(running), timeout=0.5):
                i, proc = running.pop(conn)
                try:
                    ok, value = conn.recv()
                except EOFError:
                    proc.join()
                    ok, value = False, RuntimeError(f"worker exited with code {proc.exitcode}")
                conn.close()
                proc.join()
                on_done(i, value if ok else None, None if ok else value)
    except BaseException:
        for _, proc in running.values():
            _end(proc, grace_s)
        raise
    finally:
        for conn in running:
            conn.close()


__all__ = ["Stopped", "run_in_processes", "stop_on_signals"]

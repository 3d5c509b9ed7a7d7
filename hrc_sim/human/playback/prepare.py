"""Fill the retarget cache of a data set in parallel: ``python -m hrc_sim.mocap prepare``.

Retargets every session of a folder once (``--jobs`` processes, a progress bar) so that physics
mode, rendering and the sweep start on a warm cache; a cached session costs a hash of its file.
``--data`` defaults to the default data set. A bad session stops it with one line naming the
file; what was finished stays cached.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from concurrent.futures import FIRST_EXCEPTION, wait
from dataclasses import dataclass
from pathlib import Path

from hrc_sim.human.playback.errors import PlaybackError
from hrc_sim.human.playback.motion import cache_path, session_motion
from hrc_sim.util.cli import progress_bar
from hrc_sim.util.pool import spawn_pool


@dataclass(frozen=True)
class Prepared:
    """What :func:`prepare_sessions` did: sessions computed and found cached, frames solved,
    wall seconds and the worker CPU seconds of the computed ones."""

    computed: int
    cached: int
    frames: int
    wall_s: float
    cpu_s: float

    def summary(self) -> str:
        """One line for the terminal."""
        rate = f", {self.frames / self.cpu_s:.0f} frames/s per core" if self.cpu_s > 0 else ""
        return (f"retarget cache: {self.computed + self.cached} sessions ({self.computed} "
                f"retargeted, {self.cached} cached), {self.frames} frames in "
                f"{self.wall_s:.1f} s{rate}")


def _one(bvh: str, cache_dir: str | None) -> tuple[int, bool, float]:
    """Worker: retarget one session; (frames, was cached, CPU seconds)."""
    c0 = time.process_time()
    result, cached = session_motion(bvh, cache_dir=cache_dir)
    return len(result.qpos), cached, time.process_time() - c0


def prepare_sessions(bvhs: Sequence[str | os.PathLike], jobs: int = 1,
                     cache_dir: str | os.PathLike | None = None,
                     progress: bool = True) -> Prepared:
    """Retarget every session of ``bvhs`` not yet cached, ``jobs`` at a time.

    Raises:
        ValueError: the first bad session (its message names the file); the others stop.
    """
    t0 = time.perf_counter()
    todo = [str(b) for b in bvhs if not cache_path(b, cache_dir=cache_dir).is_file()]
    cached = len(bvhs) - len(todo)
    frames, cpu = 0, 0.0
    bar = progress_bar(len(bvhs), "retarget", "session", progress, delay=0.0)
    bar.update(cached)
    cdir = None if cache_dir is None else str(cache_dir)
    try:
        if jobs <= 1 or len(todo) <= 1:
            for bvh in todo:
                n, _, c = _one(bvh, cdir)
                frames, cpu = frames + n, cpu + c
                bar.update()
        else:
            with spawn_pool(min(jobs, len(todo))) as pool:
                pending = {pool.submit(_one, bvh, cdir) for bvh in todo}
                while pending:
                    done, pending = wait(pending, return_when=FIRST_EXCEPTION)
                    for fut in done:
                        if fut.exception() is not None:
                            for other in pending:
                                other.cancel()
                            raise fut.exception()
                        n, _, c = fut.result()
                        frames, cpu = frames + n, cpu + c
                        bar.update()
    finally:
        bar.close()
    return Prepared(len(todo), cached, frames, time.perf_counter() - t0, cpu)


def session_files(data: Path | None) -> list[Path]:
    """The .bvh files of the folder ``data`` (None: the default data set), sorted."""
    if data is None:
        from hrc_sim.human.mocap.dataset import default_dataset

        data = default_dataset()
    if not data.is_dir():
        raise PlaybackError(f"{data}: no such folder")
    bvhs = sorted(data.glob("*.bvh"))
    if not bvhs:
        raise PlaybackError(f"{data}: no .bvh file in this folder")
    return bvhs


__all__ = ["Prepared", "prepare_sessions", "session_files"]

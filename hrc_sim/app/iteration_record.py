"""What the Q-learning loop records after each iteration, done beside the next iteration.

The greedy policy's scores (a training sample, the test partners), the curve, TensorBoard and
the checkpoint of an iteration depend only on the learner as it ended that iteration. One
background thread does them from a snapshot (a copy of the online network, the checkpoint's
entries copied) while the loop collects and updates the next iteration on the other core: the
Q-function runs on one torch thread, which releases the GIL inside its kernels. Nothing the loop
draws or updates is touched, so a run is the same bit for bit as recording in line.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hrc_sim.app.learner import Learner, learner_checkpoint
from hrc_sim.app.run import save_run_checkpoint

Score = Callable[[torch.nn.Module, list[np.ndarray], list[np.ndarray]], tuple[float, float]]
"""(net, the training sample's latents, the test partners' latents) -> the greedy policy's
mean reward on each."""


class IterationRecorder:
    """Records one iteration at a time on a background thread (:meth:`submit`); the next
    :meth:`submit`, or :meth:`close`, waits for it and raises what it raised."""

    def __init__(self, learner: Learner, out: Path, writer: Any, score: Score,
                 extra: Callable[[], dict[str, Any]] | None = None) -> None:
        self.learner, self.out, self.writer, self.score = learner, out, writer, score
        self.extra = extra
        """The checkpoint's further entries (the end-to-end tuner's), read when submitted."""
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="iteration-record")
        self._pending: Future[dict[str, Any]] | None = None
        self.last: dict[str, Any] | None = None
        """The curve point of the last iteration recorded."""

    def submit(self, point: dict[str, Any], wall_s: float, train_lat: list[np.ndarray],
               test_lat: list[np.ndarray]) -> None:
        """Record the iteration just finished: ``point`` (iteration, epsilon, loss, rollout
        reward) gets the greedy scores; ``wall_s`` is the run's wall time at its end."""
        self.wait()
        learner = self.learner
        net = copy.deepcopy(learner.agent.online)
        entries = learner_checkpoint(learner, point["iteration"], wall_s)  # a fresh replay
        entries["agent"] = copy.deepcopy(entries["agent"])  # its tensors are the live ones
        if self.extra is not None:
            entries.update(copy.deepcopy(self.extra()))
        self._pending = self._pool.submit(self._record, dict(point), net, entries,
                                          list(train_lat), list(test_lat))

    def _record(self, point: dict[str, Any], net: torch.nn.Module, entries: dict[str, Any],
                train_lat: list[np.ndarray], test_lat: list[np.ndarray]) -> dict[str, Any]:
        point["mean_reward_s"], point["heldout_reward_s"] = self.score(net, train_lat, test_lat)
        curve = self.learner.state.curve
        curve.append(point)
        for key, value in point.items():
            if key != "iteration":
                self.writer.add_scalar(key, value, point["iteration"])
        entries["curve"] = json.dumps(curve)
        save_run_checkpoint(entries, self.out)
        return point

    def wait(self) -> dict[str, Any] | None:
        """Wait for the iteration in flight (raising its error); the last point recorded."""
        pending, self._pending = self._pending, None
        if pending is not None:
            self.last = pending.result()
        return self.last

    def close(self) -> None:
        """Wait for the iteration in flight, then stop the thread."""
        try:
            self.wait()
        finally:
            self._pool.shutdown(wait=True)

    def __enter__(self) -> IterationRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

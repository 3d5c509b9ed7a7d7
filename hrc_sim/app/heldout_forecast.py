"""The test partners' contact forecast, computed on a worker process while the learner trains.

metrics.json counts the held-out episodes whose greedy action the reward model forecasts to end
in a robot-person contact (``Episode.contacts``). Forecasting every action at every decision
costs about three times the test split's rewards and only that count reads it, so training
builds the test episodes without it; one spawned worker fills its cache beside the Q-learning
(which runs on one core), and the count reads it at the end.
"""

from __future__ import annotations

from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

import numpy as np

from hrc_sim.envs.episodes import SessionRewards, build_episodes, fill_session
from hrc_sim.util.pool import fill_workers, spawn_pool

BACKGROUND_FROM = 8
"""Sessions lacking the forecast from which a worker computes it (a worker costs seconds to
start; fewer are computed in line by :meth:`HeldoutForecast.contacts`)."""


class HeldoutForecast:
    """The contact forecast of ``env``'s episodes (an env built with ``forecast=False``),
    started on a worker process where its cache lacks it for :data:`BACKGROUND_FROM` sessions
    or more (not inside a daemon worker, nor on one core:
    :func:`hrc_sim.util.pool.fill_workers`); :meth:`contacts` waits for it."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.reward = env.reward_model
        self._pool: ProcessPoolExecutor | None = None
        self._jobs: list[Future[None]] = []
        if not hasattr(self.reward, "episode_contacts"):
            return
        todo = [s for s in env.sessions if not SessionRewards(self.reward, s).forecast_cached()]
        if fill_workers(len(todo), BACKGROUND_FROM):
            self._pool = spawn_pool(1)
            self._jobs = [self._pool.submit(fill_session, self.reward, s) for s in todo]

    def contacts(self) -> list[np.ndarray] | None:
        """(D, A) bool per episode of ``env``, in its order, or None where the reward model
        forecasts none; what the worker did not fill is computed here."""
        if not hasattr(self.reward, "episode_contacts"):
            return None
        for job in self._jobs:
            job.result()
        self.close()
        return [e.contacts for e in build_episodes(self.env.sessions, self.reward, forecast=True)]

    def close(self) -> None:
        """Stop the worker, dropping the sessions it has not started (an interrupted run)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> HeldoutForecast:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

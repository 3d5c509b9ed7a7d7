"""Glue between the env's precomputed episodes and the learners: windows, latents, Q-values.

Training, evaluation, rendering and the benchmarks run a trained model over episodes the same
way: suit windows -> frozen VAE latents (once per window) -> the recurrent Q-function over a
whole episode in one batched LSTM pass. The Q-values along an episode do not depend on the
actions taken, so a walk over them is exactly a rollout (docs/design.md §14).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from hrc_sim.agents import encode_windows
from hrc_sim.agents.sequences import pad_sequences
from hrc_sim.app.run import load_run_agent, load_run_vae
from hrc_sim.envs.episodes import Episode, windows
from hrc_sim.util.cli import progress_bar
from hrc_sim.work.task import WAIT


def episode_windows(env, episodes: Sequence[Episode] | None = None) -> list[np.ndarray]:
    """VAE windows (D, 3, N, J) float32 for every decision of each episode."""
    eps = env.episodes if episodes is None else episodes
    return [np.ascontiguousarray(windows(env.sessions[e.session], e).transpose(0, 3, 1, 2))
            for e in eps]


ENCODE_BATCH = 256
"""Windows per encoder pass: 256 keeps a pass's activations in cache, 3x faster than 1024 on
the 2 cores. The latents do not depend on it (bit for bit at 128 to 1024 on our CPU)."""


Q_CHUNK = 64
"""Episodes per LSTM pass of :func:`episode_q_values`. Sorted by length, a batch pads to its own
longest (the lengths run from 10 to 100 decisions): half the time of one padded batch of all,
the same Q-values (bit for bit on our CPU; tested to 1e-6)."""


def encode_episodes(vae, wins: Sequence[np.ndarray],
                    batch_size: int = ENCODE_BATCH) -> list[np.ndarray]:
    """Latent means (D, latent) per episode, encoded in one batched pass (the same batches
    whatever the progress bar: it counts chunks of eight of them)."""
    if not wins:
        return []
    x = np.concatenate(wins)
    step = 8 * batch_size
    parts = []
    with progress_bar(len(x), "encoding windows", unit="window") as bar:
        for start in range(0, len(x), step):
            parts.append(encode_windows(vae, x[start:start + step], batch_size=batch_size))
            bar.update(len(parts[-1]))
    lat = np.concatenate(parts)
    bounds = np.cumsum([0, *(len(w) for w in wins)])
    return [lat[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


@torch.no_grad()
def episode_q_values(net: torch.nn.Module, latents: Sequence[np.ndarray],
                     bts: Sequence[np.ndarray], chunk: int = Q_CHUNK) -> list[np.ndarray]:
    """Q (D, A) along each episode from the recurrent net, in padded batches of ``chunk``
    episodes of similar length (each padded only to its batch's longest)."""
    out: list[np.ndarray] = [np.empty(0)] * len(latents)
    order = np.argsort([len(lat) for lat in latents], kind="stable")
    for start in range(0, len(order), chunk):
        idx = order[start:start + chunk]
        obs = [np.concatenate([latents[k], bts[k]], axis=1).astype(np.float32) for k in idx]
        padded, _ = pad_sequences(obs)
        q, _ = net(torch.from_numpy(padded))
        q = q.numpy()
        for row, k in enumerate(idx):
            out[k] = q[row, :len(obs[row])]
    return out


def greedy_choice(q: np.ndarray) -> tuple[int, int]:
    """(decision index, action): the first decision whose best action is not ``wait``.

    Ties go to ``wait`` (the lowest index). Waiting through every decision returns
    (D - 1, WAIT), i.e. the reactive plan.
    """
    best = q.argmax(axis=1)
    acting = np.flatnonzero(best != WAIT)
    if acting.size:
        return int(acting[0]), int(best[acting[0]])
    return len(q) - 1, WAIT


def epsilon_greedy_walk(q: np.ndarray, epsilon: float, rng: np.random.Generator,
                        explore_act: float = 5 / 6) -> tuple[int, int]:
    """An epsilon-greedy rollout over precomputed Q-values: (decision index, action).

    With probability ``epsilon`` a decision is exploratory: it acts (a uniformly random non-wait
    action) with probability ``explore_act`` and waits otherwise; ``(A-1)/A`` is textbook
    epsilon-greedy. Why a smaller default: docs/design.md §14, "The learner glue".
    """
    n_actions = q.shape[1]
    for i in range(len(q)):
        if rng.random() < epsilon:
            a = int(rng.integers(1, n_actions)) if rng.random() < explore_act else WAIT
        else:
            a = int(q[i].argmax())
        if a != WAIT:
            return i, a
    return len(q) - 1, WAIT


class LearnerPolicy:
    """A trained run (VAE + Q-function) as an episode policy ``(episode, i, rng) -> action``.

    Q-values of an episode are computed once, at its first decision, and cached.
    """

    def __init__(self, run: Path, env) -> None:
        self.vae = load_run_vae(run)
        self.agent = load_run_agent(run)
        self.env = env
        self._cache: dict[int, np.ndarray] = {}

    def q_values(self, ep: Episode) -> np.ndarray:
        """Q (D, A) along ``ep``."""
        key = id(ep)
        if key not in self._cache:
            lat = encode_episodes(self.vae, episode_windows(self.env, [ep]))
            self._cache[key] = episode_q_values(self.agent.online, lat, [ep.bt])[0]
        return self._cache[key]

    def __call__(self, ep: Episode, i: int, rng: np.random.Generator) -> int:
        q = self.q_values(ep)[i]
        return int(q.argmax())


"""The replay of whole episodes (paper §3.3) and the padded batches it samples.

Step ``t`` of an episode (one phase of a session) holds the observation ``o_t = [s_t, bt_t]``
(the latent of the window ending at decision ``t`` and the tree's state vector), the action taken
and the reward, 0 except at the terminal last step. A minibatch of "128 experiences" draws
episodes uniformly without replacement until they hold at least 128 steps, so every stored step
is equally likely to be in a batch; it is padded to its longest episode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from hrc_sim.agents.errors import ShapeError
from hrc_sim.agents.sequences import pad_sequences


def make_observations(latents: np.ndarray, bt: np.ndarray) -> np.ndarray:
    """Concatenate latents (T, L) and tree states (T, B) -- or one (B,) for all steps -- into
    the LSTM inputs (T, L + B), float32."""
    latents = np.asarray(latents, dtype=np.float32)
    bt = np.asarray(bt, dtype=np.float32)
    if latents.ndim != 2:
        raise ShapeError(f"latents must be (T, latent_dim), got {latents.shape}")
    if bt.ndim == 1:
        bt = np.broadcast_to(bt, (len(latents), bt.shape[0]))
    if bt.ndim != 2 or len(bt) != len(latents):
        raise ShapeError(f"bt must be (bt_dim,) or (T={len(latents)}, bt_dim), got {bt.shape}")
    return np.concatenate([latents, bt], axis=1)


@dataclass
class EpisodeBatch:
    """Padded episodes: obs (B,T,D), actions (B,T) int64, rewards/dones/mask (B,T) float32.

    ``mask`` is 1 on steps that enter the loss (real steps; the last step of a truncated,
    non-terminal episode is excluded since it has no next observation to bootstrap from).
    For all-action targets: ``table`` (B,T,A) every action's reward, ``action_mask`` (B,T,A)
    which (step, action) experiences exist (``wait`` at the last stored step of an episode that
    stopped before its event has no next observation), ``wait_terminal`` (B,T) 1 where waiting
    meets the phase's event. None when the replay holds no tables.
    ``sources`` (B,) int64: the id each episode was stored with (-1 = none given), and
    ``lengths`` (B,) int64 its stored steps, so that an end-to-end update can fetch the
    episodes' windows and re-encode them (:mod:`agents.end_to_end`).
    """

    obs: Tensor
    actions: Tensor
    rewards: Tensor
    dones: Tensor
    mask: Tensor
    table: Tensor | None = None
    action_mask: Tensor | None = None
    wait_terminal: Tensor | None = None
    sources: Tensor | None = None
    lengths: Tensor | None = None

    FIELDS = ("obs", "actions", "rewards", "dones", "mask", "table", "action_mask",
              "wait_terminal", "sources", "lengths")

    @property
    def n_steps(self) -> int:
        return int(self.mask.sum().item())

    def to(self, device: torch.device | str) -> EpisodeBatch:
        return EpisodeBatch(*(None if getattr(self, f) is None else getattr(self, f).to(device)
                              for f in self.FIELDS))


class EpisodeReplay:
    """Replay buffer of whole episodes, first-in first-out once ``capacity_steps`` is exceeded."""

    def __init__(self, latent_dim: int, bt_dim: int, capacity_steps: int = 200_000):
        self.latent_dim, self.bt_dim, self.capacity_steps = latent_dim, bt_dim, capacity_steps
        self._obs: list[np.ndarray] = []
        self._actions: list[np.ndarray] = []
        self._rewards: list[np.ndarray] = []
        self._terminal: list[bool] = []
        self._tables: list[np.ndarray | None] = []
        self._at_event: list[bool] = []
        self._sources: list[int] = []
        self._lengths: list[int] = []
        self._n_steps = 0

    def __len__(self) -> int:
        return len(self._obs)

    @property
    def n_steps(self) -> int:
        """Number of stored steps (experiences)."""
        return self._n_steps

    def add_episode(self, latents: np.ndarray, bt: np.ndarray, actions: np.ndarray,
                    rewards: np.ndarray, terminal: bool = True,
                    table: np.ndarray | None = None, at_event: bool = False,
                    source: int = -1) -> None:
        """Store one episode: latents (T, L), bt (T, B) or (B,), actions (T,), rewards (T,).

        ``terminal=False`` marks an episode cut short (its last step is not trained on).
        ``table`` (T, A): what every action would have earned at each stored decision, for
        all-action targets; ``at_event``: the episode waited through its last decision, so the
        last step's ``wait`` is terminal (else that experience has no next observation).
        Either every episode of a replay has a table or none has. ``source``: the caller's id
        of the episode (e.g. its index in the training set), returned with every batch, so
        that the episode's windows can be re-encoded (end-to-end training) and its latents
        replaced (:meth:`replace_latents`).
        """
        obs = make_observations(latents, bt)
        actions = np.asarray(actions, dtype=np.int64).reshape(-1)
        rewards = np.asarray(rewards, dtype=np.float32).reshape(-1)
        t = len(obs)
        if t == 0 or len(actions) != t or len(rewards) != t:
            raise ShapeError(f"episode lengths differ or are zero: obs {t}, actions "
                             f"{len(actions)}, rewards {len(rewards)}")
        if obs.shape[1] != self.latent_dim + self.bt_dim:
            raise ShapeError(f"observation size {obs.shape[1]} != latent_dim + bt_dim = "
                             f"{self.latent_dim + self.bt_dim}")
        if table is not None:
            table = np.asarray(table, dtype=np.float32)
            if table.ndim != 2 or len(table) != t:
                raise ShapeError(f"table must be (T={t}, n_actions), got {table.shape}")
        if self._obs and (table is None) != (self._tables[0] is None):
            raise ShapeError("every episode of a replay needs a reward table, or none does")
        self._obs.append(obs)
        self._actions.append(actions)
        self._rewards.append(rewards)
        self._terminal.append(bool(terminal))
        self._tables.append(table)
        self._at_event.append(bool(at_event))
        self._sources.append(int(source))
        self._lengths.append(t)
        self._n_steps += t
        while self._n_steps > self.capacity_steps and len(self._obs) > 1:
            self._n_steps -= self._lengths.pop(0)
            self._obs.pop(0)
            self._actions.pop(0)
            self._rewards.pop(0)
            self._terminal.pop(0)
            self._tables.pop(0)
            self._at_event.pop(0)
            self._sources.pop(0)

    def replace_latents(self, latents: list[np.ndarray]) -> None:
        """Overwrite every stored episode's latents with ``latents[source][:T]`` (the same
        episodes encoded by a fine-tuned encoder); the tree states are kept."""
        if any(s < 0 for s in self._sources):
            raise ShapeError("replace_latents needs every episode stored with a source")
        for obs, src in zip(self._obs, self._sources, strict=True):
            new = np.asarray(latents[src][:len(obs)], dtype=np.float32)
            if new.shape != (len(obs), self.latent_dim):
                raise ShapeError(f"latents of source {src}: {new.shape}, stored "
                                 f"({len(obs)}, {self.latent_dim})")
            obs[:, :self.latent_dim] = new

    @property
    def has_tables(self) -> bool:
        """True when the episodes carry reward tables (all-action targets are possible)."""
        return bool(self._tables) and self._tables[0] is not None

    def sample(self, rng: np.random.Generator, batch_steps: int = 128) -> EpisodeBatch:
        """Episodes drawn uniformly without replacement until they hold >= ``batch_steps``
        steps (or all episodes when fewer are stored), padded into one batch."""
        if not self._obs:
            raise ValueError("EpisodeReplay.sample: the buffer is empty")
        order = rng.permutation(len(self._obs))
        lengths = np.asarray(self._lengths, dtype=np.int64)[order]
        k = int(np.searchsorted(np.cumsum(lengths), batch_steps) + 1)
        return self._batch(order[: min(k, len(order))])

    def _batch(self, idx: np.ndarray) -> EpisodeBatch:
        obs, mask = pad_sequences([self._obs[i] for i in idx])
        actions, _ = pad_sequences([self._actions[i] for i in idx])
        rewards, _ = pad_sequences([self._rewards[i] for i in idx])
        dones = np.zeros_like(mask)
        for b, i in enumerate(idx):
            last = len(self._obs[i]) - 1
            if self._terminal[i]:
                dones[b, last] = 1.0
            else:
                mask[b, last] = 0.0
        extra: list[Tensor | None] = [None, None, None]
        ids = (torch.tensor([self._sources[i] for i in idx], dtype=torch.long),
               torch.tensor([len(self._obs[i]) for i in idx], dtype=torch.long))
        if self.has_tables:
            table, valid = pad_sequences([self._tables[i] for i in idx])
            amask = np.repeat(valid[..., None], table.shape[-1], axis=-1)
            wait_term = np.zeros_like(valid)
            for b, i in enumerate(idx):
                last = len(self._obs[i]) - 1
                if self._at_event[i]:
                    wait_term[b, last] = 1.0
                else:
                    amask[b, last, 0] = 0.0
            extra = [torch.from_numpy(table), torch.from_numpy(amask),
                     torch.from_numpy(wait_term)]
        return EpisodeBatch(torch.from_numpy(obs), torch.from_numpy(actions),
                            torch.from_numpy(rewards), torch.from_numpy(dones),
                            torch.from_numpy(mask), *extra, *ids)

    def state_dict(self) -> dict[str, Any]:
        """Contents as plain tensors (for resuming a run; ``weights_only`` loadable)."""
        d = self.latent_dim + self.bt_dim

        def cat(parts: list[np.ndarray], empty: np.ndarray) -> Tensor:
            return torch.from_numpy(np.concatenate(parts) if parts else empty)

        return {
            "latent_dim": self.latent_dim, "bt_dim": self.bt_dim,
            "capacity_steps": self.capacity_steps,
            "lengths": torch.tensor([len(o) for o in self._obs], dtype=torch.long),
            "obs": cat(self._obs, np.zeros((0, d), np.float32)),
            "actions": cat(self._actions, np.zeros(0, np.int64)),
            "rewards": cat(self._rewards, np.zeros(0, np.float32)),
            "terminal": torch.tensor(self._terminal, dtype=torch.bool),
            "tables": (cat([t for t in self._tables if t is not None], np.zeros((0, 0), np.float32))
                       if self.has_tables else None),
            "at_event": torch.tensor(self._at_event, dtype=torch.bool),
            "sources": torch.tensor(self._sources, dtype=torch.long),
        }

    @classmethod
    def from_state_dict(cls, d: dict[str, Any]) -> EpisodeReplay:
        rep = cls(int(d["latent_dim"]), int(d["bt_dim"]), int(d["capacity_steps"]))
        bounds = np.cumsum([0, *d["lengths"].tolist()])
        obs, act, rew = d["obs"].numpy(), d["actions"].numpy(), d["rewards"].numpy()
        tables = d.get("tables")
        tables = None if tables is None else tables.numpy()
        at_event = d.get("at_event")
        at_event = ([False] * len(d["terminal"]) if at_event is None else at_event.tolist())
        sources = d.get("sources")
        sources = [-1] * len(d["terminal"]) if sources is None else sources.tolist()
        for e, term in enumerate(d["terminal"].tolist()):
            a, b = bounds[e], bounds[e + 1]
            rep._obs.append(obs[a:b].copy())
            rep._actions.append(act[a:b].copy())
            rep._rewards.append(rew[a:b].copy())
            rep._terminal.append(bool(term))
            rep._tables.append(None if tables is None else tables[a:b].copy())
            rep._at_event.append(bool(at_event[e]))
            rep._sources.append(int(sources[e]))
            rep._lengths.append(int(b - a))
            rep._n_steps += int(b - a)
        return rep

"""Deep recurrent Q-learning over VAE latents and the behavior tree's state (paper §3.3, eq. 2).

Episode convention (one phase of a session = one episode). Step ``t`` holds the observation
``o_t = [s_t, bt_t]`` (latent of the window ending at decision ``t`` and the tree's state vector),
the action ``a_t`` taken there and the reward ``r_t``. Rewards are sparse: ``r_t = 0`` except at
the last step, which is terminal (the robot acted, or the event came while waiting). Action 0 is
"wait to collect more data" by convention.

Targets (eq. 2): ``y_t = r_t + gamma * max_a' Q_target(sigma_{t+1}, a')`` for a non-terminal
step, ``y_t = r_t`` for the terminal one, where ``sigma_{t+1} = [o_0 .. o_{t+1}]`` is processed by
the target network's LSTM from the start of the episode. (The paper writes ``bt_i`` in the target;
we feed the tree state that belongs to step ``t+1``, which is what the online net sees there.)

Sampling: the replay holds whole episodes. A minibatch of "128 experiences" is built by drawing
episodes uniformly without replacement until they hold at least 128 steps, so every stored step
is equally likely to be in a batch (inclusion probability = that of its episode); the batch is
padded to its longest episode and the loss is the mean squared TD error over its valid steps. The
LSTM always starts from a zero state at the episode's first step, so no burn-in is needed.

All-action targets (``DRQNConfig.all_actions``, our departure from the paper, measured in
``benchmarks/learner_diagnosis.py``): the person's motion does not depend on the robot, so the
simulator knows what *every* action would have earned at every stored decision (the episode's
reward table). Each stored step then holds one eq. 2 experience per action: ``wait`` bootstraps
from ``max_a' Q_target(sigma_{t+1}, a')`` (terminal 0 at the phase's event), every proactive
action is terminal with its tabled reward. The loss is the mean squared TD error over all those
experiences. With only the taken action trained, the replay holds a few hundred box-phase item
choices at the informative decisions over a whole run and the Q-network never learns to read the
box type; with every action it does (see RESULTS.md).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hrc_sim.agents.checkpoint import (
    FORMAT_VERSION,
    load_checkpoint,
    rng_state_from_plain,
    rng_state_to_plain,
    save_checkpoint,
)
from hrc_sim.agents.errors import CheckpointError, ShapeError
from hrc_sim.agents.sequences import pad_sequences

WAIT = 0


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


class RecurrentQNet(nn.Module):
    """LSTM over [latent, bt] then 2 dense layers -> one Q-value per action."""

    def __init__(self, latent_dim: int, bt_dim: int, n_actions: int, hidden: int = 64,
                 dense: int = 64):
        super().__init__()
        self.obs_dim = latent_dim + bt_dim
        self.lstm = nn.LSTM(self.obs_dim, hidden, batch_first=True)
        self.head = nn.Sequential(nn.Linear(hidden, dense), nn.ReLU(), nn.Linear(dense, n_actions))

    def forward(
        self, obs: Tensor, state: tuple[Tensor, Tensor] | None = None
    ) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        """obs (B, T, latent+bt) -> (Q (B, T, n_actions), LSTM state (h, c))."""
        if obs.dim() != 3 or obs.shape[-1] != self.obs_dim:
            raise ShapeError(f"obs must be (B, T, {self.obs_dim}), got {tuple(obs.shape)}")
        h, state = self.lstm(obs, state)
        return self.head(h), state


def dqn_targets(target_q: Tensor, rewards: Tensor, dones: Tensor, gamma: float,
                online_q: Tensor | None = None) -> Tensor:
    """Eq. 2 targets for every step of padded episodes.

    Args:
        target_q: (B, T, A) target-network values along each episode: ``target_q[:, t]`` is
            ``Q_target(sigma_t, .)``.
        rewards: (B, T) rewards ``r_t``.
        dones: (B, T) 1.0 where step ``t`` is terminal.
        gamma: discount factor.
        online_q: (B, T, A) online-network values for Double DQN (van Hasselt et al. 2016):
            the next action is chosen by the online net and valued by the target net, which
            removes the max operator's upward bias. None = eq. 2 as written.

    Returns:
        (B, T) ``r_t + gamma * (1 - done_t) * max_a' target_q[:, t + 1, a']`` (or the Double
        DQN value); the last column cannot bootstrap and gets ``r_t`` (it must be terminal or
        masked out).
    """
    if online_q is None:
        next_v = target_q[:, 1:].max(dim=-1).values
    else:
        pick = online_q[:, 1:].argmax(dim=-1, keepdim=True)
        next_v = target_q[:, 1:].gather(-1, pick).squeeze(-1)
    next_v = torch.cat([next_v, torch.zeros_like(next_v[:, :1])], dim=1)
    return rewards + gamma * (1.0 - dones) * next_v


def all_action_targets(target_q: Tensor, table: Tensor, wait_terminal: Tensor, gamma: float,
                       online_q: Tensor | None = None) -> Tensor:
    """Eq. 2 targets for every action at every step: (B, T, A).

    Args:
        target_q: (B, T, A) target-network values along each episode.
        table: (B, T, A) what each action earns at each decision (the wait column is ignored).
        wait_terminal: (B, T) 1.0 where waiting ends the episode (the phase's event).
        gamma: discount factor.
        online_q: (B, T, A) online values for Double DQN targets of ``wait`` (None = eq. 2).

    Returns:
        ``y[..., 0] = gamma * (1 - wait_terminal) * max_a' target_q[:, t + 1, a']`` (the last
        column bootstraps from nothing: mask it or mark it terminal) and ``y[..., a] = table``
        for the proactive actions (they end the episode).
    """
    zero_r = torch.zeros_like(table[..., 0])
    wait_y = dqn_targets(target_q, zero_r, wait_terminal, gamma, online_q)
    return torch.cat([wait_y.unsqueeze(-1), table[..., 1:]], dim=-1)


def sequence_td_loss(q: Tensor, actions: Tensor, targets: Tensor, mask: Tensor,
                     kind: Literal["mse", "huber"] = "mse") -> Tensor:
    """Mean over valid steps of the squared (or Huber) TD error ``Q(sigma_t, a_t) - y_t``."""
    q_a = q.gather(-1, actions.unsqueeze(-1)).squeeze(-1)
    if kind == "mse":
        err = (q_a - targets).pow(2)
    elif kind == "huber":
        err = F.smooth_l1_loss(q_a, targets, reduction="none")
    else:
        raise ValueError(f"loss kind must be 'mse' or 'huber', not {kind!r}")
    return (err * mask).sum() / mask.sum().clamp_min(1.0)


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
        self._n_steps += t
        while self._n_steps > self.capacity_steps and len(self._obs) > 1:
            self._n_steps -= len(self._obs.pop(0))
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
        lengths = np.fromiter((len(self._obs[i]) for i in order), dtype=np.int64,
                              count=len(order))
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
            rep._n_steps += int(b - a)
        return rep


@dataclass
class EpsilonSchedule:
    """Exploration rate over training progress ``t`` (iterations or steps: the caller's unit).

    ``linear``: straight line from ``start`` to ``end`` over ``duration``;
    ``exponential``: geometric, ``start * (end / start) ** (t / duration)``; both hold ``end``
    afterwards.
    """

    start: float = 1.0
    end: float = 0.05
    duration: float = 50.0
    kind: Literal["linear", "exponential"] = "linear"

    def __post_init__(self) -> None:
        if not (0.0 <= self.end <= 1.0 and 0.0 <= self.start <= 1.0) or self.duration <= 0:
            raise ValueError("EpsilonSchedule: start/end must lie in [0, 1], duration > 0")
        if self.kind not in ("linear", "exponential"):
            raise ValueError(f"EpsilonSchedule: kind must be linear|exponential, not {self.kind!r}")
        if self.kind == "exponential" and (self.start <= 0 or self.end <= 0):
            raise ValueError("EpsilonSchedule: exponential decay needs start, end > 0")

    def __call__(self, t: float) -> float:
        f = min(max(t / self.duration, 0.0), 1.0)
        if self.kind == "linear":
            return self.start + f * (self.end - self.start)
        return self.start * math.exp(f * math.log(self.end / self.start))


@dataclass
class DRQNConfig:
    """Sizes and optimiser settings of a :class:`DRQNAgent` (plain data, saved in checkpoints)."""

    latent_dim: int = 16
    """Size of the VAE latent fed to the LSTM."""
    bt_dim: int = 4
    """Size of the behavior-tree state vector."""
    n_actions: int = 6
    """Number of actions; action 0 is wait."""
    hidden: int = 64
    """LSTM hidden size (the paper swept it)."""
    dense: int = 64
    """Width of the first of the two dense layers."""
    gamma: float = 0.99
    """Discount factor of eq. 2."""
    lr: float = 1e-3
    """Adam learning rate."""
    grad_clip: float = 10.0
    """Max global gradient norm (0 disables clipping)."""
    loss: str = "mse"
    """'mse' (eq. 2 as written) or 'huber'."""
    double: bool = False
    """Double DQN targets (online net picks the next action, target net values it)."""
    all_actions: bool = False
    """Train every action at every stored decision on its tabled outcome (see the module
    docstring); needs a replay whose episodes carry reward tables."""


class DRQNAgent:
    """Online and target recurrent Q-networks, an Adam optimiser and incremental acting.

    ``act`` keeps the LSTM state between calls within an episode: call :meth:`reset` at each
    episode's start, then pass the growing history; only the new steps are fed to the LSTM.
    """

    kind = "DRQNAgent"

    def __init__(self, cfg: DRQNConfig, seed: int = 0, device: str | torch.device = "cpu"):
        self.cfg = cfg
        self.device = torch.device(device)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.online = RecurrentQNet(cfg.latent_dim, cfg.bt_dim, cfg.n_actions, cfg.hidden,
                                        cfg.dense).to(self.device)
        self.target = RecurrentQNet(cfg.latent_dim, cfg.bt_dim, cfg.n_actions, cfg.hidden,
                                    cfg.dense).to(self.device)
        self.target.requires_grad_(False)
        self.sync_target()
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=cfg.lr)
        self.rng = np.random.default_rng(seed)
        """Generator for replay sampling when a caller passes none (saved in checkpoints)."""
        self.n_updates = 0
        self.reset()

    # -- acting ------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the LSTM state: call at the start of every episode."""
        self._state: tuple[Tensor, Tensor] | None = None
        self._seen = 0
        self._last_q: np.ndarray | None = None

    @torch.no_grad()
    def q_values(self, latents_so_far: np.ndarray, bt: np.ndarray) -> np.ndarray:
        """Q-values (n_actions,) at the latest step of the episode so far.

        Args:
            latents_so_far: (t, latent_dim), every latent since the episode began.
            bt: (bt_dim,) the current tree state (used for all steps not fed yet), or
                (t, bt_dim) aligned with ``latents_so_far``.
        """
        latents_so_far = np.asarray(latents_so_far, dtype=np.float32)
        t = len(latents_so_far)
        if t < self._seen:
            raise ShapeError(f"history shrank from {self._seen} to {t} steps: call reset() "
                             "at the start of each episode")
        if t == 0:
            raise ShapeError("q_values needs at least one latent")
        if t > self._seen:
            bt = np.asarray(bt, dtype=np.float32)
            new_bt = bt if bt.ndim == 1 else bt[self._seen:t]
            obs = make_observations(latents_so_far[self._seen:t], new_bt)
            x = torch.from_numpy(obs).unsqueeze(0).to(self.device)
            q, self._state = self.online(x, self._state)
            self._last_q = q[0, -1].cpu().numpy()
            self._seen = t
        assert self._last_q is not None
        return self._last_q.copy()

    def act(self, latents_so_far: np.ndarray, bt: np.ndarray, epsilon: float,
            rng: np.random.Generator) -> int:
        """Epsilon-greedy action at the latest step (ties go to the lowest index, i.e. wait).

        Always draws one uniform number from ``rng`` (and one integer when exploring), so runs
        with the same seed consume the generator identically.
        """
        q = self.q_values(latents_so_far, bt)
        if rng.random() < epsilon:
            return int(rng.integers(self.cfg.n_actions))
        return int(np.argmax(q))

    # -- learning ----------------------------------------------------------------------------
    def loss(self, batch: EpisodeBatch) -> Tensor:
        """Eq. 2 over a padded batch of episodes (mean over valid steps)."""
        return self.loss_and_q(batch)[0]

    def loss_and_q(self, batch: EpisodeBatch) -> tuple[Tensor, Tensor]:
        """(eq. 2 loss of :meth:`loss`, the online Q-values (B, T, A) it was computed from, with
        their graph), for an update that adds a term on the same Q-values."""
        batch = batch.to(self.device)
        q, _ = self.online(batch.obs)
        if self.cfg.all_actions:
            if batch.table is None or batch.action_mask is None or batch.wait_terminal is None:
                raise ShapeError("all_actions needs a replay whose episodes carry reward tables")
            with torch.no_grad():
                target_q, _ = self.target(batch.obs)
                y = all_action_targets(target_q, batch.table, batch.wait_terminal,
                                       self.cfg.gamma, q.detach() if self.cfg.double else None)
            if self.cfg.loss == "huber":
                err = F.smooth_l1_loss(q, y, reduction="none")
            else:
                err = (q - y).pow(2)
            m = batch.action_mask
            return (err * m).sum() / m.sum().clamp_min(1.0), q
        with torch.no_grad():
            target_q, _ = self.target(batch.obs)
            y = dqn_targets(target_q, batch.rewards, batch.dones, self.cfg.gamma,
                            q.detach() if self.cfg.double else None)
        return (sequence_td_loss(q, batch.actions, y, batch.mask,  # type: ignore[arg-type]
                                 self.cfg.loss), q)

    def update(self, batch: EpisodeBatch) -> float:
        """One Adam step on the eq. 2 loss of ``batch``; returns the loss before the step."""
        loss = self.loss(batch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.cfg.grad_clip > 0:
            nn.utils.clip_grad_norm_(self.online.parameters(), self.cfg.grad_clip)
        self.optimizer.step()
        self.n_updates += 1
        return float(loss.item())

    def sync_target(self) -> None:
        """Copy the online parameters into the target network (theta^- <- theta)."""
        self.target.load_state_dict(self.online.state_dict())

    # -- checkpoints -------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Config, both networks, optimiser, update count and sampling-RNG state: plain data."""
        return {"kind": self.kind, "format_version": FORMAT_VERSION, "config": asdict(self.cfg),
                "online": self.online.state_dict(), "target": self.target.state_dict(),
                "optimizer": self.optimizer.state_dict(), "n_updates": self.n_updates,
                "rng_state": rng_state_to_plain(self.rng)}

    def load_state_dict(self, d: dict[str, Any]) -> None:
        self.online.load_state_dict(d["online"])
        self.target.load_state_dict(d["target"])
        self.optimizer.load_state_dict(d["optimizer"])
        self.n_updates = int(d["n_updates"])
        self.rng.bit_generator.state = rng_state_from_plain(d["rng_state"])
        self.reset()

    def save(self, path: str) -> None:
        save_checkpoint(self.state_dict(), path)

    @classmethod
    def from_state_dict(cls, d: dict[str, Any], path: str = "<checkpoint>",
                        device: str | torch.device = "cpu") -> DRQNAgent:
        try:
            agent = cls(DRQNConfig(**d["config"]), device=device)
            agent.load_state_dict(d)
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            msg = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
            raise CheckpointError(f"{path}: does not match {cls.kind} ({msg})") from None
        return agent

    @classmethod
    def load(cls, path: str, device: str | torch.device = "cpu") -> DRQNAgent:
        return cls.from_state_dict(load_checkpoint(path, cls.kind), str(path), device)

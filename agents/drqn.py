"""The DRQN agent (paper §3.3): online and target Q-networks, Adam, incremental acting, the
epsilon schedule. Action 0 is "wait to collect more data".

All-action targets (``DRQNConfig.all_actions``, our departure from the paper): the person's motion
does not depend on the robot, so every stored decision carries what every action would have
earned (the episode's reward table); ``wait`` bootstraps from the target net, every proactive
action is terminal with its tabled reward, and the loss averages over all those experiences.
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
from hrc_sim.agents.qnet import RecurrentQNet, all_action_targets, dqn_targets, sequence_td_loss
from hrc_sim.agents.replay import EpisodeBatch, make_observations

WAIT = 0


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
    bt_dim: int = 10
    """Size of the behavior-tree state vector (hrc_sim.work.behavior.BT_DIM)."""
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

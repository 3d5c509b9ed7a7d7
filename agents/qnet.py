"""The recurrent Q-network and its eq. 2 targets and loss (paper §3.3).

``y_t = r_t + gamma * max_a' Q_target(sigma_{t+1}, a')`` for a non-terminal step and ``y_t = r_t``
for the terminal one, where the target network's LSTM reads ``sigma_{t+1} = [o_0 .. o_{t+1}]``
from the episode's start (a zero state: no burn-in). Where the paper writes ``bt_i`` we feed the
tree state of step ``t+1``, the one the online net sees there.
"""

from __future__ import annotations

from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hrc_sim.agents.errors import ShapeError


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

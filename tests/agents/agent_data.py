"""Shared inputs of the tests of ``hrc_sim.agents``: skeletons, smooth synthetic windows, a
constant Q-net and a tiny cue task a DRQN learns in a few hundred updates."""

from __future__ import annotations

import numpy as np
import torch

from hrc_sim.agents import DRQNAgent, DRQNConfig, EpisodeReplay, EpsilonSchedule, fit_iteration

# A 21-joint tree shaped like a Rokoko-style skeleton (hips = 0): spine/head, two arms, two legs.
SKELETON = (-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19)
TINY = (-1, 0, 1, 0, 3)  # 5 joints: hips, two 2-bone limbs
TINY_CFG = dict(parents=TINY, center=0, window=25, latent_dim=4, channels=(8, 8, 8, 8))


def synthetic_windows(m: int, parents=TINY, seed: int = 0) -> np.ndarray:
    """Smooth motions: each joint oscillates around a rest pose with a per-window phase."""
    rng = np.random.default_rng(seed)
    j = len(parents)
    rest = rng.normal(0, 0.3, (3, 1, j))
    t = np.linspace(0, 1, 25)[None, :, None]
    phase = rng.uniform(0, 2 * np.pi, (m, 1, 1, 1))
    amp = rng.uniform(0.05, 0.2, (m, 3, 1, j))
    x = rest[None] + amp * np.sin(2 * np.pi * t[None] + phase)
    return x.astype(np.float32)


def constant_net(net: torch.nn.Module, values) -> None:
    """Make a Q-net output ``values`` everywhere: zero all weights, set the last bias."""
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
        net.head[-1].bias.copy_(torch.tensor(values))


# A tiny POMDP: the right action (1 or 2) is revealed by latent[0] from step CUE on; acting at
# step t earns +-min(t_b, CAP) with t_b = (T - t) * DT; waiting to the end earns 0.
T, CUE, CAP, DT, LAT, BT = 8, 2, 4.0, 0.5, 4, 2


def cue_episode(agent, rng, eps):
    right = int(rng.integers(1, 3))
    lat = rng.normal(0, 0.1, (T, LAT)).astype(np.float32)
    lat[CUE:, 0] += 1.0 if right == 1 else -1.0
    bt = np.array([1.0, 0.0], np.float32)
    agent.reset()
    acts, r = [], 0.0
    for t in range(T):
        a = agent.act(lat[: t + 1], bt, eps, rng)
        acts.append(a)
        if a != 0:
            r = min((T - t) * DT, CAP) * (1 if a == right else -1)
            break
    rew = np.zeros(len(acts), np.float32)
    rew[-1] = r
    return lat[: len(acts)], bt, np.array(acts), rew, r


def train_cue_agent(seed: int, iters: int):
    rng = np.random.default_rng(seed)
    agent = DRQNAgent(DRQNConfig(latent_dim=LAT, bt_dim=BT, n_actions=3, hidden=16, dense=16,
                                 lr=3e-3), seed=seed)
    rep = EpisodeReplay(LAT, BT)
    sched = EpsilonSchedule(1.0, 0.05, duration=0.6 * iters)
    losses = []
    for it in range(iters):
        for _ in range(16):
            rep.add_episode(*cue_episode(agent, rng, sched(it))[:4])
        losses.append(fit_iteration(agent, rep, updates=12, batch_size=64, rng=rng))
    return agent, losses

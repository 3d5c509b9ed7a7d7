"""What ``python -m hrc_sim.train``'s Q-learning updates and reads: the learner (agent, replay,
rollout RNG, progress), both splits' latents, and the learner's part of the run's checkpoint."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from hrc_sim.app.config import TrainConfig

if TYPE_CHECKING:
    from hrc_sim.agents import BetaVAE, DRQNAgent, EpisodeReplay


@dataclass
class RunState:
    """What a checkpoint holds beyond the agent: progress, the curve and the RNG of rollouts."""

    iteration: int = 0
    curve: list[dict[str, float]] = field(default_factory=list)
    wall_s: float = 0.0
    costs: dict[str, float] = field(default_factory=dict)
    """Seconds and counts of the end-to-end parts (encoder updates, latent refreshes)."""


@dataclass
class Latents:
    """The episodes of both splits encoded by the run's VAE, and where the VAE came from."""

    train: list[np.ndarray]
    test: list[np.ndarray]
    vae_source: str
    vae_s: float
    vae: BetaVAE | None = None
    """The run's VAE (fine-tuned in place under ``--end-to-end``)."""
    train_win: list[np.ndarray] | None = None
    """Both splits' windows, kept to re-encode them (``--end-to-end`` only)."""
    test_win: list[np.ndarray] | None = None


@dataclass
class Learner:
    """What the Q-learning loop updates: the agent, its replay, the rollout RNG and progress."""

    agent: DRQNAgent
    replay: EpisodeReplay
    rng: np.random.Generator
    state: RunState


def new_learner(cfg: TrainConfig, checkpoint: dict[str, Any] | None = None,
                path: str = "<checkpoint>") -> Learner:
    """A fresh agent, replay and rollout RNG, or (``checkpoint``: a run's checkpoint read from
    ``path``) the ones it holds."""
    from hrc_sim.agents import DRQNAgent, DRQNConfig, EpisodeReplay
    from hrc_sim.agents.checkpoint import rng_state_from_plain
    from hrc_sim.work.behavior import BT_DIM
    from hrc_sim.work.task import N_ACTIONS

    agent = DRQNAgent(DRQNConfig(latent_dim=cfg.latent_dim, bt_dim=BT_DIM, n_actions=N_ACTIONS,
                                 hidden=cfg.lstm_hidden, gamma=cfg.gamma, lr=cfg.lr,
                                 loss=cfg.q_loss, double=cfg.double_dqn,
                                 all_actions=cfg.all_actions),
                      seed=cfg.seed)
    replay = EpisodeReplay(cfg.latent_dim, BT_DIM)
    rng = np.random.default_rng(cfg.seed + 1)
    state = RunState()
    if checkpoint is not None:
        ck = checkpoint
        agent = DRQNAgent.from_state_dict(ck["agent"], path)
        replay = EpisodeReplay.from_state_dict(ck["replay"])
        rng.bit_generator.state = rng_state_from_plain(ck["rng"])
        state = RunState(int(ck["iteration"]), json.loads(ck["curve"]), float(ck["wall_s"]),
                         json.loads(ck.get("costs", "{}")))
    return Learner(agent, replay, rng, state)


def learner_checkpoint(learner: Learner, iteration: int, wall_s: float) -> dict[str, Any]:
    """The learner's entries of the run's checkpoint after ``iteration`` iterations."""
    from hrc_sim.agents.checkpoint import rng_state_to_plain

    return {"agent": learner.agent.state_dict(), "replay": learner.replay.state_dict(),
            "rng": rng_state_to_plain(learner.rng), "iteration": iteration,
            "curve": json.dumps(learner.state.curve), "wall_s": wall_s,
            "costs": json.dumps(learner.state.costs)}

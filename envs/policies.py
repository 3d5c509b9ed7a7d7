"""Reference policies over precomputed episodes: reactive, random and oracle.

Each maps (episode, decision index, rng) to an action. ``reactive`` always waits (it scores 0 by
construction); ``random`` takes a uniformly random action at every decision (so it usually acts
early); ``oracle`` knows the truth and takes the right action at the first decision, an upper
bound on what any learner can save.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hrc_sim.envs.episodes import Episode
from hrc_sim.work.task import N_ACTIONS, WAIT, correct_action

EpisodePolicy = Callable[[Episode, int, np.random.Generator], int]


def reactive(ep: Episode, i: int, rng: np.random.Generator) -> int:
    """Always wait for the event."""
    return WAIT


def random_policy(ep: Episode, i: int, rng: np.random.Generator) -> int:
    """A uniformly random action at every decision."""
    return int(rng.integers(N_ACTIONS))


def oracle(ep: Episode, i: int, rng: np.random.Generator) -> int:
    """The right action at the first decision."""
    return correct_action(ep.kind, ep.truth)


POLICIES: dict[str, EpisodePolicy] = {"reactive": reactive, "random": random_policy,
                                      "oracle": oracle}


def run_episode(ep: Episode, policy: EpisodePolicy, rng: np.random.Generator) -> tuple[float, int,
                                                                                        int]:
    """Play one episode: (reward, decision index where it ended, action taken there)."""
    for i in range(ep.n_decisions):
        a = policy(ep, i, rng)
        if a != WAIT:
            return float(ep.rewards[i, a]), i, a
    return 0.0, ep.n_decisions - 1, WAIT

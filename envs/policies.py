"""Reference policies over precomputed episodes: reactive, random, oracle and best.

Each maps (episode, decision index, rng) to an action. ``reactive`` always waits (it scores 0 by
construction); ``random`` takes a uniformly random action at every decision (so it usually acts
early); ``oracle`` knows the truth and takes the right action at the first decision; ``best``
reads the episode's reward table and takes its best (decision, action) with no forecast contact,
an upper bound on what any learner can earn under that reward model (the oracle, where acting
first is never held up).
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


def best_choice(ep: Episode) -> tuple[int, int]:
    """The episode's highest-earning (decision, action) among those without a forecast contact
    (the first of ties); ``(last decision, wait)`` where none earns more than waiting."""
    earned = np.where(ep.contacts, -np.inf, ep.rewards) if ep.contacts is not None \
        else np.asarray(ep.rewards, dtype=float)
    i, a = np.unravel_index(int(np.argmax(earned)), earned.shape)
    if not earned[i, a] > 0.0:
        return ep.n_decisions - 1, WAIT
    return int(i), int(a)


def best(ep: Episode, i: int, rng: np.random.Generator) -> int:
    """The action of :func:`best_choice` at its decision, wait before it."""
    at, action = best_choice(ep)
    return action if i == at else WAIT


POLICIES: dict[str, EpisodePolicy] = {"reactive": reactive, "random": random_policy,
                                      "oracle": oracle, "best": best}


def run_episode(ep: Episode, policy: EpisodePolicy, rng: np.random.Generator) -> tuple[float, int,
                                                                                        int]:
    """Play one episode: (reward, decision index where it ended, action taken there)."""
    for i in range(ep.n_decisions):
        a = policy(ep, i, rng)
        if a != WAIT:
            return float(ep.rewards[i, a]), i, a
    return 0.0, ep.n_decisions - 1, WAIT

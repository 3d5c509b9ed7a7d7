"""hrc_sim.envs.policies: the reactive, oracle and random policies against the table."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.envs.policies import oracle, random_policy, reactive, run_episode
from hrc_sim.work.task import correct_action
from hrc_sim.work.timing import FixedTableReward


def test_reactive_scores_zero_and_oracle_the_caps(env):
    rng = np.random.default_rng(0)
    fixed = FixedTableReward()
    total_oracle = 0.0
    for ep in env.episodes:
        assert run_episode(ep, reactive, rng)[0] == 0.0
        total_oracle += run_episode(ep, oracle, rng)[0]
    expected = sum(min(ep.t_b[0], fixed.cap(ep.kind, ep.truth, correct_action(ep.kind,
                                                                              ep.truth))[1])
                   for ep in env.episodes)
    assert total_oracle == pytest.approx(expected)
    assert total_oracle == pytest.approx(2 * (4.0 + 3.5 + 4.5))


def test_random_policy_is_worse_than_oracle(env):
    rng = np.random.default_rng(1)
    rand = np.mean([run_episode(ep, random_policy, rng)[0] for ep in env.episodes * 20])
    orc = np.mean([run_episode(ep, oracle, rng)[0] for ep in env.episodes])
    assert rand < orc - 2.0


def test_best_takes_the_best_decision_and_action_without_a_forecast_contact(env):
    """On the fixed table (no forecast) ``best`` earns the table's maximum, the oracle's; where
    the forecast marks that entry a contact it takes the next best; where nothing earns more
    than waiting it waits."""
    from dataclasses import replace

    from hrc_sim.envs.policies import best, best_choice
    from hrc_sim.work.task import WAIT

    rng = np.random.default_rng(0)
    for ep in env.episodes:
        assert run_episode(ep, best, rng)[0] == pytest.approx(float(ep.rewards.max()))
        assert run_episode(ep, best, rng)[0] == pytest.approx(run_episode(ep, oracle, rng)[0])
    ep = env.episodes[0]
    i, a = best_choice(ep)
    marked = np.zeros(ep.rewards.shape, dtype=bool)
    marked[i, a] = True
    second = np.sort(np.where(marked, -np.inf, ep.rewards), axis=None)[-1]
    reward, at, action = run_episode(replace(ep, contacts=marked), best, rng)
    assert reward == pytest.approx(float(second)) and (at, action) != (i, a)
    losing = replace(ep, rewards=np.minimum(ep.rewards, 0.0) - 1.0 * (ep.rewards != 0))
    assert best_choice(losing) == (ep.n_decisions - 1, WAIT)
    assert run_episode(losing, best, rng) == (0.0, ep.n_decisions - 1, WAIT)

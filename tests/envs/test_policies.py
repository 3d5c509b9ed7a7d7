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

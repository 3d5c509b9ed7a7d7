"""Tests of the rollouts over precomputed Q-values (``hrc_sim.pipeline``)."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.app.pipeline import epsilon_greedy_walk, greedy_choice


def _q(best: list[int], n_actions: int = 6) -> np.ndarray:
    q = np.zeros((len(best), n_actions))
    q[np.arange(len(best)), best] = 1.0
    return q


def test_greedy_choice_acts_at_the_first_non_wait_best_or_waits_through():
    assert greedy_choice(_q([0, 0, 3, 1])) == (2, 3)
    assert greedy_choice(_q([0, 0, 0])) == (2, 0)
    assert greedy_choice(np.zeros((4, 6))) == (3, 0)  # ties go to wait


def test_zero_epsilon_walk_is_the_greedy_rollout():
    rng = np.random.default_rng(0)
    q = _q([0, 0, 0, 5, 2])
    assert epsilon_greedy_walk(q, 0.0, rng) == greedy_choice(q)
    assert epsilon_greedy_walk(q, 0.0, rng, explore_act=0.05) == (3, 5)


@pytest.mark.parametrize("explore_act", [0.05, 0.2, 5 / 6])
def test_exploratory_stopping_time_is_geometric(explore_act):
    """At epsilon 1 each decision acts with probability explore_act: the first action falls at
    a geometric decision index (mean (1 - p) / p) and is uniform over the non-wait actions."""
    rng = np.random.default_rng(1)
    q = _q([0] * 2000)
    walks = [epsilon_greedy_walk(q, 1.0, rng, explore_act) for _ in range(4000)]
    idx = np.array([i for i, _ in walks])
    acts = np.array([a for _, a in walks])
    mean = (1 - explore_act) / explore_act
    assert idx.mean() == pytest.approx(mean, rel=0.06, abs=0.02)
    assert set(np.unique(acts)) == {1, 2, 3, 4, 5}
    counts = np.bincount(acts, minlength=6)[1:]
    assert counts.min() > 0.8 * len(walks) / 5


def test_exploration_waits_past_a_greedy_action_only_when_it_waits():
    """With epsilon 0.5 and the greedy action at decision 0, the walk gets past it only through
    an exploratory wait: P = epsilon * (1 - explore_act)."""
    rng = np.random.default_rng(2)
    q = _q([4] * 50)
    eps, p = 0.5, 0.1
    walks = [epsilon_greedy_walk(q, eps, rng, p) for _ in range(4000)]
    past_first = np.mean([i > 0 for i, _ in walks])
    assert past_first == pytest.approx(eps * (1 - p), abs=0.03)


def test_q_values_in_length_sorted_batches_equal_one_pass_per_episode():
    """Batching episodes of similar length (and padding each batch to its own longest) leaves
    every episode's Q-values as its own pass gives them, in the caller's order."""
    import torch

    from hrc_sim.agents.qnet import RecurrentQNet
    from hrc_sim.app.pipeline import episode_q_values

    torch.manual_seed(0)
    net = RecurrentQNet(latent_dim=4, bt_dim=2, n_actions=6, hidden=8, dense=8)
    rng = np.random.default_rng(4)
    lengths = [9, 3, 17, 3, 12, 1, 30]
    lat = [rng.standard_normal((n, 4)).astype(np.float32) for n in lengths]
    bts = [rng.standard_normal((n, 2)).astype(np.float32) for n in lengths]
    batched = episode_q_values(net, lat, bts, chunk=3)
    assert [len(q) for q in batched] == lengths
    for q, la, bt in zip(batched, lat, bts, strict=True):
        alone = episode_q_values(net, [la], [bt])[0]
        np.testing.assert_allclose(q, alone, rtol=0, atol=1e-6)

"""The replay of whole episodes of ``hrc_sim.agents.replay``: sampling, masks, eviction."""

from __future__ import annotations

import numpy as np
import torch

from hrc_sim.agents import EpisodeReplay

torch.set_num_threads(1)


def test_replay_samples_whole_episodes_with_correct_masks():
    rep = EpisodeReplay(latent_dim=2, bt_dim=1, capacity_steps=1000)
    lengths = [3, 7, 1, 5, 4, 6]
    for e, n in enumerate(lengths):
        lat = np.stack([np.full(n, e), np.arange(n)], axis=1)
        rew = np.zeros(n)
        rew[-1] = e
        rep.add_episode(lat, np.full((n, 1), 0.5), np.ones(n), rew, terminal=e != 3)
    assert len(rep) == 6 and rep.n_steps == sum(lengths)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(30):
        b = rep.sample(rng, batch_steps=10)
        ids = b.obs[:, 0, 0].long().tolist()
        assert len(set(ids)) == len(ids)  # without replacement within a batch
        real = [lengths[i] for i in ids]
        assert sum(real) >= 10 and sum(real[:-1]) < 10  # stop as soon as 128-style quota is met
        for row, e in enumerate(ids):
            n = lengths[e]
            np.testing.assert_array_equal(b.obs[row, :n, 0].numpy(), e)  # one episode per row
            np.testing.assert_array_equal(b.obs[row, :n, 1].numpy(), np.arange(n))  # from t=0
            assert b.obs[row, n:].abs().sum() == 0
            want_mask = np.r_[np.ones(n), np.zeros(b.obs.shape[1] - n)]
            if e == 3:  # truncated: last step cannot bootstrap and is left out
                want_mask[n - 1] = 0
            np.testing.assert_array_equal(b.mask[row].numpy(), want_mask)
            assert b.dones[row].sum() == (0 if e == 3 else 1)
            assert b.rewards[row, n - 1] == e and b.rewards[row].sum() == e
        seen.update(ids)
    assert seen == set(range(6))
    back = EpisodeReplay.from_state_dict(rep.state_dict())
    b1, b2 = rep.sample(np.random.default_rng(5), 12), back.sample(np.random.default_rng(5), 12)
    for f in ("obs", "actions", "rewards", "dones", "mask"):
        torch.testing.assert_close(getattr(b1, f), getattr(b2, f))
    small = EpisodeReplay(2, 1, capacity_steps=10)
    for n in (4, 4, 4):
        small.add_episode(np.zeros((n, 2)), np.zeros(1), np.zeros(n), np.zeros(n))
    assert len(small) == 2 and small.n_steps == 8  # oldest episode evicted


def test_replay_quota_counts_the_episodes_left_after_eviction():
    """The batch quota reads each stored episode's own length, also once older ones are gone:
    the 3-step episode first needs the 5-step one too to reach 5 steps, the 5-step one alone
    does."""
    rep = EpisodeReplay(latent_dim=1, bt_dim=1, capacity_steps=8)
    for n in (4, 3, 5):  # the 4-step episode is evicted by the 5-step one
        rep.add_episode(np.full((n, 1), n), np.zeros(1), np.zeros(n), np.zeros(n))
    assert len(rep) == 2 and rep.n_steps == 8
    rng = np.random.default_rng(3)
    firsts = set()
    for _ in range(20):
        b = rep.sample(rng, batch_steps=5)
        first = int(b.obs[0, 0, 0])
        firsts.add(first)
        assert len(b.obs) == (2 if first == 3 else 1)
    assert firsts == {3, 5}

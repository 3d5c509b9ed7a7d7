"""The reusable loops of ``hrc_sim.agents.training``: VAE pretraining, encoding, DQN iterations."""

from __future__ import annotations

import numpy as np
import torch

from hrc_sim.agents import (
    DRQNAgent,
    DRQNConfig,
    EpisodeReplay,
    VAEConfig,
    VAETrainConfig,
    encode_windows,
    fit_iteration,
    pretrain_vae,
)
from tests.agents.agent_data import TINY_CFG, synthetic_windows

torch.set_num_threads(1)


def test_pretrain_and_encode_are_seeded_and_batch_invariant():
    w = synthetic_windows(40)
    tc = VAETrainConfig(epochs=1, batch_size=16)
    a = pretrain_vae(w, VAEConfig(**TINY_CFG), tc, seed=3, progress=False)
    b = pretrain_vae(w, VAEConfig(**TINY_CFG), tc, seed=3, progress=False)
    c = pretrain_vae(w, VAEConfig(**TINY_CFG), tc, seed=4, progress=False)
    za, zb, zc = (encode_windows(v, w) for v in (a, b, c))
    assert za.shape == (40, 4) and za.dtype == np.float32
    np.testing.assert_array_equal(za, zb)  # same seed: bit-identical
    assert not np.allclose(za, zc)
    np.testing.assert_allclose(encode_windows(a, w, batch_size=7), za, atol=1e-5)


def test_fit_iteration_syncs_the_target_every_k_updates():
    agent = DRQNAgent(DRQNConfig(latent_dim=2, bt_dim=1, n_actions=3, hidden=4, dense=4))
    rep = EpisodeReplay(2, 1)
    rep.add_episode(np.zeros((3, 2)), np.zeros((3, 1)), [0, 0, 2], [0.0, 0.0, 2.0])
    syncs = []
    original = agent.sync_target
    agent.sync_target = lambda: (syncs.append(agent.n_updates), original())[1]
    fit_iteration(agent, rep, updates=10, batch_size=4, sync_every=4)
    assert syncs == [0, 4, 8]
    syncs.clear()
    fit_iteration(agent, rep, updates=10, batch_size=4)
    assert syncs == [10]
    # the target holds the parameters the iteration started from, not the updated ones
    pairs = zip(agent.online.state_dict().values(), agent.target.state_dict().values(),
                strict=True)
    assert not all(torch.equal(a, b) for a, b in pairs)

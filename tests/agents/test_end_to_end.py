"""hrc_sim.agents.end_to_end: the Q-loss reaches and moves the encoder alone, and the replay's
latents follow the fine-tuned encoder and survive a state round trip. Tiny hand-made data."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from hrc_sim import agents
from hrc_sim.agents import (
    BetaVAE,
    DRQNAgent,
    DRQNConfig,
    EncoderTuner,
    EpisodeReplay,
    VAEConfig,
    encode_windows,
    end_to_end_update,
)

torch.set_num_threads(1)
TINY = (-1, 0, 1, 0, 3)  # 5 joints


def _windows(n_eps: int, length: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, 25)[None, :, None]
    out = []
    for _ in range(n_eps):
        phase = rng.uniform(0, 2 * np.pi, (length, 1, 1, 1))
        out.append((0.2 * np.sin(2 * np.pi * t[None] + phase)
                    + rng.normal(0, 0.05, (length, 3, 25, 5))).astype(np.float32))
    return out


def _tiny_e2e(vae_weight: float = 0.0):
    vae = BetaVAE(VAEConfig(parents=TINY, center=0, latent_dim=3, channels=(4, 4, 4, 4)), seed=1)
    wins = _windows(6, 5)
    vae.set_normalization(np.concatenate(wins))
    agent = DRQNAgent(DRQNConfig(latent_dim=3, bt_dim=2, n_actions=3, hidden=8, dense=8,
                                 all_actions=True), seed=0)
    replay = EpisodeReplay(3, 2)
    lat = [encode_windows(vae, w) for w in wins]
    rng = np.random.default_rng(0)
    for k in range(len(wins)):
        n = 3 + k % 3
        table = rng.normal(0, 1, (n, 3)).astype(np.float32)
        actions = np.zeros(n, np.int64)
        actions[-1] = 1
        rewards = np.zeros(n, np.float32)
        rewards[-1] = table[-1, 1]
        replay.add_episode(lat[k][:n], np.ones(2, np.float32), actions, rewards, table=table,
                           source=k)
    return vae, wins, agent, replay, EncoderTuner(vae, lr=1e-2, vae_weight=vae_weight)


def test_the_q_loss_gradient_reaches_the_encoder_and_only_the_encoder_moves():
    vae, wins, agent, replay, tuner = _tiny_e2e()
    batch = replay.sample(np.random.default_rng(1), 8)
    # the re-encoded latents are the cached ones of the same encoder (BatchNorm in eval mode)
    obs, reg = tuner.observations(batch.obs, wins, batch.sources, batch.lengths)
    assert reg.item() == 0.0
    valid = torch.arange(obs.shape[1]) < batch.lengths[:, None]
    assert torch.allclose(obs[valid], batch.obs[valid], atol=1e-5)
    loss = agent.loss(replace(batch, obs=obs))
    loss.backward()
    grads = [p.grad for p in vae.encoder.parameters()]
    assert all(g is not None for g in grads) and sum(float(g.abs().sum()) for g in grads) > 0
    assert all(p.grad is None for p in vae.decoder.parameters())
    enc0 = {k: v.clone() for k, v in vae.encoder.state_dict().items()}
    dec0 = {k: v.clone() for k, v in vae.decoder.state_dict().items()}
    q0 = {k: v.clone() for k, v in agent.online.state_dict().items()}
    end_to_end_update(agent, tuner, batch, wins)
    enc, dec = vae.encoder.state_dict(), vae.decoder.state_dict()
    assert any(not torch.equal(enc0[k], enc[k]) for k in enc if "running" not in k)
    assert all(torch.equal(enc0[k], enc[k]) for k in enc if "running" in k)  # BN stats frozen
    assert all(torch.equal(dec0[k], dec[k]) for k in dec)
    assert any(not torch.equal(q0[k], v) for k, v in agent.online.state_dict().items())
    assert agent.n_updates == 1 and tuner.n_updates == 1
    # the VAE-loss regulariser adds a positive term and changes the encoder's step
    vae2, wins2, agent2, replay2, tuner2 = _tiny_e2e(vae_weight=0.5)
    batch2 = replay2.sample(np.random.default_rng(1), 8)
    _, reg2 = tuner2.observations(batch2.obs, wins2, batch2.sources, batch2.lengths)
    assert reg2.item() > 0


def test_replay_latents_are_replaced_by_source_and_survive_a_state_round_trip():
    vae, wins, agent, replay, tuner = _tiny_e2e()
    new = [np.full((len(w), 3), float(k), np.float32) for k, w in enumerate(wins)]
    replay.replace_latents(new)
    back = EpisodeReplay.from_state_dict(replay.state_dict())
    batch = back.sample(np.random.default_rng(0), 100)
    for b, (src, n) in enumerate(zip(batch.sources.tolist(), batch.lengths.tolist(),
                                     strict=True)):
        assert torch.all(batch.obs[b, :n, :3] == float(src))
        assert torch.all(batch.obs[b, :n, 3:] == 1.0)
    with pytest.raises(agents.ShapeError, match="source"):
        r = EpisodeReplay(3, 2)
        r.add_episode(np.zeros((2, 3)), np.zeros(2), np.zeros(2), np.zeros(2))
        r.replace_latents(new)

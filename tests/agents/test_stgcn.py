"""The ST-GCN blocks and the beta-VAE of ``hrc_sim.agents.stgcn``: real (tiny) networks."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_sim.agents import (
    BetaVAE,
    ShapeError,
    STGCNBlock,
    VAEConfig,
    spatial_adjacency,
    window_from_frames,
)
from tests.agents.agent_data import SKELETON, TINY, TINY_CFG, synthetic_windows

torch.set_num_threads(1)


def test_stgcn_shapes_are_generic_in_joints_and_strides():
    adj = torch.from_numpy(spatial_adjacency(SKELETON, 0))
    blk = STGCNBlock(3, 16, adj, temporal_kernel=3, stride=2)
    assert blk(torch.randn(2, 3, 25, 21)).shape == (2, 16, 13, 21)
    for parents in (SKELETON, TINY):
        vae = BetaVAE(VAEConfig(parents=parents, center=0, latent_dim=7)).eval()
        x = torch.randn(3, 3, 25, len(parents))
        mu, logvar = vae.encode(x)
        assert mu.shape == logvar.shape == (3, 7)
        assert vae.decode(mu).shape == x.shape
    vae = BetaVAE(VAEConfig(**{**TINY_CFG, "strides": (2, 2, 2, 1)}))
    assert vae.decode(torch.zeros(1, 4)).shape == (1, 3, 25, 5)
    with pytest.raises(ShapeError, match=r"windows must be \(B, 3, 25, 5\)"):
        vae.encode(torch.zeros(2, 3, 24, 5))


def test_window_from_frames_layout_and_centering():
    frames = np.arange(25 * 5 * 3, dtype=np.float32).reshape(25, 5, 3)
    w = window_from_frames(frames)
    assert w.shape == (3, 25, 5) and w[2, 4, 1] == frames[4, 1, 2]
    c = window_from_frames(frames, center=0)
    assert c[0, 0, 0] == 0 and c[1, 0, 0] == 0 and c[2, 0, 0] == frames[0, 0, 2]


def test_vae_adam_steps_lower_the_loss_on_a_fixed_batch():
    torch.manual_seed(0)
    x = torch.from_numpy(synthetic_windows(32))
    vae = BetaVAE(VAEConfig(**TINY_CFG), seed=0)
    vae.set_normalization(x)
    opt = torch.optim.Adam(vae.parameters(), lr=3e-3)

    def fixed_noise_loss() -> float:
        return vae.loss(x, torch.Generator().manual_seed(123))[0].item()

    before = fixed_noise_loss()
    gen = torch.Generator().manual_seed(0)
    losses = []
    for _ in range(12):
        total, recon, kl = vae.loss(x, gen)
        assert total.item() == pytest.approx(recon.item() + vae.cfg.beta * kl.item(), rel=1e-5)
        opt.zero_grad()
        total.backward()
        opt.step()
        losses.append(total.item())
    assert np.mean(losses[-4:]) < 0.8 * np.mean(losses[:4])
    assert fixed_noise_loss() < 0.8 * before

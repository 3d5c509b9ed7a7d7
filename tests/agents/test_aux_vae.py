"""The VAE with an auxiliary activity classifier of ``hrc_sim.agents.aux_vae``."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_sim.agents import AuxBetaVAE, ShapeError, VAEConfig, VAETrainConfig, pretrain_vae
from tests.agents.agent_data import TINY_CFG, synthetic_windows

torch.set_num_threads(1)


def test_aux_vae_learns_the_activity_labels():
    w = synthetic_windows(64)
    labels = (w[:, 0, 0, 1] > np.median(w[:, 0, 0, 1])).astype(np.int64)  # a readable class
    labels[::8] = -1  # some windows unlabelled
    tc = VAETrainConfig(epochs=0, aux_weight=5.0)
    vae = pretrain_vae(w, VAEConfig(**TINY_CFG), tc, labels=labels, progress=False)
    assert isinstance(vae, AuxBetaVAE) and vae.n_classes == 2
    x, y = torch.from_numpy(w), torch.from_numpy(labels)
    opt = torch.optim.Adam(vae.parameters(), lr=3e-3)
    vae.train()
    aux_first = None
    for _ in range(25):
        total, recon, kl, aux = vae.loss_with_labels(x, y, torch.Generator().manual_seed(0))
        assert total.item() == pytest.approx(recon.item() + kl.item() + 5.0 * aux.item(),
                                             rel=1e-4)
        aux_first = aux.item() if aux_first is None else aux_first
        opt.zero_grad()
        total.backward()
        opt.step()
    assert aux.item() < 0.5 * aux_first
    with pytest.raises(ShapeError, match="needs labels"):
        pretrain_vae(w, VAEConfig(**TINY_CFG), tc, progress=False)

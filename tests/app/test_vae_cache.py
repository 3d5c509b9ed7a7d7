"""hrc_sim.app.vae_cache: the VAE cache's key names torch and its CPU kernels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from hrc_sim.agents.stgcn import VAEConfig
from hrc_sim.agents.training import VAETrainConfig
from hrc_sim.app.vae_cache import vae_cache_path


def test_vae_key_names_torch_and_its_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    windows = np.zeros((4, 25, 21, 3), dtype=np.float32)

    def key() -> Path:
        return vae_cache_path(windows, None, VAEConfig(parents=(-1, 0), center=0), VAETrainConfig(),
                              0, 1)

    base = key()
    assert key() == base
    other = "not-" + torch.backends.cpu.get_cpu_capability()  # other kernels than this CPU's
    monkeypatch.setattr(torch.backends.cpu, "get_cpu_capability", lambda: other)
    kernels = key()
    monkeypatch.setattr(torch, "__version__", "0.0.1")
    assert len({base, kernels, key()}) == 3

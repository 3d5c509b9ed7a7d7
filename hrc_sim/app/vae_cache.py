"""The VAE of a training run: pretrained, or reused from the cache of VAEs pretrained before.

A sweep over LSTM sizes or reward models trains many runs on the same windows with the same VAE
settings and seed; the cache (``$HRC_SIM_CACHE/vae``) pretrains that VAE once.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.app.config import TrainConfig
from hrc_sim.util.cli import advance, progress_bar

VAE_CACHE_VERSION = 1
"""Bump when the VAE's architecture or pretraining changes, so that old cache entries miss."""


def vae_cache_path(windows: np.ndarray, labels: np.ndarray | None, model_cfg: Any,
                   train_cfg: Any, seed: int, threads: int) -> Path:
    """Where the VAE pretrained on exactly these windows (and labels) with these settings,
    seed, torch thread count, version and CPU kernels (AVX2, AVX512, ...) is cached:
    ``$HRC_SIM_CACHE/vae/<hash>.pt``.

    The key hashes the training windows' bytes themselves, so a changed data set, generator or
    window extraction cannot hit an entry made from other data. The thread count is part of
    the key because it changes the order of float sums, hence the VAE's bits, and so do the
    kernels: without them the same command would give different results depending on which
    run filled the cache.
    """
    import hashlib

    from hrc_sim.human.mocap.dataset import cache_root

    h = hashlib.blake2b(digest_size=16)
    import torch

    h.update(json.dumps({"version": VAE_CACHE_VERSION, "seed": seed, "threads": threads,
                         "torch": torch.__version__,
                         "kernels": torch.backends.cpu.get_cpu_capability(),
                         "model": asdict(model_cfg),
                         "train": asdict(train_cfg), "shape": list(windows.shape)},
                        sort_keys=True).encode())
    h.update(np.ascontiguousarray(windows).data)
    if labels is not None:
        h.update(np.ascontiguousarray(labels, dtype=np.int64).data)
    return cache_root() / "vae" / f"{h.hexdigest()}.pt"


def cached_or_pretrained_vae(windows: np.ndarray, labels: np.ndarray | None, model_cfg: Any,
                              train_cfg: Any, cfg: TrainConfig) -> tuple[Any, str]:
    """The VAE from the cache (``--vae-cache``) or freshly pretrained (and then cached), with
    where it came from: "cache" or "pretrained"."""
    from hrc_sim.agents import load_vae, pretrain_vae

    cached = (vae_cache_path(windows, labels, model_cfg, train_cfg, cfg.seed, cfg.threads)
              if cfg.vae_cache else None)
    if cached is not None and cached.is_file():
        try:
            return load_vae(str(cached)), "cache"
        except ValueError:  # a damaged cache entry: pretrain again
            cached.unlink(missing_ok=True)
    with progress_bar(train_cfg.epochs, "pretraining the VAE", "epoch", cfg.progress,
                      delay=0.0) as bar:
        vae = pretrain_vae(windows, model_cfg, train_cfg, seed=cfg.seed, labels=labels,
                           progress=advance(bar))
    if cached is not None:
        try:
            cached.parent.mkdir(parents=True, exist_ok=True)
            vae.save(str(cached))
        except OSError:
            pass  # a cache that cannot be written only costs the pretraining next time
    return vae, "pretrained"

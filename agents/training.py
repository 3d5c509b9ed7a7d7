"""Reusable training loops: VAE pretraining, window encoding, DQN iterations, classifier fitting.

These are the building blocks the trainer CLI composes; each is seeded and deterministic on CPU
(same inputs and seed -> bit-identical results).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch

from hrc_sim.agents.aux_vae import AuxBetaVAE
from hrc_sim.agents.drqn import DRQNAgent
from hrc_sim.agents.end_to_end import EncoderTuner
from hrc_sim.agents.errors import ShapeError
from hrc_sim.agents.replay import EpisodeReplay
from hrc_sim.agents.stgcn import BetaVAE, VAEConfig
from hrc_sim.agents.supervised import LabelledEpisodes, SupervisedPolicyNet, supervised_loss

ProgressFn = Callable[[int, int, dict[str, float]], None]


@dataclass
class VAETrainConfig:
    """Optimisation settings of :func:`pretrain_vae`."""

    epochs: int = 5
    """Passes over the training windows."""
    batch_size: int = 256
    """Windows per Adam step."""
    lr: float = 1e-3
    """Adam learning rate."""
    max_windows: int = 0
    """Use at most this many windows, drawn at random (0 = all)."""
    aux_weight: float = 0.0
    """Weight of the auxiliary activity-classification loss (paper Fig. 5); needs labels."""
    aux_hidden: int = 64
    """Width of the auxiliary classifier's hidden dense layer."""


class _Printer:
    """A one-line progress report on stderr (``agents`` keeps to torch/numpy/gymnasium)."""

    def __init__(self, label: str):
        self.label, self.t0 = label, time.perf_counter()

    def __call__(self, step: int, total: int, metrics: dict[str, float]) -> None:
        vals = "  ".join(f"{k} {v:.4g}" for k, v in metrics.items())
        end = "\n" if step == total else ""
        sys.stderr.write(f"\r{self.label} {step}/{total}  {vals}  "
                         f"[{time.perf_counter() - self.t0:.1f} s]{end}")
        sys.stderr.flush()


def _progress_fn(progress: bool | ProgressFn, label: str) -> ProgressFn | None:
    if callable(progress):
        return progress
    return _Printer(label) if progress else None


def pretrain_vae(
    windows: np.ndarray,
    model_cfg: VAEConfig,
    train_cfg: VAETrainConfig | None = None,
    seed: int = 0,
    labels: np.ndarray | None = None,
    progress: bool | ProgressFn = True,
) -> BetaVAE:
    """Train a beta-VAE (or, with ``train_cfg.aux_weight > 0`` and labels, an
    :class:`AuxBetaVAE`) on windows (M, 3, N, J) in metres; returns it in eval mode.

    Args:
        windows: training windows, float32 (M, 3, N, J).
        model_cfg: architecture.
        train_cfg: optimisation settings (defaults when None).
        seed: seeds the initialisation, the shuffling and the reparameterisation noise.
        labels: (M,) int activity labels (-1 = unlabelled) for the auxiliary loss.
        progress: True for a progress line on stderr, a callback ``(epoch, epochs, metrics)``,
            or False.
    """
    tc = train_cfg or VAETrainConfig()
    x_all = np.asarray(windows, dtype=np.float32)
    rng = np.random.default_rng(seed)
    if tc.max_windows and len(x_all) > tc.max_windows:
        keep = np.sort(rng.choice(len(x_all), tc.max_windows, replace=False))
        x_all = x_all[keep]
        labels = None if labels is None else np.asarray(labels)[keep]
    use_aux = tc.aux_weight > 0
    if use_aux:
        if labels is None:
            raise ShapeError("pretrain_vae: aux_weight > 0 needs labels")
        y_all = np.asarray(labels, dtype=np.int64).reshape(-1)
        if len(y_all) != len(x_all):
            raise ShapeError(f"labels ({len(y_all)}) and windows ({len(x_all)}) differ in count")
        n_classes = int(y_all.max()) + 1
        vae: BetaVAE = AuxBetaVAE(model_cfg, n_classes, tc.aux_weight, tc.aux_hidden, seed)
    else:
        vae = BetaVAE(model_cfg, seed)
    vae.set_normalization(x_all)
    x_t = torch.from_numpy(x_all)
    y_t = torch.from_numpy(y_all) if use_aux else None
    opt = torch.optim.Adam(vae.parameters(), lr=tc.lr)
    gen = torch.Generator().manual_seed(seed)
    report = _progress_fn(progress, "vae epoch")
    vae.train()
    for epoch in range(1, tc.epochs + 1):
        order = torch.from_numpy(rng.permutation(len(x_t)))
        sums = {"loss": 0.0, "recon": 0.0, "kl": 0.0}
        n = 0
        for start in range(0, len(order), tc.batch_size):
            idx = order[start:start + tc.batch_size]
            if len(idx) < 2:  # BatchNorm needs two samples
                continue
            if y_t is not None:
                total, recon, kl, _aux = vae.loss_with_labels(x_t[idx], y_t[idx], gen)
            else:
                total, recon, kl = vae.loss(x_t[idx], gen)
            opt.zero_grad(set_to_none=True)
            total.backward()
            opt.step()
            w = len(idx)
            sums["loss"] += total.item() * w
            sums["recon"] += recon.item() * w
            sums["kl"] += kl.item() * w
            n += w
        if report is not None:
            report(epoch, tc.epochs, {k: v / max(n, 1) for k, v in sums.items()})
    vae.eval()
    return vae


@torch.no_grad()
def encode_windows(vae: BetaVAE, windows: np.ndarray, batch_size: int = 256) -> np.ndarray:
    """Latent means of windows (M, 3, N, J) -> float32 (M, latent_dim), batched, in eval mode.

    The VAE's training/eval mode is restored afterwards.
    """
    x = np.asarray(windows, dtype=np.float32)
    was_training = vae.training
    vae.eval()
    out = np.empty((len(x), vae.latent_dim), dtype=np.float32)
    try:
        for start in range(0, len(x), batch_size):
            mu, _ = vae.encode(torch.from_numpy(x[start:start + batch_size]))
            out[start:start + len(mu)] = mu.numpy()
    finally:
        vae.train(was_training)
    return out


def fit_iteration(
    agent: DRQNAgent,
    replay: EpisodeReplay,
    updates: int = 50,
    batch_size: int = 128,
    rng: np.random.Generator | None = None,
    sync_target: bool = True,
    sync_every: int | None = None,
    update: Callable[[Any], float] | None = None,
) -> float:
    """One training iteration of the paper: ``updates`` minibatch updates of ``batch_size``
    experiences (steps) each, sampled as whole episodes; returns the mean loss.

    With ``sync_target`` the target network is first set to the current parameters, so during
    the iteration ``theta^-`` is the parameter set the previous iteration ended with; with
    ``sync_every = k`` it is also synced after every ``k`` updates of the iteration.
    ``update(batch) -> loss`` replaces :meth:`DRQNAgent.update` (e.g. an end-to-end update
    that also trains the encoder, :mod:`agents.end_to_end`).
    """
    rng = agent.rng if rng is None else rng
    step = agent.update if update is None else update
    if sync_target:
        agent.sync_target()
    losses = []
    for u in range(updates):
        if sync_every and u and u % sync_every == 0:
            agent.sync_target()
        losses.append(step(replay.sample(rng, batch_size)))
    return float(np.mean(losses)) if losses else float("nan")


def fit_classifier(
    net: SupervisedPolicyNet,
    data: LabelledEpisodes,
    updates: int = 500,
    batch_size: int = 128,
    lr: float = 1e-3,
    seed: int = 0,
    progress: bool | ProgressFn = False,
    tuner: EncoderTuner | None = None,
    windows: Sequence[np.ndarray] | None = None,
    encoder_every: int = 1,
) -> list[float]:
    """Train the supervised baseline: ``updates`` Adam steps on batches of >= ``batch_size``
    labelled steps (whole episodes); each head weighs each episode by its bootstrap count.

    With ``tuner`` (and the episodes' ``windows``, indexed by the sources they were added
    with) every ``encoder_every``-th step (the first included) re-encodes the batch's windows
    and trains the encoder too, end to end (:mod:`agents.end_to_end`); the other steps read
    the stored latents. Returns the per-update losses.
    """
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    report = _progress_fn(progress, "classifier update")
    net.train()
    losses: list[float] = []
    for u in range(1, updates + 1):
        batch = data.sample(rng, batch_size)
        reg = None
        e2e = tuner is not None and (u - 1) % encoder_every == 0
        if e2e:
            assert tuner is not None
            if windows is None or batch.sources is None or batch.lengths is None:
                raise ShapeError("end-to-end classifier training needs the episodes' windows")
            obs, reg = tuner.observations(batch.obs, windows, batch.sources, batch.lengths)
            batch = replace(batch, obs=obs)
            tuner.zero_grad()
        loss = supervised_loss(net, batch, gen)
        opt.zero_grad(set_to_none=True)
        (loss if reg is None else loss + reg).backward()
        opt.step()
        if e2e:
            assert tuner is not None
            tuner.step()
        losses.append(float(loss.item()))
        if report is not None and (u % 50 == 0 or u == updates):
            report(u, updates, {"loss": float(np.mean(losses[-50:]))})
    net.eval()
    return losses


def describe(obj: Any) -> dict[str, Any]:
    """Parameter counts of a model or agent, for logs and reports."""
    if isinstance(obj, DRQNAgent):
        return {"q_params": sum(p.numel() for p in obj.online.parameters())}
    return {"params": sum(p.numel() for p in obj.parameters() if p.requires_grad)}

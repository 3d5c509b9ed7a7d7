"""End-to-end training: a downstream loss (the Q-loss, or a classifier's) also trains the VAE's
ST-GCN encoder, after the VAE's own pretraining.

The learners read cached latents (one encoder pass per window). An end-to-end update instead
re-encodes the windows of its minibatch's episodes with the current encoder, with gradient:
:meth:`EncoderTuner.observations` swaps the latent columns of a padded batch for the encoder's
latent means ``mu`` of those windows, so the downstream loss backpropagates into the encoder.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from hrc_sim.agents.drqn import DRQNAgent
from hrc_sim.agents.errors import ShapeError
from hrc_sim.agents.replay import EpisodeBatch
from hrc_sim.agents.stgcn import BetaVAE


def batch_windows(windows: Sequence[np.ndarray], sources: Tensor, lengths: Tensor) -> Tensor:
    """The first ``lengths[b]`` windows of episode ``sources[b]``, concatenated in batch order:
    (sum lengths, 3, N, J) float32; ``windows[s]`` is episode ``s``'s (D, 3, N, J) windows."""
    parts = []
    for s, n in zip(sources.tolist(), lengths.tolist(), strict=True):
        if s < 0 or s >= len(windows) or n > len(windows[s]):
            raise ShapeError(f"no windows for source {s} with {n} steps")
        parts.append(windows[s][:n])
    return torch.from_numpy(np.ascontiguousarray(np.concatenate(parts), dtype=np.float32))


class EncoderTuner:
    """Fine-tunes ``vae.encoder`` by a downstream loss: Adam on the encoder's parameters (the
    decoder stays fixed), BatchNorm statistics frozen, gradients clipped, optional VAE loss.

    Regularisers: the encoder's own Adam, with its own (lower) learning rate; and, optionally,
    ``vae_weight`` times the VAE's negative ELBO (eq. 1) on the same windows through the
    *pretrained, fixed* decoder, which keeps the latents decodable. The BatchNorm layers stay in
    eval mode with the pretraining's statistics, so a latent computed here equals the one
    :func:`agents.training.encode_windows` gives for the same encoder (their affine weights are
    trained).

    Args:
        vae: the pretrained VAE; its encoder is trained in place.
        lr: Adam learning rate of the encoder.
        vae_weight: weight of the VAE's negative ELBO on the batch's windows (0 = none).
        grad_clip: max global gradient norm of the encoder (0 = no clipping).
        seed: seed of the reparameterisation noise of the VAE loss.
    """

    def __init__(self, vae: BetaVAE, lr: float = 1e-5, vae_weight: float = 0.0,
                 grad_clip: float = 10.0, seed: int = 0) -> None:
        self.vae, self.vae_weight, self.grad_clip = vae, vae_weight, grad_clip
        vae.eval()
        vae.decoder.requires_grad_(False)
        self.optimizer = torch.optim.Adam(vae.encoder.parameters(), lr=lr)
        self.generator = torch.Generator().manual_seed(seed)
        self.n_updates = 0

    def set_lr(self, lr: float) -> None:
        """The encoder's learning rate from now on."""
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    def observations(self, obs: Tensor, windows: Sequence[np.ndarray], sources: Tensor,
                     lengths: Tensor) -> tuple[Tensor, Tensor]:
        """``obs`` (B, T, latent + bt) with its latent columns re-encoded, with gradient, from
        the episodes' windows; and the regulariser's loss (0 without ``vae_weight``)."""
        x = batch_windows(windows, sources, lengths)
        self.vae.eval()
        mu, logvar = self.vae.encode(x)
        latent = self.vae.latent_dim
        if int(lengths.max()) != obs.shape[1] or obs.shape[-1] <= latent:
            raise ShapeError(f"batch of {tuple(obs.shape)} does not match the episodes' lengths "
                             f"(max {int(lengths.max())}) and latent size {latent}")
        lat = nn.utils.rnn.pad_sequence(list(mu.split(lengths.tolist())), batch_first=True)
        new_obs = torch.cat([lat, obs[..., latent:]], dim=-1)
        reg = mu.new_zeros(())
        if self.vae_weight > 0:
            eps = torch.randn(mu.shape, generator=self.generator)
            recon_x = self.vae.decoder(mu + eps * torch.exp(0.5 * logvar))
            recon = 0.5 * (recon_x - self.vae.standardize(x)).pow(2).flatten(1).sum(1).mean()
            kl = (0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar)).sum(1).mean()
            reg = self.vae_weight * (recon + self.vae.cfg.beta * kl)
        return new_obs, reg

    def zero_grad(self) -> None:
        self.optimizer.zero_grad(set_to_none=True)

    def step(self) -> None:
        """Clip the encoder's gradient and take one Adam step."""
        if self.grad_clip > 0:
            nn.utils.clip_grad_norm_(self.vae.encoder.parameters(), self.grad_clip)
        self.optimizer.step()
        self.n_updates += 1

    def state_dict(self) -> dict[str, Any]:
        """The fine-tuned VAE (a :meth:`BetaVAE.checkpoint`), the optimiser, the update count
        and the noise generator: plain data (``weights_only`` loadable)."""
        return {"vae": self.vae.checkpoint(), "optimizer": self.optimizer.state_dict(),
                "n_updates": self.n_updates, "generator": self.generator.get_state()}

    def load_state_dict(self, d: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` saved (the VAE's weights in place)."""
        self.vae.load_state_dict(d["vae"]["state"])
        self.optimizer.load_state_dict(d["optimizer"])
        self.n_updates = int(d["n_updates"])
        self.generator.set_state(d["generator"])


def end_to_end_update(agent: DRQNAgent, tuner: EncoderTuner, batch: EpisodeBatch,
                      windows: Sequence[np.ndarray]) -> float:
    """One Adam step of the Q-network and of the encoder on the eq. 2 loss of ``batch``, whose
    latents are re-encoded from ``windows`` (indexed by the batch's sources), plus the tuner's
    regulariser; returns the Q-loss before the step.

    The target network reads the same re-encoded latents (without gradient): theta^- is the
    recurrent Q-network's, the encoder has no target copy (it moves at a small rate and is
    re-encoded into the cached latents every few iterations).
    """
    if batch.sources is None or batch.lengths is None:
        raise ShapeError("an end-to-end update needs a batch with sources and lengths")
    obs, reg = tuner.observations(batch.obs, windows, batch.sources, batch.lengths)
    loss = agent.loss(replace(batch, obs=obs))
    agent.optimizer.zero_grad(set_to_none=True)
    tuner.zero_grad()
    (loss + reg).backward()
    if agent.cfg.grad_clip > 0:
        nn.utils.clip_grad_norm_(agent.online.parameters(), agent.cfg.grad_clip)
    agent.optimizer.step()
    tuner.step()
    agent.n_updates += 1
    return float(loss.item())


def parameter_change(before: dict[str, Tensor], module: nn.Module) -> float:
    """Relative L2 change ``|theta - theta_0| / |theta_0|`` of a module's parameters from the
    state ``before`` (a ``state_dict`` copy), over all its trainable tensors together."""
    num = den = 0.0
    for name, p in module.named_parameters():
        p0 = before[name].to(p.dtype)
        num += float((p.detach() - p0).pow(2).sum())
        den += float(p0.pow(2).sum())
    return (num / den) ** 0.5 if den > 0 else 0.0

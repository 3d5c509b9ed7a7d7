"""The supervised-auxiliary representation of paper Fig. 5: the beta-VAE plus an activity
classifier (encoder + auxiliary dense layers) trained jointly.

The classifier reads the latent mean ``mu``, so the class information has to live in the
representation that Q-learning later consumes. Loss:
``recon + beta * KL + aux_weight * CE(aux_head(mu), label)``, with label ``-1`` meaning
"unlabelled" (no classification term for that window).
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hrc_sim.agents.checkpoint import load_checkpoint
from hrc_sim.agents.errors import CheckpointError, ShapeError
from hrc_sim.agents.stgcn import BetaVAE, VAEConfig


class AuxBetaVAE(BetaVAE):
    """:class:`BetaVAE` with an auxiliary activity-classification head on the latent mean."""

    kind = "AuxBetaVAE"

    def __init__(self, cfg: VAEConfig, n_classes: int, aux_weight: float = 1.0,
                 aux_hidden: int = 64, seed: int = 0):
        super().__init__(cfg, seed)
        if n_classes < 2:
            raise ShapeError(f"AuxBetaVAE needs at least 2 activity classes, got {n_classes}")
        self.n_classes, self.aux_weight, self.aux_hidden = n_classes, aux_weight, aux_hidden
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed + 1)
            self.aux_head = nn.Sequential(nn.Linear(cfg.latent_dim, aux_hidden), nn.ReLU(),
                                          nn.Linear(aux_hidden, n_classes))

    def classify(self, x: Tensor) -> Tensor:
        """Activity logits (B, n_classes) of windows in metres (B, 3, N, J)."""
        mu, _ = self.encode(x)
        return self.aux_head(mu)

    def loss_with_labels(
        self, x: Tensor, labels: Tensor, generator: torch.Generator | None = None
    ) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Returns (total, recon, kl, aux_ce); ``labels`` (B,) int64, -1 = unlabelled."""
        if labels.shape != (x.shape[0],):
            raise ShapeError(f"labels must be ({x.shape[0]},), got {tuple(labels.shape)}")
        _, recon, kl, mu = self._loss_terms(x, generator)
        valid = labels >= 0
        if valid.any():
            aux = F.cross_entropy(self.aux_head(mu[valid]), labels[valid])
        else:
            aux = mu.new_zeros(())
        total = recon + self.cfg.beta * kl + self.aux_weight * aux
        return total, recon, kl, aux

    def _config_dict(self) -> dict[str, Any]:
        return {**self.cfg.to_dict(), "n_classes": self.n_classes,
                "aux_weight": self.aux_weight, "aux_hidden": self.aux_hidden}

    @classmethod
    def _from_config_dict(cls, d: dict[str, Any]) -> AuxBetaVAE:
        extra = {k: d.pop(k) for k in ("n_classes", "aux_weight", "aux_hidden")}
        return cls(VAEConfig(**d), **extra)


def load_vae(path: str) -> BetaVAE:
    """Load a :class:`BetaVAE` or :class:`AuxBetaVAE` checkpoint, whichever the file holds."""
    ckpt = load_checkpoint(path)
    classes = {BetaVAE.kind: BetaVAE, AuxBetaVAE.kind: AuxBetaVAE}
    cls = classes.get(ckpt.get("kind"))  # type: ignore[arg-type]
    if cls is None:
        raise CheckpointError(f"{path}: holds a {ckpt.get('kind')!r}, not a VAE")
    return cls.from_checkpoint(ckpt, str(path))

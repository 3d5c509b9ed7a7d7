"""ST-GCN beta-VAE over short skeleton windows (paper §3.2, eq. 1; Yan et al. 2018).

A window is a float32 tensor (3, N, J) of x, y, z in metres; :func:`window_from_frames` makes
one from the suit's frames. :class:`BetaVAE` standardises windows with buffers fitted on the
training windows, encodes them with 4 ST-GCN blocks and decodes with the blocks mirrored. The
architecture: docs/design.md §16.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hrc_sim.agents.checkpoint import FORMAT_VERSION, load_checkpoint, save_checkpoint
from hrc_sim.agents.errors import CheckpointError, ShapeError
from hrc_sim.agents.graph import spatial_adjacency, validate_parents

LOGVAR_CLAMP = 10.0  # |log sigma^2| bound: keeps exp() finite early in training


class GraphConv(nn.Module):
    """Spatial graph convolution with K partitions and a learnable edge-importance mask.

    ``out[:, :, t, i] = sum_k sum_j (A[k] * M[k])[i, j] * (W_k x)[:, :, t, j]``.
    """

    def __init__(self, in_ch: int, out_ch: int, adjacency: Tensor, edge_importance: bool = True):
        super().__init__()
        if adjacency.dim() != 3 or adjacency.shape[1] != adjacency.shape[2]:
            raise ShapeError(f"adjacency must be (K, J, J), got {tuple(adjacency.shape)}")
        self.k = adjacency.shape[0]
        self.out_ch = out_ch
        self.register_buffer("adjacency", adjacency.clone().float())
        self.conv = nn.Conv2d(in_ch, out_ch * self.k, kernel_size=1)
        self.importance = nn.Parameter(torch.ones_like(self.adjacency)) if edge_importance else None

    def forward(self, x: Tensor) -> Tensor:
        """(B, C_in, T, J) -> (B, C_out, T, J)."""
        b, _, t, j = x.shape
        y = self.conv(x).view(b, self.k, self.out_ch, t, j)
        a = self.adjacency if self.importance is None else self.adjacency * self.importance
        return torch.einsum("bkctj,kij->bcti", y, a)


class STGCNBlock(nn.Module):
    """One ST-GCN unit: graph conv, BN, ReLU, temporal conv (kt x 1, stride), BN, dropout,
    plus a residual (identity, or 1x1 conv + BN when channels or stride change), then ReLU."""

    def __init__(
        self,
        in_ch: int,
        out_ch: int,
        adjacency: Tensor,
        temporal_kernel: int = 9,
        stride: int = 1,
        dropout: float = 0.0,
        residual: bool = True,
        edge_importance: bool = True,
    ):
        super().__init__()
        if temporal_kernel % 2 != 1:
            raise ShapeError(f"temporal_kernel must be odd, got {temporal_kernel}")
        pad = (temporal_kernel - 1) // 2
        self.gcn = GraphConv(in_ch, out_ch, adjacency, edge_importance)
        self.tcn = nn.Sequential(
            nn.BatchNorm2d(out_ch),
            nn.ReLU(inplace=True),
            nn.Conv2d(out_ch, out_ch, (temporal_kernel, 1), (stride, 1), (pad, 0)),
            nn.BatchNorm2d(out_ch),
            nn.Dropout(dropout),
        )
        if not residual:
            self.residual: nn.Module | None = None
        elif in_ch == out_ch and stride == 1:
            self.residual = nn.Identity()
        else:
            self.residual = nn.Sequential(
                nn.Conv2d(in_ch, out_ch, kernel_size=1, stride=(stride, 1)), nn.BatchNorm2d(out_ch)
            )

    def forward(self, x: Tensor) -> Tensor:
        """(B, C_in, T, J) -> (B, C_out, T_out, J), ``T_out = ceil(T / stride)``."""
        y = self.tcn(self.gcn(x))
        if self.residual is not None:
            y = y + self.residual(x)
        return F.relu(y)


@dataclass
class VAEConfig:
    """Architecture of the ST-GCN beta-VAE. Plain data: saved inside checkpoints."""

    parents: tuple[int, ...]
    """Parent joint of each joint (-1 for the root); defines J and the bone graph."""
    center: int
    """Joint used as the body centre for the spatial partitioning (e.g. the hips)."""
    window: int = 25
    """Frames per window (N)."""
    latent_dim: int = 16
    """Size of the latent s_i (the paper swept it)."""
    beta: float = 1.0
    """Weight of the KL term in eq. 1."""
    channels: tuple[int, ...] = (16, 16, 32, 32)
    """Output channels of the encoder's ST-GCN blocks (4 in the paper)."""
    strides: tuple[int, ...] = (2, 1, 2, 1)
    """Temporal stride of each encoder block."""
    temporal_kernel: int = 3
    """Temporal kernel size of every block (odd)."""
    dropout: float = 0.0
    """Dropout inside the blocks."""
    normalization: str = "mean"
    """Adjacency normalisation: 'mean' (D^-1 A) or 'symmetric' (D^-1/2 A D^-1/2)."""

    def __post_init__(self) -> None:
        self.parents = tuple(int(p) for p in self.parents)
        self.channels = tuple(int(c) for c in self.channels)
        self.strides = tuple(int(s) for s in self.strides)
        validate_parents(self.parents)
        if len(self.channels) != len(self.strides) or not self.channels:
            raise ShapeError("VAEConfig: channels and strides need the same non-zero length")

    @property
    def num_joints(self) -> int:
        return len(self.parents)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def _temporal_sizes(window: int, strides: Sequence[int]) -> list[int]:
    sizes = [window]
    for s in strides:
        sizes.append((sizes[-1] - 1) // s + 1)
    return sizes


class STGCNEncoder(nn.Module):
    """(B, 3, N, J) standardised windows -> (mu, logvar), each (B, latent_dim)."""

    def __init__(self, cfg: VAEConfig, adjacency: Tensor):
        super().__init__()
        chans = (3, *cfg.channels)
        self.blocks = nn.ModuleList(
            STGCNBlock(
                chans[i], chans[i + 1], adjacency, cfg.temporal_kernel, cfg.strides[i],
                cfg.dropout, residual=i > 0,  # no residual from the raw xyz input, as in Yan
            )
            for i in range(len(cfg.channels))
        )
        t_last = _temporal_sizes(cfg.window, cfg.strides)[-1]
        self.dense = nn.Linear(cfg.channels[-1] * t_last * cfg.num_joints, 2 * cfg.latent_dim)
        self.latent_dim = cfg.latent_dim

    def features(self, x: Tensor) -> Tensor:
        """The flattened output of the last ST-GCN block: (B, C * T' * J)."""
        for blk in self.blocks:
            x = blk(x)
        return x.flatten(1)

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        h = self.dense(self.features(x))
        mu, logvar = h.split(self.latent_dim, dim=1)
        return mu, logvar.clamp(-LOGVAR_CLAMP, LOGVAR_CLAMP)


class STGCNDecoder(nn.Module):
    """(B, latent_dim) -> (B, 3, N, J) in standardised units: the encoder mirrored."""

    def __init__(self, cfg: VAEConfig, adjacency: Tensor):
        super().__init__()
        self.sizes = _temporal_sizes(cfg.window, cfg.strides)
        self.c_last, self.j = cfg.channels[-1], cfg.num_joints
        self.dense = nn.Linear(cfg.latent_dim, self.c_last * self.sizes[-1] * self.j)
        chans = cfg.channels
        n = len(chans)
        self.blocks = nn.ModuleList(
            STGCNBlock(chans[i], chans[max(i - 1, 0)], adjacency, cfg.temporal_kernel, 1,
                       cfg.dropout)
            for i in reversed(range(n))
        )
        self.out = nn.Conv2d(chans[0], 3, kernel_size=1)

    def forward(self, z: Tensor) -> Tensor:
        h = F.relu(self.dense(z)).view(z.shape[0], self.c_last, self.sizes[-1], self.j)
        for blk, t in zip(self.blocks, reversed(self.sizes[:-1]), strict=True):
            if h.shape[2] != t:
                h = F.interpolate(h, size=(t, self.j), mode="nearest")
            h = blk(h)
        return self.out(h)


class BetaVAE(nn.Module):
    """ST-GCN beta-VAE over (3, N, J) windows; see the module docstring for the data convention.

    Loss (negative of eq. 1, averaged over the batch): a unit-variance Gaussian likelihood in
    standardised units, ``recon = 0.5 * sum (x - x_hat)^2`` per window, plus
    ``beta * KL(N(mu, sigma^2) || N(0, I))`` summed over latent dimensions.
    """

    kind = "BetaVAE"

    def __init__(self, cfg: VAEConfig, seed: int = 0):
        super().__init__()
        self.cfg = cfg
        adj = torch.from_numpy(spatial_adjacency(cfg.parents, cfg.center, cfg.normalization))
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.encoder = STGCNEncoder(cfg, adj)
            self.decoder = STGCNDecoder(cfg, adj)
        j = cfg.num_joints
        self.register_buffer("x_mean", torch.zeros(1, 3, 1, j))
        self.register_buffer("x_std", torch.ones(1, 3, 1, 1))

    @property
    def latent_dim(self) -> int:
        return self.cfg.latent_dim

    def check_windows(self, x: Tensor) -> None:
        """Raise :class:`ShapeError` unless ``x`` is (B, 3, N, J) for this model."""
        want = (3, self.cfg.window, self.cfg.num_joints)
        if x.dim() != 4 or tuple(x.shape[1:]) != want:
            raise ShapeError(f"windows must be (B, {', '.join(map(str, want))}), "
                             f"got {tuple(x.shape)}")

    @torch.no_grad()
    def set_normalization(self, windows: np.ndarray | Tensor) -> None:
        """Fit the standardisation buffers on training windows (M, 3, N, J), in metres."""
        x = torch.as_tensor(np.asarray(windows), dtype=torch.float32)
        self.check_windows(x)
        mean = x.mean(dim=(0, 2), keepdim=True)
        std = (x - mean).pow(2).mean(dim=(0, 2, 3), keepdim=True).sqrt().clamp_min(1e-6)
        self.x_mean.copy_(mean)
        self.x_std.copy_(std)

    def standardize(self, x: Tensor) -> Tensor:
        return (x - self.x_mean) / self.x_std

    def encode(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """Windows in metres (B, 3, N, J) -> (mu, logvar), each (B, latent_dim)."""
        self.check_windows(x)
        return self.encoder(self.standardize(x))

    def decode(self, z: Tensor) -> Tensor:
        """Latents (B, latent_dim) -> reconstructed windows in metres (B, 3, N, J)."""
        return self.decoder(z) * self.x_std + self.x_mean

    def forward(
        self, x: Tensor, generator: torch.Generator | None = None
    ) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Returns (recon_standardised, mu, logvar, z) for windows in metres."""
        mu, logvar = self.encode(x)
        eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
        z = mu + eps * torch.exp(0.5 * logvar)
        return self.decoder(z), mu, logvar, z

    def loss(
        self, x: Tensor, generator: torch.Generator | None = None
    ) -> tuple[Tensor, Tensor, Tensor]:
        """Negative ELBO of eq. 1 with beta: returns (total, recon, kl), batch means."""
        total, recon, kl, _ = self._loss_terms(x, generator)
        return total, recon, kl

    def _loss_terms(
        self, x: Tensor, generator: torch.Generator | None
    ) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        recon_x, mu, logvar, _ = self(x, generator)
        target = self.standardize(x)
        recon = 0.5 * (recon_x - target).pow(2).flatten(1).sum(1).mean()
        kl = (0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar)).sum(1).mean()
        return recon + self.cfg.beta * kl, recon, kl, mu

    # -- checkpoints -------------------------------------------------------------------------
    def checkpoint(self) -> dict[str, Any]:
        """A plain dict (config + tensors) that ``torch.load(weights_only=True)`` reads."""
        return {"kind": self.kind, "format_version": FORMAT_VERSION,
                "config": self._config_dict(), "state": self.state_dict()}

    def _config_dict(self) -> dict[str, Any]:
        return self.cfg.to_dict()

    def save(self, path: str) -> None:
        save_checkpoint(self.checkpoint(), path)

    @classmethod
    def from_checkpoint(cls, ckpt: dict[str, Any], path: str = "<checkpoint>") -> BetaVAE:
        try:
            model = cls._from_config_dict(dict(ckpt["config"]))
            model.load_state_dict(ckpt["state"])
        except (KeyError, TypeError, RuntimeError) as exc:
            msg = str(exc).splitlines()[0][:120]
            raise CheckpointError(f"{path}: does not match {cls.kind} ({msg})") from None
        return model.eval()  # ready for encoding; call .train() to fine-tune

    @classmethod
    def _from_config_dict(cls, d: dict[str, Any]) -> BetaVAE:
        return cls(VAEConfig(**d))

    @classmethod
    def load(cls, path: str) -> BetaVAE:
        return cls.from_checkpoint(load_checkpoint(path, cls.kind), str(path))


def window_from_frames(frames: np.ndarray, center: int | None = None) -> np.ndarray:
    """Suit frames (N, J, 3) in metres -> a VAE window (3, N, J), float32.

    By default the world coordinates are kept: where the person stands (at the box shelf, at
    the table, left or right) is part of what the robot must read, and the VAE standardises the
    scale itself. With ``center`` given, the window is shifted so that this joint's x, y in the
    first frame is at the origin (z, height above the floor, is kept): a body-centred view.
    """
    f = np.asarray(frames, dtype=np.float32)
    if f.ndim != 3 or f.shape[2] != 3:
        raise ShapeError(f"frames must be (N, J, 3), got {f.shape}")
    if center is not None:
        f = f.copy()
        f[..., :2] -= f[0, center, :2]
    return np.ascontiguousarray(f.transpose(2, 0, 1))


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


__all__ = [
    "BetaVAE", "GraphConv", "STGCNBlock", "STGCNDecoder", "STGCNEncoder", "VAEConfig",
    "count_parameters", "window_from_frames",
]

"""Supervised baselines of paper §4.3: a classifier of the right robot action with uncertainty,
and a policy that waits while the uncertainty is above a threshold.

Network: the same VAE latents as the Q-learner's (plus the tree state) -> LSTM -> a dense layer
(ReLU) -> dropout -> K linear softmax heads over the proactive actions. Labels are action indices:
class ``c`` of the heads is action ``c + 1``; wait (action 0) is never a label, only chosen by the
threshold rule. The uncertainty's sources are :class:`ClassifierConfig`'s, its measures
:func:`uncertainty_from_samples`'s.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from hrc_sim.agents.checkpoint import FORMAT_VERSION, load_checkpoint, save_checkpoint
from hrc_sim.agents.drqn import WAIT
from hrc_sim.agents.errors import CheckpointError, ShapeError
from hrc_sim.agents.replay import make_observations
from hrc_sim.agents.sequences import pad_sequences

Measure = Literal["entropy", "max_prob", "variance"]


@dataclass
class ClassifierConfig:
    """Sizes of a :class:`SupervisedPolicyNet` (plain data, saved in checkpoints).

    The uncertainty's sources (Kahn et al. 2017): bootstrapping, ``n_heads = K > 1``, each head
    trained on its own resample of the episodes (per-episode Poisson(1) weights drawn once when
    the episode is added: the online bootstrap); MC dropout, ``dropout = p > 0`` on the heads'
    input, kept on at prediction time and sampled ``n_samples`` times; or both, every (dropout
    mask, head) pair one sample.
    """

    latent_dim: int = 16
    """Size of the VAE latent."""
    bt_dim: int = 10
    """Size of the behavior-tree state vector (hrc_sim.work.behavior.BT_DIM)."""
    n_actions: int = 6
    """Actions including wait (action 0); the heads have n_actions - 1 classes."""
    hidden: int = 64
    """LSTM hidden size."""
    dense: int = 64
    """Width of the dense layer before the heads."""
    n_heads: int = 1
    """Bootstrap heads K (1 = no bootstrapping)."""
    dropout: float = 0.0
    """MC-dropout rate on the heads' input (0 = none)."""

    @property
    def method(self) -> str:
        """'bootstrap', 'dropout', 'both' or 'none', from n_heads and dropout."""
        b, d = self.n_heads > 1, self.dropout > 0
        return {(True, True): "both", (True, False): "bootstrap",
                (False, True): "dropout", (False, False): "none"}[(b, d)]

    @classmethod
    def for_method(cls, method: str, n_heads: int = 5, dropout: float = 0.2,
                   **sizes: Any) -> ClassifierConfig:
        """The config of one of the paper's three baselines: bootstrap | dropout | both."""
        if method not in ("bootstrap", "dropout", "both"):
            raise ValueError(f"method must be bootstrap|dropout|both, not {method!r}")
        return cls(n_heads=n_heads if method != "dropout" else 1,
                   dropout=dropout if method != "bootstrap" else 0.0, **sizes)


def _dropout(h: Tensor, p: float, generator: torch.Generator | None) -> Tensor:
    """Inverted dropout with an explicit generator (reproducible MC samples)."""
    if p <= 0:
        return h
    keep = torch.rand(h.shape, generator=generator, device=h.device) >= p
    return h * keep / (1.0 - p)


class SupervisedPolicyNet(nn.Module):
    """LSTM over [latent, bt] -> dense -> (MC) dropout -> K softmax heads."""

    kind = "SupervisedPolicyNet"

    def __init__(self, cfg: ClassifierConfig, seed: int = 0):
        super().__init__()
        if cfg.n_actions < 2 or cfg.n_heads < 1 or not 0.0 <= cfg.dropout < 1.0:
            raise ShapeError(f"invalid ClassifierConfig {cfg}")
        self.cfg = cfg
        self.obs_dim = cfg.latent_dim + cfg.bt_dim
        self.n_classes = cfg.n_actions - 1
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.lstm = nn.LSTM(self.obs_dim, cfg.hidden, batch_first=True)
            self.dense = nn.Linear(cfg.hidden, cfg.dense)
            self.heads = nn.Linear(cfg.dense, cfg.n_heads * self.n_classes)

    def features(self, obs: Tensor, state: tuple[Tensor, Tensor] | None = None
                 ) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        """obs (B, T, latent+bt) -> (dense features (B, T, dense), LSTM state)."""
        if obs.dim() != 3 or obs.shape[-1] != self.obs_dim:
            raise ShapeError(f"obs must be (B, T, {self.obs_dim}), got {tuple(obs.shape)}")
        h, state = self.lstm(obs, state)
        return F.relu(self.dense(h)), state

    def head_logits(self, feats: Tensor, dropout: bool,
                    generator: torch.Generator | None = None) -> Tensor:
        """features (..., dense) -> logits (..., K, C); dropout sampled when ``dropout``."""
        if dropout:
            feats = _dropout(feats, self.cfg.dropout, generator)
        out = self.heads(feats)
        return out.view(*out.shape[:-1], self.cfg.n_heads, self.n_classes)

    def forward(self, obs: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """Training-mode logits (B, T, K, C); dropout is on while ``self.training``."""
        feats, _ = self.features(obs)
        return self.head_logits(feats, self.training, generator)

    def checkpoint(self) -> dict[str, Any]:
        return {"kind": self.kind, "format_version": FORMAT_VERSION, "config": asdict(self.cfg),
                "state": self.state_dict()}

    def save(self, path: str) -> None:
        save_checkpoint(self.checkpoint(), path)

    @classmethod
    def load(cls, path: str) -> SupervisedPolicyNet:
        ckpt = load_checkpoint(path, cls.kind)
        try:
            net = cls(ClassifierConfig(**ckpt["config"]))
            net.load_state_dict(ckpt["state"])
        except (KeyError, TypeError, RuntimeError) as exc:
            raise CheckpointError(f"{path}: does not match {cls.kind} "
                                  f"({str(exc).splitlines()[0][:120]})") from None
        net.eval()
        return net


@dataclass
class LabelledBatch:
    """Padded labelled episodes: obs (B,T,D), classes (B,T) int64 (-1 = none), mask (B,T),
    head weights (B,K) (bootstrap counts); sources, lengths (B,) int64: each episode's id as
    added (-1 = none) and its steps, for re-encoding its windows end to end."""

    obs: Tensor
    classes: Tensor
    mask: Tensor
    weights: Tensor
    sources: Tensor | None = None
    lengths: Tensor | None = None


class LabelledEpisodes:
    """Labelled episodes for the supervised baselines, with per-head bootstrap weights.

    Each added episode gets, for each of the K heads, a Poisson(1) weight (K > 1) or weight 1
    (K = 1): over many episodes this is the bootstrap resample of the data set for each head.
    """

    def __init__(self, latent_dim: int, bt_dim: int, n_heads: int = 1,
                 rng: np.random.Generator | None = None):
        self.latent_dim, self.bt_dim, self.n_heads = latent_dim, bt_dim, n_heads
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._obs: list[np.ndarray] = []
        self._classes: list[np.ndarray] = []
        self._weights: list[np.ndarray] = []
        self._sources: list[int] = []

    def __len__(self) -> int:
        return len(self._obs)

    def add_episode(self, latents: np.ndarray, bt: np.ndarray, labels: np.ndarray | int,
                    source: int = -1) -> None:
        """latents (T, L), bt (T, B) or (B,), labels: (T,) action per step or one action for
        all steps (-1 = no label at that step; 0 = wait is not a valid label); ``source``: the
        caller's id of the episode, returned with every batch."""
        obs = make_observations(latents, bt)
        if obs.shape[1] != self.latent_dim + self.bt_dim:
            raise ShapeError(f"observation size {obs.shape[1]} != {self.latent_dim + self.bt_dim}")
        lab = np.broadcast_to(np.asarray(labels, dtype=np.int64), (len(obs),)).copy()
        if np.any(lab == WAIT):
            raise ShapeError("labels: action 0 (wait) is not a label; use -1 for 'no label'")
        self._obs.append(obs)
        self._classes.append(np.where(lab > 0, lab - 1, -1))
        w = (self.rng.poisson(1.0, self.n_heads) if self.n_heads > 1
             else np.ones(1, dtype=np.int64))
        self._weights.append(w.astype(np.float32))
        self._sources.append(int(source))

    def sample(self, rng: np.random.Generator, batch_steps: int = 128) -> LabelledBatch:
        """Episodes uniformly without replacement until >= ``batch_steps`` steps, padded."""
        if not self._obs:
            raise ValueError("LabelledEpisodes.sample: no episodes")
        order = rng.permutation(len(self._obs))
        lengths = np.array([len(self._obs[i]) for i in order])
        k = min(int(np.searchsorted(np.cumsum(lengths), batch_steps) + 1), len(order))
        idx = order[:k]
        obs, mask = pad_sequences([self._obs[i] for i in idx])
        classes, _ = pad_sequences([self._classes[i] for i in idx], fill=-1)
        weights = np.stack([self._weights[i] for i in idx])
        return LabelledBatch(torch.from_numpy(obs), torch.from_numpy(classes),
                             torch.from_numpy(mask), torch.from_numpy(weights),
                             torch.tensor([self._sources[i] for i in idx], dtype=torch.long),
                             torch.tensor([len(self._obs[i]) for i in idx], dtype=torch.long))


def supervised_loss(net: SupervisedPolicyNet, batch: LabelledBatch,
                    generator: torch.Generator | None = None) -> Tensor:
    """Cross-entropy of every head on every labelled step, weighted by the head's bootstrap
    count for that episode; normalised by the total weight."""
    logits = net(batch.obs, generator)  # (B, T, K, C)
    b, t, k, c = logits.shape
    target = batch.classes.clamp_min(0).unsqueeze(-1).expand(b, t, k)
    ce = F.cross_entropy(logits.reshape(-1, c), target.reshape(-1), reduction="none")
    w = (batch.mask * (batch.classes >= 0)).unsqueeze(-1) * batch.weights.unsqueeze(1)
    return (ce.view(b, t, k) * w).sum() / w.sum().clamp_min(1.0)


def sample_probs(net: SupervisedPolicyNet, feats: Tensor, n_samples: int,
                 generator: torch.Generator | None = None) -> Tensor:
    """Class distributions of every sample: (S, ..., C), S = heads x dropout masks.

    Without dropout one pass suffices (the heads are the samples).
    """
    passes = n_samples if net.cfg.dropout > 0 else 1
    probs = [net.head_logits(feats, dropout=True, generator=generator).softmax(-1)
             for _ in range(passes)]  # each (..., K, C)
    stacked = torch.stack(probs)  # (P, ..., K, C)
    stacked = stacked.movedim(-2, 1)  # (P, K, ..., C)
    return stacked.reshape(-1, *stacked.shape[2:])


def uncertainty_from_samples(probs: Tensor, measure: Measure = "entropy") -> tuple[Tensor, Tensor]:
    """(S, ..., C) sample distributions -> (mean distribution (..., C), uncertainty (...)).

    The measures, all in [0, 1] (the paper sweeps a threshold from 0.05 to 0.95), over the
    samples' distributions ``p_s`` and their mean ``pbar``: ``"entropy"``, the normalised
    predictive entropy ``H(pbar) / log C`` (0 when every sample puts all mass on one class, 1 when
    ``pbar`` is uniform: total uncertainty, high both when the samples disagree and when they
    agree that the input is ambiguous); ``"max_prob"``, ``(1 - max_c pbar_c) * C / (C - 1)``;
    ``"variance"``, ``4 * Var_s[p_s(c*)]`` with ``c* = argmax pbar`` (a probability's variance is
    at most 1/4): the samples' disagreement only (epistemic).
    """
    pbar = probs.mean(0)
    c = pbar.shape[-1]
    if measure == "entropy":
        h = -(pbar * pbar.clamp_min(1e-12).log()).sum(-1)
        u = h / np.log(c)
    elif measure == "max_prob":
        u = (1.0 - pbar.max(-1).values) * c / (c - 1)
    elif measure == "variance":
        best = pbar.argmax(-1, keepdim=True)
        p_best = probs.gather(-1, best.unsqueeze(0).expand(probs.shape[0], *best.shape))
        u = 4.0 * p_best.squeeze(-1).var(0, unbiased=False)
    else:
        raise ValueError(f"measure must be entropy|max_prob|variance, not {measure!r}")
    return pbar, u.clamp(0.0, 1.0)


@torch.no_grad()
def predict_with_uncertainty(
    net: SupervisedPolicyNet,
    latents: np.ndarray | Tensor,
    bt: np.ndarray | Tensor,
    n_samples: int = 20,
    measure: Measure = "entropy",
    generator: torch.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Action probabilities and uncertainty at every step of one or more episodes.

    Args:
        latents: (T, L) one episode or (B, T, L) equal-length episodes.
        bt: (T, Bd) / (Bd,) for one episode, or (B, T, Bd).
        n_samples: MC-dropout passes (ignored without dropout).
        measure: see :func:`uncertainty_from_samples`.

    Returns:
        probs: (..., T, n_actions) mean distribution over actions, 0 for wait;
        uncertainty: (..., T) in [0, 1].
    """
    lat = np.asarray(latents, dtype=np.float32)
    single = lat.ndim == 2
    if single:
        obs = make_observations(lat, np.asarray(bt, dtype=np.float32))[None]
    else:
        bt_arr = np.asarray(bt, dtype=np.float32)
        if lat.ndim != 3 or bt_arr.ndim != 3:
            raise ShapeError("batched latents and bt must both be (B, T, ...)")
        obs = np.concatenate([lat, bt_arr], axis=-1)
    feats, _ = net.features(torch.from_numpy(obs))
    pbar, u = uncertainty_from_samples(sample_probs(net, feats, n_samples, generator), measure)
    probs = F.pad(pbar, (1, 0))  # wait gets probability 0
    probs_np, u_np = probs.numpy(), u.numpy()
    return (probs_np[0], u_np[0]) if single else (probs_np, u_np)


class UncertaintyPolicy:
    """Threshold policy of §4.3: wait while the uncertainty exceeds ``threshold``, otherwise take
    the most probable proactive action. Same ``reset``/``act`` interface as :class:`DRQNAgent`
    (the LSTM state is kept incrementally), so it plugs into the behavior tree the same way."""

    def __init__(self, net: SupervisedPolicyNet, threshold: float, n_samples: int = 20,
                 measure: Measure = "entropy", seed: int = 0):
        self.net, self.threshold, self.n_samples, self.measure = net, threshold, n_samples, measure
        self.generator = torch.Generator().manual_seed(seed)
        net.eval()
        self.reset()

    def reset(self) -> None:
        """Forget the LSTM state: call at the start of every episode."""
        self._state: tuple[Tensor, Tensor] | None = None
        self._seen = 0
        self._feats: Tensor | None = None
        self.last_probs: np.ndarray | None = None
        self.last_uncertainty: float | None = None

    @torch.no_grad()
    def act(self, latents_so_far: np.ndarray, bt: np.ndarray, epsilon: float = 0.0,
            rng: np.random.Generator | None = None) -> int:
        """Action at the latest step; ``epsilon``/``rng`` allow optional random exploration."""
        latents_so_far = np.asarray(latents_so_far, dtype=np.float32)
        t = len(latents_so_far)
        if t < self._seen or t == 0:
            raise ShapeError(f"history has {t} steps after {self._seen}: call reset() per episode")
        if t > self._seen:
            bt = np.asarray(bt, dtype=np.float32)
            obs = make_observations(latents_so_far[self._seen:t],
                                    bt if bt.ndim == 1 else bt[self._seen:t])
            feats, self._state = self.net.features(torch.from_numpy(obs)[None], self._state)
            self._feats = feats[0, -1]
            self._seen = t
            samples = sample_probs(self.net, self._feats, self.n_samples, self.generator)
            pbar, u = uncertainty_from_samples(samples, self.measure)
            self.last_probs = F.pad(pbar, (1, 0)).numpy()
            self.last_uncertainty = float(u)
        if rng is not None and epsilon > 0 and rng.random() < epsilon:
            return int(rng.integers(self.net.cfg.n_actions))
        assert self.last_probs is not None and self.last_uncertainty is not None
        if self.last_uncertainty > self.threshold:
            return WAIT
        return int(np.argmax(self.last_probs))

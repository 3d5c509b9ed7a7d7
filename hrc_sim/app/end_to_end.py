"""``python -m hrc_sim.train --end-to-end``: the Q-loss also fine-tunes the VAE's encoder.

:class:`EndToEndTuner` is that part of a run, one object (None in a frozen-encoder run): every
``encoder_every``-th update goes through the encoder, every ``refresh_every`` iterations both
splits are re-encoded, the checkpoint holds the fine-tuned VAE, its optimiser and the cached
latents (a resumed run continues bit for bit), and the held-out score reads the final encoder.
"""

from __future__ import annotations

import copy
import time
from typing import Any

import numpy as np
import torch

from hrc_sim.agents import EncoderTuner, EpisodeBatch, end_to_end_update
from hrc_sim.agents.end_to_end import parameter_change
from hrc_sim.app.config import TrainConfig
from hrc_sim.app.learner import Latents, Learner
from hrc_sim.app.pipeline import encode_episodes


def _split(flat: torch.Tensor, like: list[np.ndarray]) -> list[np.ndarray]:
    bounds = np.cumsum([0, *(len(x) for x in like)])
    arr = flat.numpy()
    return [arr[a:b].copy() for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _add(costs: dict[str, float], key: str, value: float) -> None:
    costs[key] = costs.get(key, 0.0) + value


class EndToEndTuner:
    """The ``--end-to-end`` part of a run: Adam at ``encoder_lr`` on the encoder of the run's
    (pretrained) VAE, its minibatch update, the latent refreshes, its checkpoint entry and its
    metrics. The costs go to ``learner.state.costs`` (they are checkpointed with it).

    Args:
        checkpoint: a resumed run's checkpoint (read from ``path``): its fine-tuned encoder,
            optimiser and cached latents are put back into the tuner and ``lat``.
    """

    def __init__(self, cfg: TrainConfig, learner: Learner, lat: Latents,
                 checkpoint: dict[str, Any] | None = None, path: str = "<checkpoint>") -> None:
        if lat.vae is None or lat.train_win is None or lat.test_win is None:
            raise ValueError("an --end-to-end run needs its VAE and both splits' windows")
        self.cfg, self.learner, self.lat = cfg, learner, lat
        self.vae, self.train_win, self.test_win = lat.vae, lat.train_win, lat.test_win
        self.encoder = EncoderTuner(lat.vae, lr=cfg.encoder_lr,
                                    vae_weight=cfg.encoder_vae_weight, seed=cfg.seed + 4)
        self.pretrained = copy.deepcopy(lat.vae.encoder.state_dict())  # how far it moved
        if checkpoint is not None:
            saved = checkpoint.get("encoder")
            if saved is None:
                raise ValueError(f"{path}: an --end-to-end run's checkpoint without its encoder")
            self.encoder.load_state_dict(saved)
            lat.train = _split(saved["latents_train"], lat.train)
            lat.test = _split(saved["latents_test"], lat.test)

    def refresh_if_due(self, it: int) -> None:
        """At the start of iteration ``it`` (0-based): every ``refresh_every`` iterations,
        re-encode both splits with the current encoder and replace the replay's latents."""
        if it > 0 and it % self.cfg.refresh_every == 0:
            self.refresh_latents()

    def refresh_latents(self) -> float:
        """Re-encode both splits and replace the replay's latents; returns the mean absolute
        change of the training latents (how far they drifted)."""
        lat, costs = self.lat, self.learner.state.costs
        t0 = time.perf_counter()
        old = np.concatenate(lat.train)
        lat.train = encode_episodes(self.vae, self.train_win)
        lat.test = encode_episodes(self.vae, self.test_win)
        self.learner.replay.replace_latents(lat.train)
        _add(costs, "refresh_s", time.perf_counter() - t0)
        _add(costs, "refreshes", 1)
        drift = float(np.abs(np.concatenate(lat.train) - old).mean())
        costs["last_refresh_drift"] = drift
        return drift

    def update(self, batch: EpisodeBatch) -> float:
        """The run's minibatch update: through the encoder on every ``encoder_every``-th
        update (counted over the run, so a resumed run picks the same ones), else the agent's
        own on the replay's cached latents."""
        cfg, agent, costs = self.cfg, self.learner.agent, self.learner.state.costs
        if agent.n_updates % cfg.encoder_every:
            return agent.update(batch)
        self.encoder.set_lr(agent.optimizer.param_groups[0]["lr"] * cfg.encoder_lr / cfg.lr)
        t0 = time.perf_counter()
        loss = end_to_end_update(agent, self.encoder, batch, self.train_win)
        _add(costs, "encoder_update_s", time.perf_counter() - t0)
        _add(costs, "encoder_updates", 1)
        return loss

    def checkpoint_entry(self) -> dict[str, Any]:
        """The checkpoint's ``"encoder"`` entry: the tuner and the cached latents."""
        return {"encoder": {**self.encoder.state_dict(),
                            "latents_train": torch.from_numpy(np.concatenate(self.lat.train)),
                            "latents_test": torch.from_numpy(np.concatenate(self.lat.test))}}

    def final_metrics(self) -> dict[str, Any]:
        """Re-encode the test split with the final encoder (the held-out score reads it) and
        report the costs and how far the encoder moved."""
        cfg = self.cfg
        t0 = time.perf_counter()
        self.lat.test = encode_episodes(self.vae, self.test_win)
        costs = dict(self.learner.state.costs)
        _add(costs, "final_encode_s", time.perf_counter() - t0)
        return {"end_to_end": {
            **costs,
            "encoder_change": parameter_change(self.pretrained, self.vae.encoder),
            "settings": {k: getattr(cfg, k) for k in ("encoder_lr", "encoder_vae_weight",
                                                      "encoder_every", "refresh_every")},
        }}

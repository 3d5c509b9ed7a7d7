"""``python -m hrc_sim.train --end-to-end``: the trainer's parts that let the Q-loss fine-tune
the VAE's encoder (:class:`agents.EncoderTuner`), kept apart from the frozen-encoder loop.

What changes against the frozen run (the settings are :class:`~hrc_sim.app.config.TrainConfig`'s
``end_to_end``, ``encoder_lr``, ``encoder_vae_weight``, ``encoder_every``, ``refresh_every``):

- every ``encoder_every``-th minibatch update (counted over the run, so a resumed run picks the
  same ones) re-encodes its episodes' windows with the current encoder and backpropagates the
  eq. 2 loss into it (:func:`agents.end_to_end_update`); the others train the Q-network on the
  replay's cached latents, exactly as a frozen run;
- every ``refresh_every`` iterations, before the collection, both splits are re-encoded with the
  fine-tuned encoder and the replay's latents are replaced by the new ones (the collection and
  the learning curve read these cached latents);
- the checkpoint holds the fine-tuned VAE, the encoder's optimiser and the cached latents (a
  resumed run continues bit for bit), and the held-out score re-encodes the test split with
  the final encoder: it is what ``python -m hrc_sim.evaluate --checkpoint`` gets.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from hrc_sim.app.config import TrainConfig

ENCODE_BATCH = 256
"""Windows per encoder pass when re-encoding: 2.2x faster than 1024 on one core (cache)."""


def new_tuner(cfg: TrainConfig, vae: Any) -> Any:
    """The encoder's tuner: Adam at ``encoder_lr`` on the run's (pretrained) VAE's encoder."""
    from hrc_sim.agents import EncoderTuner

    tuner = EncoderTuner(vae, lr=cfg.encoder_lr, vae_weight=cfg.encoder_vae_weight,
                         seed=cfg.seed + 4)
    tuner.pretrained = copy.deepcopy(vae.encoder.state_dict())  # to report how far it moved
    return tuner


def _split(flat: torch.Tensor, like: list[np.ndarray]) -> list[np.ndarray]:
    bounds = np.cumsum([0, *(len(x) for x in like)])
    arr = flat.numpy()
    return [arr[a:b].copy() for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def restore_encoder(tuner: Any, lat: Any, ck: dict[str, Any], path: str) -> None:
    """Put the checkpoint's fine-tuned encoder, optimiser and cached latents back."""
    saved = ck.get("encoder")
    if saved is None:
        raise ValueError(f"{path}: an --end-to-end run's checkpoint without its encoder")
    tuner.load_state_dict(saved)
    lat.train = _split(saved["latents_train"], lat.train)
    lat.test = _split(saved["latents_test"], lat.test)


def encoder_state(learner: Any, lat: Any) -> dict[str, Any]:
    """The checkpoint's ``"encoder"`` entry (nothing for a frozen run)."""
    if learner.tuner is None:
        return {}
    return {"encoder": {**learner.tuner.state_dict(),
                        "latents_train": torch.from_numpy(np.concatenate(lat.train)),
                        "latents_test": torch.from_numpy(np.concatenate(lat.test))}}


def _add(costs: dict[str, float], key: str, value: float) -> None:
    costs[key] = costs.get(key, 0.0) + value


def refresh_latents(learner: Any, lat: Any) -> float:
    """Re-encode both splits with the current encoder and replace the replay's latents;
    returns the mean absolute change of the training latents (how far they drifted)."""
    from hrc_sim.app.pipeline import encode_episodes

    t0 = time.perf_counter()
    old = np.concatenate(lat.train)
    lat.train = encode_episodes(lat.vae, lat.train_win, batch_size=ENCODE_BATCH)
    lat.test = encode_episodes(lat.vae, lat.test_win, batch_size=ENCODE_BATCH)
    learner.replay.replace_latents(lat.train)
    costs = learner.state.costs
    _add(costs, "refresh_s", time.perf_counter() - t0)
    _add(costs, "refreshes", 1)
    drift = float(np.abs(np.concatenate(lat.train) - old).mean())
    costs["last_refresh_drift"] = drift
    return drift


def maybe_refresh(cfg: TrainConfig, learner: Any, lat: Any, it: int) -> None:
    """At the start of iteration ``it`` (0-based): refresh every ``refresh_every`` iterations."""
    if learner.tuner is not None and it > 0 and it % cfg.refresh_every == 0:
        refresh_latents(learner, lat)


def update_fn(cfg: TrainConfig, learner: Any, lat: Any) -> Callable[[Any], float] | None:
    """The minibatch update of the run: None (the agent's own) for a frozen run, else one that
    goes through the encoder on every ``encoder_every``-th update."""
    if learner.tuner is None:
        return None
    from hrc_sim.agents import end_to_end_update

    agent, tuner, costs = learner.agent, learner.tuner, learner.state.costs

    def update(batch: Any) -> float:
        if agent.n_updates % cfg.encoder_every:
            return agent.update(batch)
        tuner.set_lr(agent.optimizer.param_groups[0]["lr"] * cfg.encoder_lr / cfg.lr)
        t0 = time.perf_counter()
        loss = end_to_end_update(agent, tuner, batch, lat.train_win)
        _add(costs, "encoder_update_s", time.perf_counter() - t0)
        _add(costs, "encoder_updates", 1)
        return loss

    return update


def end_to_end_metrics(cfg: TrainConfig, learner: Any, lat: Any) -> dict[str, Any]:
    """For an end-to-end run: re-encode the test split with the final encoder (the held-out
    score reads it) and report the costs and how far the encoder moved; {} for a frozen run."""
    if learner.tuner is None:
        return {}
    from hrc_sim.agents.end_to_end import parameter_change
    from hrc_sim.app.pipeline import encode_episodes

    t0 = time.perf_counter()
    lat.test = encode_episodes(lat.vae, lat.test_win, batch_size=ENCODE_BATCH)
    costs = dict(learner.state.costs)
    _add(costs, "final_encode_s", time.perf_counter() - t0)
    before = getattr(learner.tuner, "pretrained", None)
    return {"end_to_end": {
        **costs,
        "encoder_change": (parameter_change(before, lat.vae.encoder)
                           if before is not None else None),
        "settings": {k: getattr(cfg, k) for k in ("encoder_lr", "encoder_vae_weight",
                                                  "encoder_every", "refresh_every")},
    }}

"""Checkpoints of ``hrc_sim.agents``: the agent, the VAEs and the replay round-trip with
``weights_only``; a bad file is one line naming it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_sim.agents import (
    AuxBetaVAE,
    CheckpointError,
    DRQNAgent,
    EpisodeReplay,
    VAEConfig,
    VAETrainConfig,
    load_vae,
    pretrain_vae,
)
from tests.agents.agent_data import BT, LAT, TINY_CFG, synthetic_windows, train_cue_agent

torch.set_num_threads(1)


def test_checkpoints_round_trip_with_weights_only(tmp_path):
    agent, _ = train_cue_agent(seed=2, iters=2)
    agent.save(tmp_path / "q.pt")
    raw = torch.load(tmp_path / "q.pt", weights_only=True)
    assert raw["kind"] == "DRQNAgent" and raw["n_updates"] == agent.n_updates
    back = DRQNAgent.load(tmp_path / "q.pt")
    lat, bt = np.ones((3, LAT), np.float32), np.zeros(BT, np.float32)
    agent.reset()
    np.testing.assert_array_equal(agent.q_values(lat, bt), back.q_values(lat, bt))
    assert back.rng.random() == agent.rng.random()  # sampling RNG resumes where it was
    for (k, va), vb in zip(agent.optimizer.state_dict()["state"].items(),
                           back.optimizer.state_dict()["state"].values(), strict=True):
        assert torch.equal(va["exp_avg"], vb["exp_avg"]), k
    assert len(EpisodeReplay.from_state_dict(EpisodeReplay(LAT, BT).state_dict())) == 0

    vae = pretrain_vae(synthetic_windows(16), VAEConfig(**TINY_CFG),
                       VAETrainConfig(epochs=1, batch_size=8), progress=False)
    vae.save(tmp_path / "vae.pt")
    w = torch.from_numpy(synthetic_windows(4, seed=1))
    torch.testing.assert_close(load_vae(tmp_path / "vae.pt").encode(w)[0], vae.encode(w)[0])
    aux = AuxBetaVAE(VAEConfig(**TINY_CFG), n_classes=3).eval()
    aux.save(tmp_path / "aux.pt")
    aux2 = load_vae(tmp_path / "aux.pt")
    assert isinstance(aux2, AuxBetaVAE)
    torch.testing.assert_close(aux2.eval().classify(w), aux.classify(w))

    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="bad.pt: not a readable checkpoint") as err:
        DRQNAgent.load(tmp_path / "bad.pt")
    assert "\n" not in str(err.value)
    with pytest.raises(CheckpointError, match="expected 'DRQNAgent'"):
        DRQNAgent.load(tmp_path / "vae.pt")

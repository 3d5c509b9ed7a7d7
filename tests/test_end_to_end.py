"""End-to-end training (``--end-to-end``): the Q-loss reaches and moves the encoder, the run
folder holds the fine-tuned encoder and evaluate uses it, resume restores it, old run folders
still load, and the supervised baselines can train their encoder too. Tiny real runs."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from hrc_sim import agents
from hrc_sim.agents import (
    BetaVAE,
    DRQNAgent,
    DRQNConfig,
    EncoderTuner,
    EpisodeReplay,
    VAEConfig,
    encode_windows,
    end_to_end_update,
)
from hrc_sim.app.run import load_run_config, load_run_vae
from hrc_sim.app.train import TrainConfig, train

torch.set_num_threads(1)
TINY = (-1, 0, 1, 0, 3)  # 5 joints


def _windows(n_eps: int, length: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, 25)[None, :, None]
    out = []
    for _ in range(n_eps):
        phase = rng.uniform(0, 2 * np.pi, (length, 1, 1, 1))
        out.append((0.2 * np.sin(2 * np.pi * t[None] + phase)
                    + rng.normal(0, 0.05, (length, 3, 25, 5))).astype(np.float32))
    return out


def _tiny_e2e(vae_weight: float = 0.0):
    vae = BetaVAE(VAEConfig(parents=TINY, center=0, latent_dim=3, channels=(4, 4, 4, 4)), seed=1)
    wins = _windows(6, 5)
    vae.set_normalization(np.concatenate(wins))
    agent = DRQNAgent(DRQNConfig(latent_dim=3, bt_dim=2, n_actions=3, hidden=8, dense=8,
                                 all_actions=True), seed=0)
    replay = EpisodeReplay(3, 2)
    lat = [encode_windows(vae, w) for w in wins]
    rng = np.random.default_rng(0)
    for k in range(len(wins)):
        n = 3 + k % 3
        table = rng.normal(0, 1, (n, 3)).astype(np.float32)
        actions = np.zeros(n, np.int64)
        actions[-1] = 1
        rewards = np.zeros(n, np.float32)
        rewards[-1] = table[-1, 1]
        replay.add_episode(lat[k][:n], np.ones(2, np.float32), actions, rewards, table=table,
                           source=k)
    return vae, wins, agent, replay, EncoderTuner(vae, lr=1e-2, vae_weight=vae_weight)


def test_the_q_loss_gradient_reaches_the_encoder_and_only_the_encoder_moves():
    vae, wins, agent, replay, tuner = _tiny_e2e()
    batch = replay.sample(np.random.default_rng(1), 8)
    # the re-encoded latents are the cached ones of the same encoder (BatchNorm in eval mode)
    obs, reg = tuner.observations(batch.obs, wins, batch.sources, batch.lengths)
    assert reg.item() == 0.0
    valid = torch.arange(obs.shape[1]) < batch.lengths[:, None]
    assert torch.allclose(obs[valid], batch.obs[valid], atol=1e-5)
    loss = agent.loss(replace(batch, obs=obs))
    loss.backward()
    grads = [p.grad for p in vae.encoder.parameters()]
    assert all(g is not None for g in grads) and sum(float(g.abs().sum()) for g in grads) > 0
    assert all(p.grad is None for p in vae.decoder.parameters())
    enc0 = {k: v.clone() for k, v in vae.encoder.state_dict().items()}
    dec0 = {k: v.clone() for k, v in vae.decoder.state_dict().items()}
    q0 = {k: v.clone() for k, v in agent.online.state_dict().items()}
    end_to_end_update(agent, tuner, batch, wins)
    enc, dec = vae.encoder.state_dict(), vae.decoder.state_dict()
    assert any(not torch.equal(enc0[k], enc[k]) for k in enc if "running" not in k)
    assert all(torch.equal(enc0[k], enc[k]) for k in enc if "running" in k)  # BN stats frozen
    assert all(torch.equal(dec0[k], dec[k]) for k in dec)
    assert any(not torch.equal(q0[k], v) for k, v in agent.online.state_dict().items())
    assert agent.n_updates == 1 and tuner.n_updates == 1
    # the VAE-loss regulariser adds a positive term and changes the encoder's step
    vae2, wins2, agent2, replay2, tuner2 = _tiny_e2e(vae_weight=0.5)
    batch2 = replay2.sample(np.random.default_rng(1), 8)
    _, reg2 = tuner2.observations(batch2.obs, wins2, batch2.sources, batch2.lengths)
    assert reg2.item() > 0


def test_replay_latents_are_replaced_by_source_and_survive_a_state_round_trip():
    vae, wins, agent, replay, tuner = _tiny_e2e()
    new = [np.full((len(w), 3), float(k), np.float32) for k, w in enumerate(wins)]
    replay.replace_latents(new)
    back = EpisodeReplay.from_state_dict(replay.state_dict())
    batch = back.sample(np.random.default_rng(0), 100)
    for b, (src, n) in enumerate(zip(batch.sources.tolist(), batch.lengths.tolist(),
                                     strict=True)):
        assert torch.all(batch.obs[b, :n, :3] == float(src))
        assert torch.all(batch.obs[b, :n, 3:] == 1.0)
    with pytest.raises(agents.ShapeError, match="source"):
        r = EpisodeReplay(3, 2)
        r.add_episode(np.zeros((2, 3)), np.zeros(2), np.zeros(2), np.zeros(2))
        r.replace_latents(new)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory) -> Path:
    from hrc_sim.human.mocap import default_dataset
    from hrc_sim.human.mocap.generator import GeneratorConfig

    return default_dataset(sessions=8, seed=0, cache_dir=tmp_path_factory.mktemp("data"),
                           config=GeneratorConfig(second_box_prob=0.0, max_bubbles=1,
                                                  bubble_prob=0.3), workers=1)


def _cfg(sessions: Path, out: Path, **over) -> TrainConfig:
    base = dict(out=out, data=sessions, reward="fixed", iterations=4, updates_per_iteration=3,
                batch_size=16, episodes_per_iteration=8, vae_epochs=1, vae_windows=64,
                latent_dim=4, lstm_hidden=8, curve_episodes=4, threads=1, progress=False,
                vae_cache=False, end_to_end=True, encoder_every=2, refresh_every=2,
                encoder_lr=1e-3)
    base.update(over)
    return TrainConfig(**base)


def _strip(m: dict) -> dict:
    m = {k: v for k, v in m.items() if k not in ("wall_s", "vae", "vae_s")}
    if "end_to_end" in m:
        m["end_to_end"] = {k: v for k, v in m["end_to_end"].items() if not k.endswith("_s")}
    return m


@pytest.fixture(scope="module")
def e2e_run(sessions, tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("runs") / "e2e"
    return out, train(_cfg(sessions, out))


def test_end_to_end_moves_the_encoder_and_evaluate_uses_the_fine_tuned_one(
        e2e_run, sessions, tmp_path):
    from hrc_sim.app.evaluate import main as evaluate

    run, metrics = e2e_run
    e2e = metrics["end_to_end"]
    assert e2e["encoder_updates"] == 4 * 3 / 2 and e2e["refreshes"] == 1
    assert e2e["encoder_change"] > 1e-4 and e2e["last_refresh_drift"] > 0
    tuned, pretrained = load_run_vae(run), load_run_vae(run, fine_tuned=False)
    assert torch.equal(pretrained.state_dict()["x_mean"], tuned.state_dict()["x_mean"])
    moved = [k for k, v in tuned.encoder.state_dict().items()
             if not torch.equal(v, pretrained.encoder.state_dict()[k])]
    assert moved and not any("running" in k for k in moved)
    assert all(torch.equal(v, pretrained.decoder.state_dict()[k])
               for k, v in tuned.decoder.state_dict().items())
    out = tmp_path / "eval.json"
    assert evaluate(["--checkpoint", str(run), "--reward", "fixed", "--data", str(sessions),
                     "--out", str(out)]) == 0
    ev = json.loads(out.read_text())
    assert ev["episodes"] == metrics["heldout_episodes"]
    assert ev["mean_reward_s"] == pytest.approx(metrics["heldout_mean_reward_s"], abs=1e-6)
    from hrc_sim.app.pipeline import LearnerPolicy
    from hrc_sim.app.run import run_envs

    policy = LearnerPolicy(run, run_envs(load_run_config(run))[1])
    assert all(torch.equal(v, tuned.state_dict()[k]) for k, v in policy.vae.state_dict().items())


def test_a_frozen_run_keeps_its_encoder(sessions, tmp_path):
    m = train(_cfg(sessions, tmp_path / "frozen", end_to_end=False, iterations=2))
    assert "end_to_end" not in m
    ck = agents.load_checkpoint(tmp_path / "frozen" / "checkpoint.pt")
    assert "encoder" not in ck
    tuned, pretrained = load_run_vae(tmp_path / "frozen"), agents.load_vae(
        str(tmp_path / "frozen" / "vae.pt"))
    assert all(torch.equal(v, pretrained.state_dict()[k]) for k, v in tuned.state_dict().items())


def test_resume_of_an_end_to_end_run_restores_the_encoder(e2e_run, sessions, tmp_path,
                                                           stop_training_after):
    full_run, full = e2e_run
    stop_training_after(_cfg(sessions, tmp_path / "cut"), 3)
    # iteration 3 ran on the latents refreshed at iteration 2: resuming must not re-encode them
    resumed = train(_cfg(sessions, tmp_path / "cut", resume=True))
    assert _strip(resumed) == _strip(full)
    a, b = load_run_vae(full_run), load_run_vae(tmp_path / "cut")
    assert all(torch.equal(v, b.state_dict()[k]) for k, v in a.state_dict().items())


def test_old_run_folders_load_with_the_end_to_end_settings_off(e2e_run, tmp_path):
    from hrc_sim.app.config import ADDED_LATER, config_json
    from hrc_sim.app.sweep import job_state, parse_sweep

    run, _ = e2e_run
    old = tmp_path / "old"
    shutil.copytree(run, old)
    cfg = json.loads((old / "config.json").read_text())
    cfg["end_to_end"] = False
    for key in ADDED_LATER:
        cfg.pop(key)
    (old / "config.json").write_text(json.dumps(cfg))
    rc = load_run_config(old)
    assert rc["end_to_end"] is False and rc["encoder_every"] == TrainConfig.encoder_every
    assert rc["motion"] == "v1"  # runs from before motion styles were made in v1
    # its VAE is vae.pt (the checkpoint's fine-tuned one is not read for a frozen config)
    pre = agents.load_vae(str(old / "vae.pt"))
    assert all(torch.equal(v, pre.state_dict()[k]) for k, v in load_run_vae(old).state_dict()
               .items())
    default = config_json(TrainConfig())
    # the sweep that finds it names what the old folder reads as (motion v1 since v2 is default)
    over = {k: v for k, v in rc.items() if k not in ("out", "resume", "progress", "seed")
            and v != default[k]}
    assert over.get("motion") == "v1"
    sweep = parse_sweep({"name": "t", "out": str(tmp_path), "base": over, "seeds": [cfg["seed"]]},
                        "test")
    job = sweep.jobs[0]
    shutil.copytree(old, tmp_path / job.name)
    assert job_state(tmp_path / job.name, job) == "done"
    cfg["surprise"] = 1
    (old / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match="unknown key"):
        load_run_config(old)
    with pytest.raises(ValueError, match="--encoder-every"):
        TrainConfig(encoder_every=0).validate()


def test_end_to_end_baselines_train_their_own_encoder_copy(e2e_run):
    from hrc_sim.app.baselines import BaselineConfig, run_baselines

    run, metrics = e2e_run
    cfg = BaselineConfig(methods=("both",), updates=6, n_samples=2, dense=8,
                         thresholds=(0.3, 0.9), end_to_end=True, encoder_lr=1e-2)
    res = run_baselines(run, cfg)
    saved = json.loads((run / "baselines_e2e.json").read_text())
    assert saved["frozen_encoder"] is False and saved["rl_end_to_end"] is True
    assert not (run / "baselines.json").exists()
    # RL is scored with the run's own fine-tuned encoder, as in training's held-out score
    assert res["rl"]["mean_reward_s"] == pytest.approx(metrics["heldout_mean_reward_s"], abs=1e-6)
    assert res["methods"]["both"]["encode_s"] > 0
    assert res["methods"]["both"]["encoder_change"] > 1e-4  # its copy of vae.pt moved

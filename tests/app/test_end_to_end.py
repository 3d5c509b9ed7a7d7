"""End-to-end training (``--end-to-end``): the run folder holds the fine-tuned encoder and
evaluate uses it, resume restores it, old run folders still load, and the supervised baselines
can train their encoder too. Tiny real runs (the update itself: agents/test_end_to_end.py)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
import torch

from hrc_sim import agents
from hrc_sim.app.run import load_run_config, load_run_vae
from hrc_sim.app.train import TrainConfig, train

torch.set_num_threads(1)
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

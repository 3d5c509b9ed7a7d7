"""Tiny real training runs of ``python -m hrc_sim.train`` and evaluation of the result."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from hrc_sim import agents
from hrc_sim.app.train import TrainConfig, main, train

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def sessions(tmp_path_factory) -> Path:
    """Eight short sessions (one box each, at most one bubble): p6 and p7 are the test split,
    and each run below encodes about a third of the windows that full-length sessions hold."""
    out = tmp_path_factory.mktemp("sessions")
    res = subprocess.run([sys.executable, "-m", "hrc_sim.mocap", "generate", "--sessions", "8",
                          "--seed", "3", "--second-box-prob", "0", "--max-bubbles", "1",
                          "--bubble-prob", "0.3", "--workers", "1", "--no-progress",
                          "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return out


def _cfg(sessions: Path, out: Path, **over) -> TrainConfig:
    base = dict(out=out, data=sessions, reward="fixed", iterations=3, updates_per_iteration=4,
                batch_size=32, episodes_per_iteration=8, vae_epochs=1, vae_windows=300,
                latent_dim=4, lstm_hidden=8, curve_episodes=20, threads=1, progress=False,
                vae_cache=False)
    base.update(over)
    return TrainConfig(**base)


def _strip(m: dict) -> dict:
    return {k: v for k, v in m.items() if k not in ("wall_s", "vae", "vae_s")}


def test_tiny_run_writes_every_output_and_is_deterministic(sessions, tmp_path):
    m1 = train(_cfg(sessions, tmp_path / "a"))
    run = tmp_path / "a"
    for name in ("config.json", "metrics.json", "vae.pt", "checkpoint.pt", "learning_curve.png"):
        assert (run / name).is_file(), name
    assert list((run / "tensorboard").glob("events.out.tfevents.*"))
    saved = json.loads((run / "metrics.json").read_text())
    for key in ("heldout_mean_reward_s", "heldout_ci95_s", "oracle_mean_reward_s",
                "random_mean_reward_s", "reactive_mean_reward_s", "curve", "wall_s"):
        assert key in saved, key
    assert [p["iteration"] for p in saved["curve"]] == [1, 2, 3]
    assert saved["curve"][0]["epsilon"] == 1.0 and saved["reactive_mean_reward_s"] == 0.0
    assert saved["oracle_mean_reward_s"] > 1.0 > saved["random_mean_reward_s"]
    assert saved["heldout_contacts"] is None  # the fixed table forecasts no contacts
    assert json.loads((run / "config.json").read_text())["latent_dim"] == 4
    m2 = train(_cfg(sessions, tmp_path / "b"))
    assert _strip(m1) == _strip(m2)
    m3 = train(_cfg(sessions, tmp_path / "c", seed=1))
    assert _strip(m3)["curve"] != _strip(m1)["curve"]


def test_a_timing_run_counts_the_contacts_its_choices_forecast(sessions, tmp_path, capsys):
    """Under the (safe) timing rewards the held-out episodes carry the contact forecast: the
    run counts the episodes whose greedy choice has one (at most every one of them),
    writes it to metrics.json and prints it in its final line."""
    from hrc_sim.app.train import _report

    cfg = _cfg(sessions, tmp_path / "safe", reward="timing")
    m = train(cfg)
    saved = json.loads((tmp_path / "safe" / "metrics.json").read_text())
    n = saved["heldout_contacts"]
    assert isinstance(n, int) and 0 <= n <= saved["heldout_episodes"] and n == m["heldout_contacts"]
    assert saved["reward_model"] == "timing"
    _report(cfg, m)
    assert f"contact forecast in {n} of {saved['heldout_episodes']}" in capsys.readouterr().out


def test_the_vae_cache_is_reused_only_for_the_same_windows_settings_and_seed(
        sessions, tmp_path, monkeypatch):
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "cache"))
    entries = lambda: sorted((tmp_path / "cache" / "vae").glob("*.pt"))  # noqa: E731
    plain = train(_cfg(sessions, tmp_path / "plain"))
    a = train(_cfg(sessions, tmp_path / "a", vae_cache=True))
    assert len(entries()) == 1
    first = entries()[0]
    assert _strip(a) == _strip(plain)  # the cached VAE is the one pretraining gives
    b = train(_cfg(sessions, tmp_path / "b", vae_cache=True, lstm_hidden=16))
    assert len(entries()) == 1 and b["vae"] == "cache"  # another LSTM size reuses it
    va = agents.load_vae(str(tmp_path / "a" / "vae.pt")).state_dict()
    vb = agents.load_vae(str(tmp_path / "b" / "vae.pt")).state_dict()
    assert all(torch.equal(va[k], vb[k]) for k in va)
    assert b["curve"] != a["curve"]
    train(_cfg(sessions, tmp_path / "c", vae_cache=True, seed=1))
    train(_cfg(sessions, tmp_path / "d", vae_cache=True, vae_windows=200))
    train(_cfg(sessions, tmp_path / "t", vae_cache=True, threads=2))
    # another seed, window sample or thread count (float sums in another order): new entries
    assert len(entries()) == 4
    first.write_bytes(b"damaged")
    again = train(_cfg(sessions, tmp_path / "e", vae_cache=True))  # damaged entries are redone
    assert _strip(again) == _strip(a) and len(entries()) == 4


def test_resume_after_a_stop_continues_from_the_last_iteration(sessions, tmp_path,
                                                                stop_training_after):
    full = train(_cfg(sessions, tmp_path / "full"))
    stop_training_after(_cfg(sessions, tmp_path / "cut"), 1)
    assert not (tmp_path / "cut" / "metrics.json").exists()
    resumed = train(_cfg(sessions, tmp_path / "cut", resume=True))
    assert _strip(resumed) == _strip(full)


def test_cli_refuses_bad_runs_in_one_line(sessions, tmp_path, capsys):
    assert main(["--data", str(sessions), "--out", str(tmp_path / "r"), "--resume",
                 "--no-progress"]) == 1
    assert "nothing to resume" in capsys.readouterr().err
    assert main(["--data", str(sessions), "--iterations", "0", "--out",
                 str(tmp_path / "r")]) == 1
    assert "--iterations must be >= 1" in capsys.readouterr().err
    run = tmp_path / "bad"
    train(_cfg(sessions, run, iterations=1))
    (run / "checkpoint.pt").write_bytes(b"not a checkpoint")
    cfg = _cfg(sessions, run, iterations=1, resume=True)
    with pytest.raises(agents.CheckpointError, match="checkpoint.pt: not a readable checkpoint"):
        train(cfg)


def test_evaluate_cli_on_a_checkpoint_matches_the_run(sessions, tmp_path):
    run = tmp_path / "run"
    metrics = train(_cfg(sessions, run))
    out = tmp_path / "eval.json"
    res = subprocess.run([sys.executable, "-m", "hrc_sim.evaluate", "--checkpoint", str(run),
                          "--split", "test", "--reward", "fixed", "--data", str(sessions),
                          "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    ev = json.loads(out.read_text())
    assert ev["episodes"] == metrics["heldout_episodes"]
    assert ev["mean_reward_s"] == pytest.approx(metrics["heldout_mean_reward_s"], abs=1e-6)
    for policy, expected in (("reactive", 0.0), ("oracle", metrics["oracle_mean_reward_s"])):
        res = subprocess.run([sys.executable, "-m", "hrc_sim.evaluate", "--policy", policy,
                              "--reward", "fixed", "--data", str(sessions), "--out", str(out)],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stderr
        assert json.loads(out.read_text())["mean_reward_s"] == pytest.approx(expected)


def test_the_q_learning_rate_decays_over_the_second_half():
    from hrc_sim.app.train import iteration_lr

    cfg = TrainConfig(iterations=10, lr=1.0, lr_decay=0.1)
    lrs = [iteration_lr(cfg, it) for it in range(10)]
    assert lrs[:6] == pytest.approx([1.0] * 6)
    assert lrs[-1] == pytest.approx(0.1)
    assert all(a > b for a, b in zip(lrs[5:], lrs[6:], strict=False))
    assert iteration_lr(TrainConfig(iterations=10, lr=0.5, lr_decay=1.0), 9) == 0.5
    with pytest.raises(ValueError, match="--lr-decay"):
        TrainConfig(lr_decay=0.0).validate()

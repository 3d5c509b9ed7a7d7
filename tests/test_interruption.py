"""``python -m hrc_sim.train`` killed with SIGKILL and rerun with ``--resume`` ends where an
uninterrupted run of the same seed ends, byte for byte (wall_s aside).

One run folder is killed twice: first during VAE pretraining (config.json written, no checkpoint
yet: the rerun must start that run over), then at a random moment after its first checkpoint
(the rerun continues from the last finished iteration). The resumed run's metrics.json must equal
the uninterrupted run's; since the first rerun started from scratch in a separate process, this
is also the check that the same seed gives bit-identical training outputs on the CPU.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from hrc_sim.mocap.generator import generate_sessions

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--iterations", "4", "--updates-per-iteration", "4", "--batch-size", "32",
        "--episodes-per-iteration", "8", "--vae-epochs", "1", "--vae-windows", "300",
        "--latent-dim", "4", "--lstm-hidden", "8", "--curve-episodes", "20", "--threads", "1",
        "--no-progress", "--reward", "fixed", "--no-vae-cache"]


def _cmd(data: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "hrc_sim.train", "--data", str(data), "--out", str(out),
            *TINY, *extra]


def _env(tmp: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "HRC_SIM_CACHE": str(tmp / "cache")}


def _finish(cmd: list[str], env: dict[str, str]) -> None:
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 0, res.stderr[-2000:]


def _kill_when(cmd: list[str], env: dict[str, str], ready, delay_s: float) -> None:
    """Start ``cmd``, wait until ``ready()``, then ``delay_s`` more, and SIGKILL it."""
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        t0 = time.monotonic()
        while not ready():
            if proc.poll() is not None:
                pytest.fail(f"run ended (exit {proc.returncode}) before the kill point: "
                            f"{proc.stderr.read().decode()[-1500:]}")
            if time.monotonic() - t0 > 240:
                pytest.fail("the kill point never came")
            time.sleep(0.01)
        time.sleep(delay_s)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
        proc.stderr.close()


def _without_wall(path: Path) -> str:
    doc = json.loads(path.read_text())
    for key in ("wall_s", "vae", "vae_s"):  # timing, and where the VAE came from
        doc.pop(key)
    return json.dumps(doc, indent=1)


def test_sigkill_then_resume_matches_an_uninterrupted_run(tmp_path: Path) -> None:
    data = tmp_path / "sessions"
    generate_sessions(8, 3, data, workers=1)
    env = _env(tmp_path)
    full = tmp_path / "full"
    _finish(_cmd(data, full), env)

    cut = tmp_path / "cut"
    ckpt = cut / "checkpoint.pt"
    # 1. during VAE pretraining: config.json exists, vae.pt and checkpoint.pt do not yet
    _kill_when(_cmd(data, cut), env, lambda: (cut / "config.json").is_file(), 0.0)
    assert not ckpt.exists() and not (cut / "metrics.json").exists()
    # 2. the rerun starts over; killed at a random moment after its first checkpoint
    delay = random.uniform(0.0, 1.5)
    _kill_when(_cmd(data, cut, "--resume"), env, ckpt.is_file, delay)
    if not (cut / "metrics.json").exists():
        done = torch.load(ckpt, weights_only=True)["iteration"]
        assert 1 <= done <= 4, (done, delay)
    # 3. the rerun finishes from the last checkpoint
    _finish(_cmd(data, cut, "--resume"), env)
    assert _without_wall(cut / "metrics.json") == _without_wall(full / "metrics.json"), delay
    assert not [p.name for p in cut.glob(".*tmp*")]


def test_stop_between_vae_and_first_checkpoint_resumes_to_the_same_metrics(tmp_path, monkeypatch):
    """vae.pt finished but no checkpoint yet: ``--resume`` reuses the VAE, same result."""
    import agents
    from hrc_sim.app.train import TrainConfig, train

    torch.set_num_threads(1)
    data = tmp_path / "sessions"
    generate_sessions(8, 3, data, workers=1)
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "cache"))

    def cfg(out: Path, **over) -> TrainConfig:
        return TrainConfig(out=out, data=data, reward="fixed", iterations=2,
                           updates_per_iteration=4, batch_size=32, episodes_per_iteration=8,
                           vae_epochs=1, vae_windows=300, latent_dim=4, lstm_hidden=8,
                           curve_episodes=20, threads=1, progress=False, vae_cache=False,
                           **over)

    full = train(cfg(tmp_path / "full"))
    real = agents.save_checkpoint

    def crash_on_first_run_checkpoint(obj, path):
        if obj.get("kind") == "TrainRun":
            raise OSError(28, "No space left on device", str(path))
        real(obj, path)

    monkeypatch.setattr(agents, "save_checkpoint", crash_on_first_run_checkpoint)
    with pytest.raises(OSError, match="No space left"):
        train(cfg(tmp_path / "cut"))
    monkeypatch.setattr(agents, "save_checkpoint", real)
    assert (tmp_path / "cut" / "vae.pt").is_file()
    assert not (tmp_path / "cut" / "checkpoint.pt").exists()
    resumed = train(cfg(tmp_path / "cut", resume=True))
    assert resumed["vae"] == "resumed" and full["vae"] == "pretrained"
    skip = ("wall_s", "vae", "vae_s")
    assert {k: v for k, v in resumed.items() if k not in skip} == \
        {k: v for k, v in full.items() if k not in skip}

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

from hrc_sim.human.mocap.generator import GeneratorConfig, generate_sessions

ROOT = Path(__file__).resolve().parents[2]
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


@pytest.fixture(scope="module")
def sessions(tmp_path_factory) -> Path:
    """Eight short sessions (one box each, at most one bubble; p6 and p7 the test split), read
    only: a run on them spends as long between its first checkpoint and its metrics as on
    full-length ones, and a third as long encoding before."""
    data = tmp_path_factory.mktemp("sessions")
    generate_sessions(8, 3, data, GeneratorConfig(second_box_prob=0.0, max_bubbles=1,
                                                  bubble_prob=0.3), workers=1)
    return data


def _without_wall(path: Path) -> str:
    doc = json.loads(path.read_text())
    for key in ("wall_s", "vae", "vae_s"):  # timing, and where the VAE came from
        doc.pop(key)
    return json.dumps(doc, indent=1)


def test_sigkill_then_resume_matches_an_uninterrupted_run(sessions: Path, tmp_path: Path) -> None:
    data = sessions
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


def test_stop_between_vae_and_first_checkpoint_resumes_to_the_same_metrics(sessions, tmp_path,
                                                                           monkeypatch):
    """vae.pt finished but no checkpoint yet: ``--resume`` reuses the VAE, same result."""
    from hrc_sim import agents
    from hrc_sim.app.train import TrainConfig, train

    torch.set_num_threads(1)
    data = sessions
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


def _tiny_argv(data: Path, out: Path) -> list[str]:
    """conftest's tiny_run as flags of ``python -m hrc_sim.train``."""
    return ["--data", str(data), "--reward", "fixed", "--iterations", "2",
            "--updates-per-iteration", "3", "--batch-size", "16", "--episodes-per-iteration", "8",
            "--vae-epochs", "1", "--vae-windows", "64", "--latent-dim", "4", "--lstm-hidden", "8",
            "--curve-episodes", "4", "--threads", "1", "--no-progress", "--out", str(out)]


def _interrupt_at(monkeypatch, iteration: int) -> None:
    """Ctrl-C right after the checkpoint of ``iteration`` is written (undone by monkeypatch)."""
    from hrc_sim import agents

    real = agents.save_checkpoint

    def save_then_stop(obj, path):
        real(obj, path)
        if obj.get("kind") == "TrainRun" and obj["iteration"] == iteration:
            monkeypatch.setattr(agents, "save_checkpoint", real)
            raise KeyboardInterrupt

    monkeypatch.setattr(agents, "save_checkpoint", save_then_stop)


def _refusals(run: Path, tmp_path: Path, capsys) -> list[str]:
    """What evaluate, baselines, adapt and render say of ``run`` (each must refuse it)."""
    from hrc_sim.app import adapt, baselines, evaluate, render

    codes = [evaluate.main(["--checkpoint", str(run), "--out", str(tmp_path / "e.json")]),
             baselines.main([str(run)]),
             adapt.main(["--checkpoint", str(run), "--partner", "p6", "--out",
                         str(tmp_path / "adapt")])]
    with pytest.raises(render.RenderError) as info:
        render.setup(None, run, 0)
    lines = capsys.readouterr().err.strip().splitlines() + [str(info.value)]
    assert codes == [1, 1, 1] and len(lines) == 4, lines
    assert not (tmp_path / "e.json").exists() and not (tmp_path / "adapt").exists()
    return lines


def test_an_interrupted_run_is_refused_until_resumed_from_its_own_settings(
        tiny_run, tmp_path, monkeypatch, capsys) -> None:
    """Ctrl-C leaves checkpoint.pt and vae.pt but no metrics.json: the commands that read a run
    refuse it (unless --allow-unfinished); ``--resume --out RUN`` alone finishes it as the
    uninterrupted run ends, and ``--iterations`` may be raised to train longer."""
    from hrc_sim.app import evaluate
    from hrc_sim.app.run import load_run_config
    from hrc_sim.app.train import main

    cut = tmp_path / "cut"
    _interrupt_at(monkeypatch, 1)
    assert main(_tiny_argv(Path(load_run_config(tiny_run)["data"]), cut)) == 130
    err = capsys.readouterr().err.strip()
    assert err == f"interrupted; resume with: python -m hrc_sim.train --resume --out {cut}"
    assert (cut / "checkpoint.pt").is_file() and not (cut / "metrics.json").exists()
    for line in _refusals(cut, tmp_path, capsys):
        assert f"{cut}: an unfinished training run" in line and "--allow-unfinished" in line
    assert evaluate.main(["--checkpoint", str(cut), "--allow-unfinished",
                          "--out", str(tmp_path / "e.json")]) == 0

    resume = ["--resume", "--out", str(cut), "--no-progress"]
    assert main([*resume, "--seed", "5"]) == 1
    assert main([*resume, "--iterations", "1"]) == 1
    errs = capsys.readouterr().err.strip().splitlines()
    assert "different settings: seed (saved 0, given 5)" in errs[-2]
    assert "iterations (saved 2, given 1)" in errs[-1]
    assert main(resume) == 0
    skip = ("wall_s", "vae", "vae_s")
    done, full = (json.loads((r / "metrics.json").read_text()) for r in (cut, tiny_run))
    assert {k: v for k, v in done.items() if k not in skip} == \
        {k: v for k, v in full.items() if k not in skip}

    _interrupt_at(monkeypatch, 3)  # longer: unfinished again until iteration 4 is written
    assert main([*resume, "--iterations", "4"]) == 130
    assert not (cut / "metrics.json").exists()
    assert main([*resume, "--iterations", "4"]) == 0
    assert len(json.loads((cut / "metrics.json").read_text())["curve"]) == 4
    assert load_run_config(cut)["iterations"] == 4


@pytest.mark.parametrize("script, flag", [("adaptation", "--runs"), ("adaptation_tune", "--run"),
                                          ("learner_diagnosis", "--vae-run"),
                                          ("safety", "--run")])
def test_benchmarks_refuse_an_unfinished_run(tiny_run, tmp_path, script, flag) -> None:
    """A run folder without metrics.json (training interrupted) is refused in one line, before
    any work, by the benchmark scripts that read a run."""
    import shutil

    run = tmp_path / "cut"
    shutil.copytree(tiny_run, run)
    (run / "metrics.json").unlink()
    (path,) = (ROOT / "benchmarks").glob(f"*/{script}.py")
    res = subprocess.run([sys.executable, str(path), flag,
                          str(run)], capture_output=True, text=True, timeout=300,
                         env=_env(tmp_path), cwd=tmp_path)  # default outputs: under tmp_path
    err = res.stderr.strip()
    assert res.returncode == 1 and "\n" not in err, err
    assert err.startswith(f"error: {run}: an unfinished training run"), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut"]  # nothing written


def test_safety_plays_a_run_on_its_own_data(tiny_run) -> None:
    """``benchmarks/studies/safety.py --run`` scored a run on the synthetic set whatever its
    data."""
    import argparse

    sys.path.insert(0, str(ROOT / "benchmarks" / "studies"))
    try:
        from safety import _data_of
    finally:
        sys.path.remove(str(ROOT / "benchmarks" / "studies"))
    from hrc_sim.app.run import env_kwargs, load_run_config

    args = argparse.Namespace(run=tiny_run, sessions=200, allow_unfinished=False)
    assert _data_of(args) == env_kwargs(load_run_config(tiny_run))
    assert _data_of(argparse.Namespace(run=None, sessions=8)) == {"sessions": 8}

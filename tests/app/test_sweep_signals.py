"""SIGTERM or SIGINT to ``python -m hrc_sim.sweep`` ends its workers, and a rerun resumes.

A real tiny sweep (two training jobs in two worker processes) runs as a subprocess in a session
of its own; once both jobs have written their first checkpoint the driver alone gets the
signal. Afterwards no process of that session may remain (workers, anything they started,
multiprocessing's helpers), read from ``/proc``; the jobs' checkpoints are there, and running the
same sweep again resumes them from those checkpoints and finishes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from hrc_sim.app.sweep import job_state, load_sweep, run_sweep
from hrc_sim.human.mocap import default_dataset
from hrc_sim.human.mocap.generator import GeneratorConfig

ROOT = Path(__file__).resolve().parents[2]
ITERATIONS = 30
"""Long enough that neither job can finish before the other writes its first checkpoint: on a
quiet machine one job was 4-5 iterations ahead by then (with 6, a job sometimes finished)."""

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs /proc")


def _session_members(sid: int) -> list[int]:
    """Pids of the live (not zombie) processes whose session is ``sid`` (``/proc/<pid>/stat``)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended meanwhile
            continue
        state, session = fields[0], int(fields[3])
        if session == sid and state != "Z":
            out.append(int(stat.parent.name))
    return out


def _wait(predicate, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.1)
    return predicate()


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory) -> Path:
    cfg = GeneratorConfig(second_box_prob=0.0, max_bubbles=1, bubble_prob=0.3)
    return default_dataset(sessions=8, seed=0, config=cfg,
                           cache_dir=tmp_path_factory.mktemp("data"), workers=1)


def _sweep_file(tmp_path: Path, data: Path) -> Path:
    base = {"data": str(data), "reward": "fixed", "iterations": ITERATIONS,
            "updates_per_iteration": 40, "batch_size": 32, "episodes_per_iteration": 8,
            "vae_epochs": 1, "vae_windows": 64, "latent_dim": 4, "curve_episodes": 4,
            "threads": 1, "vae_cache": False}
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps({"name": "sig", "out": str(tmp_path / "out"), "base": base,
                                "grid": {"lstm_hidden": [8, 12]}, "seeds": [0]}))
    return path


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_stop_signal_ends_every_worker_and_a_rerun_resumes(tiny_data, tmp_path, signum,
                                                              monkeypatch):
    config = _sweep_file(tmp_path, tiny_data)
    sweep = load_sweep(config)
    checkpoints = [sweep.out / j.name / "checkpoint.pt" for j in sweep.jobs]
    env = {**os.environ, "HRC_SIM_CACHE": str(tmp_path / "cache"), "PYTHONUNBUFFERED": "1"}
    driver = subprocess.Popen([sys.executable, "-m", "hrc_sim.sweep", str(config), "--jobs", "2"],
                              cwd=ROOT, env=env, start_new_session=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        started = _wait(lambda: all(c.is_file() for c in checkpoints), 240)
        workers = [p for p in _session_members(driver.pid) if p != driver.pid]
        assert started and driver.poll() is None, driver.communicate(timeout=60)
        assert len(workers) >= 2, workers
        driver.send_signal(signum)
        out, err = driver.communicate(timeout=60)
    finally:
        if driver.poll() is None:
            os.killpg(driver.pid, signal.SIGKILL)
            driver.wait()
    assert driver.returncode == 128 + signum, (driver.returncode, err[-2000:])
    assert f"stopped by {signal.Signals(signum).name}" in err
    assert "Traceback" not in err, err[-2000:]
    # every worker (and whatever else ran in the driver's session) is gone
    assert _wait(lambda: not _session_members(driver.pid), 10), _session_members(driver.pid)
    states = [job_state(sweep.out / j.name, j) for j in sweep.jobs]
    assert states == ["partial", "partial"], states  # stopped mid-run, checkpoints kept
    done_before = [torch.load(c, weights_only=True)["iteration"] for c in checkpoints]
    assert all(1 <= d < ITERATIONS for d in done_before), done_before

    torch.set_num_threads(1)
    logs: list[str] = []
    monkeypatch.setenv("HRC_SIM_CACHE", env["HRC_SIM_CACHE"])
    summary = run_sweep(sweep, jobs=2, log=logs.append)
    assert [j["status"] for j in summary["jobs"]] == ["done", "done"], summary
    assert "2 to run" in logs[0]
    for job in sweep.jobs:
        metrics = json.loads((sweep.out / job.name / "metrics.json").read_text())
        assert len(metrics["curve"]) == ITERATIONS
        assert metrics["vae"] == "resumed"  # the rerun continued the stopped run's folder

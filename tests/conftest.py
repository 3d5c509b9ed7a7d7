"""Shared test fixtures: the test data shipped in tests/data, and ../shared (skipped when absent).

The real mocap clips that tests read live in ``tests/data`` (see its README), so a clone without
``../shared`` runs the same clip tests as CI. The YuMi reference description stays in
``../shared`` (our MJCF is our own; its numbers are in docs/facts.md), so the two URDF comparisons
skip on a clone without it. ``HRC_SHARED_DIR`` overrides where ``../shared`` is looked for.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
import hrc_sim  # noqa: E402, F401  (first: it holds numpy's dispatch at x86-64-v3 before numpy loads)

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HRC_SHARED_DIR", ROOT.parent / "shared"))
DATA = ROOT / "tests" / "data"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The ../shared folder beside the project; tests that need it skip when it is absent."""
    if not SHARED.is_dir():
        pytest.skip("../shared is absent (a user's clone has none)")
    return SHARED


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    """Five real CMU clips in BVH, four of them trimmed to 1.25-1.67 s (tests/data/README.md)."""
    return DATA / "cmu"


@pytest.fixture(scope="session")
def yumi_urdf() -> Path:
    """The Orebro YuMi URDF that our MJCF's kinematics are checked against (in ../shared only:
    the reference description is not shipped with the project; skipped when absent)."""
    path = SHARED / "reference" / "yumi" / "orebro_yumi_description" / "yumi.urdf"
    if not path.is_file():
        pytest.skip(f"{path} is absent (the YuMi reference stays in ../shared)")
    return path


@pytest.fixture
def stop_training_after(monkeypatch: pytest.MonkeyPatch):
    """``stop(cfg, iteration)``: run ``train(cfg)`` and interrupt it (KeyboardInterrupt, as a
    user's Ctrl-C) right after the checkpoint of ``iteration`` is written, so that a test can
    resume the run from that checkpoint."""
    from hrc_sim import agents
    from hrc_sim.app.train import train

    real = agents.save_checkpoint

    def stop(cfg, iteration: int) -> None:
        def save_then_stop(obj, path):
            real(obj, path)
            if obj.get("kind") == "TrainRun" and obj["iteration"] == iteration:
                raise KeyboardInterrupt(f"stopped after iteration {iteration}")

        monkeypatch.setattr(agents, "save_checkpoint", save_then_stop)
        try:
            with pytest.raises(KeyboardInterrupt):
                train(cfg)
        finally:
            monkeypatch.setattr(agents, "save_checkpoint", real)

    return stop


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """A finished 2-iteration training run on 6 short sessions (p0 trains, p6 with 4 sessions is
    the test partner) with its saved MC-dropout baseline; trained once per test session and
    shared read-only (tests/app/test_adapt.py, test_adaptation.py,
    tests/test_benchmark_smoke.py)."""
    from hrc_sim.app.baselines import BaselineConfig, run_baselines
    from hrc_sim.app.train import TrainConfig, train
    from hrc_sim.human.mocap import default_dataset
    from hrc_sim.human.mocap.generator import GeneratorConfig

    data = default_dataset(sessions=6, seed=0, cache_dir=tmp_path_factory.mktemp("data"),
                           config=GeneratorConfig(second_box_prob=0.0, max_bubbles=1,
                                                  bubble_prob=0.3, partners=("p0", "p6", "p6")),
                           workers=1)
    out = tmp_path_factory.mktemp("runs") / "tiny"
    train(TrainConfig(out=out, data=data, reward="fixed", iterations=2, updates_per_iteration=3,
                      batch_size=16, episodes_per_iteration=8, vae_epochs=1, vae_windows=64,
                      latent_dim=4, lstm_hidden=8, curve_episodes=4, threads=1, progress=False))
    run_baselines(out, BaselineConfig(methods=("dropout",), updates=10, n_samples=3, dense=8,
                                      thresholds=(0.5, 0.9)), write=False)
    return out


@pytest.fixture()
def session_bvh(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """One generated session's BVH, with the caches under tmp_path (tests of the cache keys)."""
    from hrc_sim.human.mocap.generator import GeneratorConfig, generate_session, write_session

    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "cache"))
    bvh, _ = write_session(generate_session(6, 0, GeneratorConfig()), tmp_path / "data", 6)
    return bvh

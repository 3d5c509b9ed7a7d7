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
    import agents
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

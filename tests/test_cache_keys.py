"""Caches that notice: an entry written under other versions of the packages that compute its
bytes misses and is computed again (data set: test_data_bytes.py)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from hrc_sim.agents.stgcn import VAEConfig
from hrc_sim.agents.training import VAETrainConfig
from hrc_sim.app.vae_cache import vae_cache_path
from hrc_sim.envs.data import _cached_frames, frames_cache_dir
from hrc_sim.human.mocap import load_session
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_session, write_session
from hrc_sim.human.playback.motion import cache_path


@pytest.fixture()
def session_bvh(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "cache"))
    bvh, _ = write_session(generate_session(6, 0, GeneratorConfig()), tmp_path / "data", 6)
    return bvh


def test_frames_are_parsed_again_under_another_numpy(session_bvh: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    first, _, _ = _cached_frames(session_bvh, load_session)
    _cached_frames(session_bvh, load_session)
    assert len(list(frames_cache_dir().glob("*.npz"))) == 1  # the second read hit the cache
    monkeypatch.setattr(np, "__version__", "0.0.1")
    again, _, _ = _cached_frames(session_bvh, load_session)
    assert len(list(frames_cache_dir().glob("*.npz"))) == 2
    assert np.array_equal(first, again)


def test_retarget_key_names_mujoco_and_numpy(session_bvh: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    key = cache_path(session_bvh)
    assert cache_path(session_bvh) == key
    monkeypatch.setattr(mujoco, "__version__", "0.0.1")
    moved = cache_path(session_bvh)
    monkeypatch.setattr(np, "__version__", "0.0.1")
    assert len({key, moved, cache_path(session_bvh)}) == 3


def test_vae_key_names_torch_and_its_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    windows = np.zeros((4, 25, 21, 3), dtype=np.float32)

    def key() -> Path:
        return vae_cache_path(windows, None, VAEConfig(parents=(-1, 0), center=0), VAETrainConfig(),
                              0, 1)

    base = key()
    assert key() == base
    monkeypatch.setattr(torch.backends.cpu, "get_cpu_capability", lambda: "AVX512")
    kernels = key()
    monkeypatch.setattr(torch, "__version__", "0.0.1")
    assert len({base, kernels, key()}) == 3

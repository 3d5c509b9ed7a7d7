"""hrc_sim.human.playback.motion: the retarget cache's key names the packages that compute it."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from hrc_sim.human.playback.motion import cache_path


def test_retarget_key_names_mujoco_and_numpy(session_bvh: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    key = cache_path(session_bvh)
    assert cache_path(session_bvh) == key
    monkeypatch.setattr(mujoco, "__version__", "0.0.1")
    moved = cache_path(session_bvh)
    monkeypatch.setattr(np, "__version__", "0.0.1")
    assert len({key, moved, cache_path(session_bvh)}) == 3

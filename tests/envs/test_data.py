"""hrc_sim.envs.data: a frames cache entry written under another numpy misses and is parsed
again (the other caches: human/playback/test_motion.py, app/test_vae_cache.py; the data set:
test_data_bytes.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrc_sim.envs.data import _cached_frames, frames_cache_dir
from hrc_sim.human.mocap import load_session


def test_frames_are_parsed_again_under_another_numpy(session_bvh: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    first, _, _ = _cached_frames(session_bvh, load_session)
    _cached_frames(session_bvh, load_session)
    assert len(list(frames_cache_dir().glob("*.npz"))) == 1  # the second read hit the cache
    monkeypatch.setattr(np, "__version__", "0.0.1")
    again, _, _ = _cached_frames(session_bvh, load_session)
    assert len(list(frames_cache_dir().glob("*.npz"))) == 2
    assert np.array_equal(first, again)

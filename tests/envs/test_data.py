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


def test_many_new_sessions_are_parsed_on_workers_into_the_same_frames(tmp_path: Path,
                                                                      monkeypatch) -> None:
    """Three new sessions with the parallel threshold at 2: the workers fill the frame cache
    (one entry each) with the frames this process parses alone; a bad session's own error
    stops it, naming the file."""
    from hrc_sim.envs import data as D
    from hrc_sim.envs.data import load_sessions
    from hrc_sim.human.mocap.generator import GeneratorConfig, generate_session, write_session

    cfg = GeneratorConfig(second_box_prob=0.0, max_bubbles=1, bubble_prob=0.0)
    for i in range(3):
        write_session(generate_session(i, 0, cfg), tmp_path / "data", i)
    monkeypatch.setattr(D, "PARSE_PARALLEL_FROM", 2)
    monkeypatch.setattr("hrc_sim.util.pool.os.cpu_count", lambda: 2)
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "pooled"))
    pooled = load_sessions(tmp_path / "data", "all")
    assert len(list(frames_cache_dir().glob("*.npz"))) == 3
    monkeypatch.setattr(D, "PARSE_PARALLEL_FROM", 100)
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "alone"))
    alone = load_sessions(tmp_path / "data", "all")
    assert [s.name for s in pooled] == [s.name for s in alone]
    assert all(np.array_equal(a.frames, b.frames) for a, b in zip(pooled, alone, strict=True))
    bad = sorted((tmp_path / "data").glob("*.bvh"))[1]
    bad.write_text(bad.read_text()[:400])
    monkeypatch.setattr(D, "PARSE_PARALLEL_FROM", 2)
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "broken"))
    with pytest.raises(ValueError, match=bad.name):
        load_sessions(tmp_path / "data", "all")

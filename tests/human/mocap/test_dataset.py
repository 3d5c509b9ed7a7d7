"""hrc_sim.human.mocap.dataset: the generate command's files, and the data set cached by key."""

from __future__ import annotations

from pathlib import Path

import pytest

from hrc_sim.app.mocap import main
from hrc_sim.human.mocap import (
    GeneratorConfig,
    default_dataset,
    session_files,
)
from hrc_sim.human.mocap.dataset import dataset_cached, dataset_key


def test_cli_and_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "cli"
    assert main(["generate", "--sessions", "2", "--seed", "3", "--out", str(out),
                 "--workers", "1", "--noise-deg", "0.3"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "session_0000.bvh", "session_0000.json", "session_0001.bvh", "session_0001.json"]
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "cache"))
    cfg = GeneratorConfig(noise_deg=0.3)
    assert not dataset_cached(2, 3, cfg)
    d = default_dataset(sessions=2, seed=3, config=cfg, workers=1)
    assert dataset_cached(2, 3, cfg) and not dataset_cached(2, 4, cfg)
    assert d.parent == tmp_path / "cache" / "sessions" and d.name == dataset_key(2, 3, cfg)
    assert (d / "session_0001.bvh").read_bytes() == (out / "session_0001.bvh").read_bytes()
    stamp = (d / "manifest.json").stat().st_mtime_ns
    assert default_dataset(sessions=2, seed=3, config=cfg) == d  # cached: nothing regenerated
    assert (d / "manifest.json").stat().st_mtime_ns == stamp
    assert [p.name for p in session_files(d, "train")] == ["session_0000.bvh",
                                                           "session_0001.bvh"]
    assert session_files(d, "test") == []
    assert dataset_key(2, 4, cfg) != dataset_key(2, 3, cfg)

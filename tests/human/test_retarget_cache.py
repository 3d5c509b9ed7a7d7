"""A session retargeted once: the whole clip per cache entry, the ranges sliced from it, and
``python -m hrc_sim.mocap prepare`` filling the cache in parallel (real sessions, real IK)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hrc_sim.human.humanoid import humanoid_model, keypoint_sites
from hrc_sim.human.mocap import load_session
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_sessions
from hrc_sim.human.mocap.suit import Placement
from hrc_sim.human.playback.motion import (
    cache_path,
    cached_retarget,
    session_motion,
    suit_keypoints,
)
from hrc_sim.human.retarget import retarget

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def sessions(tmp_path_factory) -> list[Path]:
    """Two short synthetic sessions (one box each)."""
    cfg = GeneratorConfig(second_box_prob=0.0, max_bubbles=1, bubble_prob=0.3)
    return generate_sessions(2, 5, tmp_path_factory.mktemp("sessions"), cfg, workers=1)


def _sites(result) -> np.ndarray:
    """(T, K, 3) the keypoint sites of a retargeted motion (FK on its own body shape)."""
    model = humanoid_model(result.shape)
    data = mujoco.MjData(model)
    ids = [model.site(keypoint_sites()[n]).id for n in result.names]
    out = np.empty((len(result.qpos), len(ids), 3))
    for t, q in enumerate(result.qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[t] = data.site_xpos[ids]
    return out


def test_the_whole_session_retargeted_once_equals_the_per_phase_result(sessions, tmp_path):
    bvh = sessions[0]
    clip, ann = load_session(bvh)
    kp, names = suit_keypoints(clip)
    phase = ann["phases"][1]  # a phase inside the session, not at its start
    f0, f1 = int(round(phase["start_s"] * clip.fps)), int(round(phase["event_s"] * clip.fps))
    whole = cached_retarget(bvh, clip, f0, f1, cache_dir=tmp_path)
    alone = retarget(kp[f0:f1], names, clip.fps)  # the per-segment solve of before
    assert whole.qpos.shape == alone.qpos.shape
    np.testing.assert_array_equal(whole.targets, kp[f0:f1])
    # both meet the accuracy bounds on the segment, with errors alike
    for r in (whole, alone):
        assert r.mean_err < 0.01 and r.max_err < 0.06, r.summary()
    assert abs(whole.mean_err - alone.mean_err) < 0.002
    # the bodies' keypoints agree (body shapes fitted on the session vs the phase differ a
    # little, and the segment's first frames start cold)
    gap = np.linalg.norm(_sites(whole) - _sites(alone), axis=2)
    assert gap.mean() < 0.01 and np.percentile(gap, 99) < 0.03, (gap.mean(), gap.max())


def test_a_second_call_and_a_second_range_hit_the_cache(sessions, tmp_path):
    bvh = sessions[1]
    clip, _ = load_session(bvh)
    first, cached = session_motion(bvh, clip, cache_dir=tmp_path)
    assert not cached and len(first.qpos) == clip.n_frames
    path = cache_path(bvh, cache_dir=tmp_path)
    stamp = path.stat().st_mtime_ns
    again, cached = session_motion(bvh, clip, cache_dir=tmp_path)
    assert cached
    np.testing.assert_array_equal(again.qpos, first.qpos)
    part = cached_retarget(bvh, clip, 100, 300, cache_dir=tmp_path)
    np.testing.assert_array_equal(part.qpos, first.qpos[100:300])
    assert part.shape == first.shape
    assert list((tmp_path / "retarget").iterdir()) == [path]  # one file for every range
    assert path.stat().st_mtime_ns == stamp
    # a copy of the file elsewhere is the same content: the same entry
    copy = tmp_path / "elsewhere.bvh"
    copy.write_bytes(bvh.read_bytes())
    assert cache_path(copy, cache_dir=tmp_path) == path


def _prepare(*args: str, cache: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "HRC_SIM_CACHE": str(cache)}
    return subprocess.run([sys.executable, "-m", "hrc_sim.mocap", "prepare", *args], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=600)


def test_prepare_fills_the_cache_in_parallel_then_finds_it_full(sessions, tmp_path):
    data = sessions[0].parent
    run = _prepare("--data", str(data), "--jobs", "2", cache=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "2 sessions (2 retargeted, 0 cached)" in run.stdout
    assert all(cache_path(b, cache_dir=tmp_path).is_file() for b in sessions)
    again = _prepare("--data", str(data), "--jobs", "2", cache=tmp_path)
    assert again.returncode == 0 and "(0 retargeted, 2 cached)" in again.stdout


def test_prepare_reports_bad_input_in_one_line(sessions, tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    for src in sessions:
        (data / src.name).write_bytes(src.read_bytes())
    (data / "session_0009.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")
    cache = tmp_path / "cache"
    run = _prepare("--data", str(data), "--jobs", "2", "--no-progress", cache=cache)
    assert run.returncode == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "session_0009.bvh" in lines[0]
    # what was finished stays, complete; no temporary file is left
    kept = list((cache / "retarget").iterdir()) if (cache / "retarget").is_dir() else []
    assert all(k.suffix == ".npz" and not k.name.startswith(".") for k in kept), kept
    missing = _prepare("--data", str(tmp_path / "nothing"), cache=cache)
    assert missing.returncode == 2
    assert missing.stderr.strip() == f"error: {tmp_path / 'nothing'}: no such folder"
    empty = tmp_path / "empty"
    empty.mkdir()
    none = _prepare("--data", str(empty), cache=cache)
    assert none.returncode == 2 and none.stderr.strip().count("\n") == 0
    assert "no .bvh file" in none.stderr
    bad_jobs = _prepare("--data", str(data), "--jobs", "0", cache=cache)
    assert bad_jobs.returncode == 2 and "--jobs must be at least 1" in bad_jobs.stderr


def test_a_recording_placed_elsewhere_in_the_cell_is_another_entry(sessions, tmp_path):
    """The key follows the annotation's placement, and a solve without a clip (``prepare``)
    retargets the motion the player shows: moved into the cell, not the room-frame BVH."""
    src = sessions[1]
    placed = tmp_path / "rec" / "recording.bvh"
    placed.parent.mkdir()
    placed.write_bytes(src.read_bytes())
    ann = json.loads(src.with_suffix(".json").read_text())
    ann["placement"] = {"offset": [0.4, -0.3], "heading_deg": 25.0}
    placed.with_suffix(".json").write_text(json.dumps(ann))
    cache = tmp_path / "cache"
    assert cache_path(placed, cache_dir=cache) != cache_path(src, cache_dir=cache)
    first, cached = session_motion(placed, cache_dir=cache)  # as prepare calls it
    assert not cached
    clip, _ = load_session(placed)  # as the player calls it: the placed clip
    again, cached = session_motion(placed, clip, cache_dir=cache)
    assert cached
    raw_kp, _ = suit_keypoints(load_session(src)[0])
    moved = Placement.from_dict(ann["placement"]).apply(raw_kp)
    np.testing.assert_allclose(again.targets, moved, atol=1e-9)
    assert first.mean_err < 0.01

"""Motion styles: v2 (the default) keeps v1's plan and events and moves like the real clips
(``benchmarks/studies/realism.py``). The pinned bytes of both are in test_data_bytes.py."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.human.mocap import keypoints, mapping_for
from hrc_sim.human.mocap import realism as R
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_session
from hrc_sim.human.mocap.styles import V2, motion_style

ROOT = Path(__file__).resolve().parents[3]

def test_unknown_style_is_a_one_line_error() -> None:
    with pytest.raises(ValueError, match=r"unknown motion style 'v9'; known: v1, v2"):
        GeneratorConfig(motion="v9")
    with pytest.raises(ValueError, match="unknown motion style"):
        motion_style("fast")
    proc = subprocess.run([sys.executable, "-m", "hrc_sim.mocap", "generate", "--sessions", "1",
                           "--out", "/nonexistent/x", "--motion", "v9"],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 2 and "invalid choice: 'v9'" in proc.stderr


@pytest.mark.parametrize("index", [0, 1, 2, 3, 4, 5, 6, 7])  # one session per partner
def test_v2_twin_has_the_same_plan_and_events(index: int) -> None:
    a = generate_session(index, 0, GeneratorConfig(motion="v1"))
    b = generate_session(index, 0, GeneratorConfig(motion="v2"))
    assert a.clip.n_frames == b.clip.n_frames
    pa, pb = a.annotation["phases"], b.annotation["phases"]
    assert [(p["kind"], p["truth"]) for p in pa] == [(p["kind"], p["truth"]) for p in pb]
    for p, q in zip(pa, pb, strict=True):
        assert abs(p["event_s"] - q["event_s"]) <= 0.1
        assert abs(p["start_s"] - q["start_s"]) <= 0.1
        # the box, sheet or tape is where the event says, in both styles
        f = round(p["event_s"] * a.annotation["fps"])
        for name, (pos, _) in a.objects.items():
            assert np.linalg.norm(pos[f] - b.objects[name][0][f]) < 0.02, name
    # where and when the person goes: frame by frame the pelvis is where its v1 twin is,
    # within the v2 walk's higher peak (at most about 0.1 s ahead or behind along a walk)
    da = np.linalg.norm(a.clip.root_pos[:, :2] - b.clip.root_pos[:, :2], axis=1)
    assert da.max() < 0.15 and np.median(da) < 0.002


def _measures(index: int, motion: str) -> dict:
    s = generate_session(index, 0, GeneratorConfig(motion=motion))
    return R.measure(R.prepare(keypoints(s.clip, mapping_for(s.clip.skeleton)), s.clip.fps,
                               f"{motion}-{index}"))


@pytest.mark.parametrize("index", [0, 6])  # a training and a test partner
def test_v2_moves_inside_the_real_ranges_where_v1_did_not(index: int) -> None:
    """The measures v2 was built for, on one session, against the CMU walks' ranges
    (docs/results/realism.md): v1 fails them, v2 holds them."""
    v1, v2 = _measures(index, "v1"), _measures(index, "v2")
    cad = {k: np.median([s["cadence"] for s in m["steps"]]) for k, m in (("v1", v1), ("v2", v2))}
    assert cad["v1"] > 125 and 85 < cad["v2"] < 115  # real 83-118
    assert 100 * v1["foot_sliding_walking"]["median"] < 0.2
    assert 6.0 < 100 * v2["foot_sliding_walking"]["median"] < 8.1  # real 6.0-8.1 cm/s
    assert v1["foot_sliding_walking"]["contact_share"] > 0.6
    assert 0.45 < v2["foot_sliding_walking"]["contact_share"] < 0.53  # real 0.33-0.52
    assert v1["derivatives_walking"]["legs"]["jerk_p95"] > 1000
    assert v2["derivatives_walking"]["legs"]["jerk_p95"] < 962  # real 401-962
    assert 3.5 < v2["derivatives_walking"]["trunk"]["acc_p95"] < 7.0  # real 3.5-7.0
    assert v1["walking_speed"]["p95"] < 1.35 and 1.38 < v2["walking_speed"]["p95"] < 1.8


def test_v2_knobs_are_the_documented_ones() -> None:
    assert V2.walk_ratio_cadence and V2.foot_roll and not V2.reach_sync
    assert V2.name in motion_style("v2").name


def test_env_and_train_config_choose_the_style(tmp_path: Path, monkeypatch) -> None:
    from hrc_sim.app.config import TrainConfig, config_json
    from hrc_sim.app.run import env_kwargs
    from hrc_sim.envs.data import load_sessions

    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path))
    v2 = load_sessions(split="all", sessions=2, motion="v2")
    v1 = load_sessions(split="all", sessions=2, motion="v1")
    assert len(v1) == len(v2) == 2
    assert [s.phases for s in v1] == [s.phases for s in v2]
    assert not np.allclose(v1[0].frames, v2[0].frames)
    assert len(list((tmp_path / "sessions").iterdir())) == 2  # two cached data sets
    rc = config_json(TrainConfig(motion="v2"))
    assert env_kwargs(rc)["motion"] == "v2"
    del rc["motion"]  # a run from before motion styles
    assert env_kwargs(rc)["motion"] == "v1"

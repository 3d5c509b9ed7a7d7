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
from hrc_sim.human.mocap.foot import FootShape, ankle_pose
from hrc_sim.human.mocap.gait import walk_ratio_phase
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_session
from hrc_sim.human.mocap.pose import two_bone_ik
from hrc_sim.human.mocap.styles import V2, motion_style

ROOT = Path(__file__).resolve().parents[1]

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


def test_rolling_foot_pose_is_continuous_and_keeps_its_pivots() -> None:
    shape = FootShape(ankle_h=0.08, toe_x=0.14, heel_x=0.065)
    fp, yaw, r = np.array([1.0, 2.0]), np.array(0.3), 0.03
    flat = ankle_pose(fp, yaw, np.array(0.0), shape, r)
    np.testing.assert_allclose(flat, [1.0, 2.0, 0.08], atol=1e-12)
    for eps in (1e-4, -1e-4):  # both branches meet at flat
        assert np.linalg.norm(ankle_pose(fp, yaw, np.array(eps), shape, r) - flat) < 2e-5
    fwd = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    for p in (-0.42, -0.2):  # toe up: the heel point stays where it was on the floor
        a = ankle_pose(fp, yaw, np.array(p), shape, r)
        heel = a + (-shape.heel_x * np.cos(p) - shape.ankle_h * np.sin(p)) * fwd \
            + np.array([0, 0, shape.heel_x * np.sin(p) - shape.ankle_h * np.cos(p)])
        np.testing.assert_allclose(heel, [*(fp - shape.heel_x * fwd[:2]), 0.0], atol=1e-12)
    p = 0.7  # toe down: rolls on the forefoot; the toe joint stays within 2 cm of the floor
    a = ankle_pose(fp, yaw, np.array(p), shape, r)
    toe_z = a[2] - shape.toe_x * np.sin(p) - (shape.ankle_h - 0.02) * np.cos(p)
    assert 0.0 < toe_z < 0.04 and a[2] > 0.14  # the heel is up, the ankle 7 cm higher


def test_walk_ratio_phase_keeps_the_walk_ratio() -> None:
    fps, step, cruise = 100.0, 0.75, 1.36
    for v in (0.6, 1.0, 1.36):
        speed = np.full(1001, v)  # 10 s at constant speed
        phi = walk_ratio_phase(speed, fps, step, cruise)
        cadence = phi[-1] / 10.0  # steps/s
        expected = np.sqrt(v / (step**2 / cruise))
        assert abs(cadence - expected) / expected < 0.05  # rounded to whole steps
        assert abs((v / cadence) / cadence - step**2 / cruise) / (step**2 / cruise) < 0.1
    assert walk_ratio_phase(np.full(50, 0.3), fps, step, cruise, 3)[-1] == 3  # at least min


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


def test_soft_leg_ik_keeps_the_knee_from_snapping() -> None:
    """A foothold moving 5 mm per frame (0.5 m/s at 100 fps) through full extension: the hard
    clamp moves the knee by 4.6 cm in the frame the leg bends again; soft IK (v2) by at most
    1 cm, twice the foot's step, as a knee near extension moves."""
    a, b = 0.43, 0.43
    hip = np.zeros((81, 3))
    target = np.stack([np.zeros(81), np.zeros(81), -np.linspace(0.70, 1.10, 81)[::-1]], -1)
    pole = np.tile([1.0, 0.0, 0.0], (81, 1))
    steps = {}
    for soft in (0.0, V2.leg_soft_reach):
        u, _, _, miss = two_bone_ik(hip, target, a, b, pole, soft)
        knee = a * u
        steps[soft] = np.linalg.norm(np.diff(knee, axis=0), axis=1).max()
        reach = np.linalg.norm(target, axis=1)
        assert np.all(miss[reach < (a + b) * (1 - V2.leg_soft_reach) - 1e-9] < 1e-9)
        assert np.all(miss[reach > a + b] > reach[reach > a + b] - (a + b) - 1e-6)
    assert steps[0.0] > 0.035  # the snap
    assert steps[V2.leg_soft_reach] < 0.0125

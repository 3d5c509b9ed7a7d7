"""The realism measures (hrc_sim.mocap.realism) give known values on constructed motion, and
the figures of a real CMU walk; the benchmark refuses a folder without BVH in one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.mocap import ROKOKO21, Clip, Skeleton, keypoints, mapping_for, read_bvh, write_bvh
from hrc_sim.mocap import realism as R
from hrc_sim.mocap.gait import min_jerk
from hrc_sim.mocap.skeleton import KEYPOINTS, ROKOKO21_MAPPING

FPS = 100.0
K = {n: i for i, n in enumerate(KEYPOINTS)}
ROOT = Path(__file__).resolve().parents[1]


def rest_pose() -> np.ndarray:
    """(17, 3) keypoints of the suit skeleton standing (T-pose), feet on the floor at z = 0."""
    one = Clip(ROKOKO21, FPS, np.zeros((1, 3)), np.broadcast_to(np.eye(3), (1, 21, 3, 3)))
    kp = keypoints(one, ROKOKO21_MAPPING)[0]
    kp[:, 2] -= kp[[K["l_toe"], K["r_toe"]], 2].min()
    return kp


def still(seconds: float) -> np.ndarray:
    return np.repeat(rest_pose()[None], int(seconds * FPS), axis=0)


def test_translated_body_walks_at_its_speed() -> None:
    kp = still(5.0)
    t = np.arange(len(kp)) / FPS
    kp[:, :, 0] += 1.2 * t[:, None]
    ws = R.walking_speed(R.prepare(kp, FPS))
    assert ws["median"] == pytest.approx(1.2, rel=0.02)
    assert ws["p95"] == pytest.approx(1.2, rel=0.02)
    # the same motion captured at 120 Hz and resampled to 100 Hz keeps its speed
    t120 = np.arange(600) / 120.0
    kp120 = np.repeat(rest_pose()[None], 600, axis=0)
    kp120[:, :, 0] += 1.2 * t120[:, None]
    m120 = R.prepare(kp120, 120.0)
    assert m120.fps == 100.0
    assert R.walking_speed(m120)["median"] == pytest.approx(1.2, rel=0.02)
    # standing still: no sample above 0.2 m/s
    assert np.isnan(R.walking_speed(R.prepare(still(3.0), FPS))["median"])


def walk(cadence: float = 120.0, step_length: float = 0.6, seconds: float = 6.0) -> np.ndarray:
    """A body walking along +x: each foot planted, then swinging two steps forward in 80 % of a
    step time (min-jerk, lifted 8 cm), the pelvis at a constant speed."""
    kp = still(seconds)
    n = len(kp)
    t = np.arange(n) / FPS
    step_t = 60.0 / cadence
    speed = step_length / step_t
    body = [k for k in range(len(KEYPOINTS)) if k not in
            (K["l_foot"], K["l_toe"], K["r_foot"], K["r_toe"])]
    kp[:, body, 0] += speed * t[:, None]
    for foot, offset in (("l", 0.0), ("r", 1.0)):
        x = np.zeros(n)
        z = np.zeros(n)
        for i in range(n):
            phase = t[i] / step_t - offset
            k = np.floor(phase / 2.0)  # swings start at phase 2k (every second step)
            u = (phase - 2.0 * k) / 0.8
            base = 2.0 * k * step_length + offset * step_length
            if 0.0 <= u < 1.0 and phase >= 0:
                x[i] = base + 2.0 * step_length * min_jerk(np.array(u))
                z[i] = 0.08 * np.sin(np.pi * u)
            else:
                x[i] = base + (2.0 * step_length if phase >= 0.8 else 0.0)
        for j in (f"{foot}_foot", f"{foot}_toe"):
            kp[:, K[j], 0] += x
            kp[:, K[j], 2] += z
    return kp


def test_steps_give_the_cadence_and_step_length_built_in() -> None:
    m = R.prepare(walk(cadence=120.0, step_length=0.6), FPS)
    steps = R.steps(m)
    assert len(steps) >= 8
    assert np.median([s["cadence"] for s in steps]) == pytest.approx(120.0, rel=0.03)
    assert np.median([s["step_length"] for s in steps]) == pytest.approx(0.6, rel=0.03)
    assert np.median([s["walk_ratio"] for s in steps]) == pytest.approx(0.005, rel=0.05)
    slow = R.steps(R.prepare(walk(cadence=90.0, step_length=0.5), FPS))
    assert np.median([s["cadence"] for s in slow]) == pytest.approx(90.0, rel=0.03)


def test_planted_feet_do_not_slide_and_dragged_feet_do() -> None:
    m = R.prepare(walk(), FPS)
    planted = R.foot_sliding(m, R.walking_mask(m))
    assert planted["median"] < 0.002  # m/s
    assert 0.3 < planted["contact_share"] < 0.7
    # a floor that rises 6 cm over the walk (as in real exports) keeps the contact frames
    sloped = walk()
    sloped[:, :, 2] += 0.01 * np.arange(len(sloped))[:, None] / FPS
    ms = R.prepare(sloped, FPS)
    on_slope = R.foot_sliding(ms, R.walking_mask(ms))
    assert on_slope["contact_share"] == pytest.approx(planted["contact_share"], abs=0.05)
    assert R.foot_sliding(ms, R.walking_mask(ms), floor_window_s=None)["contact_share"] < \
        0.5 * planted["contact_share"]
    kp = walk()
    kp[:, [K["l_foot"], K["l_toe"], K["r_foot"], K["r_toe"]], 1] += 0.08 * np.arange(
        len(kp))[:, None] / FPS  # every foot drifts sideways at 8 cm/s, also in stance
    dragged = R.foot_sliding(R.prepare(kp, FPS))
    assert dragged["median"] == pytest.approx(0.08, rel=0.05)


def test_minimum_jerk_reach_has_peak_over_mean_1875() -> None:
    kp = still(3.0)
    u = (np.arange(len(kp)) / FPS - 1.0) / 0.8  # a 0.8 s reach starting at t = 1 s
    kp[:, K["r_hand"], 0] += 0.5 * min_jerk(u)
    kp[:, K["r_hand"], 2] -= 0.2 * min_jerk(u)
    found = R.reaches(R.prepare(kp, FPS))
    assert len(found) == 1
    r = found[0]
    assert r["side"] == "r"
    assert r["peak_over_mean"] == pytest.approx(R.MIN_JERK_PEAK_OVER_MEAN, rel=0.01)
    assert r["time_to_peak"] == pytest.approx(0.5, abs=0.02)
    assert r["bell_r2"] > 0.99
    assert r["duration_s"] == pytest.approx(0.8, abs=0.03)
    # two reaches in a row: apart, each is a reach; overlapping (the second starts 0.2 s before
    # the first ends, sideways), the pieces cut at the dip do not start or end at rest
    for start, expected in ((2.0, 2), (1.6, 0)):
        both = still(3.2)
        u1 = (np.arange(len(both)) / FPS - 1.0) / 0.8
        u2 = (np.arange(len(both)) / FPS - start) / 0.8
        both[:, K["r_hand"], 0] += 0.5 * min_jerk(u1)
        both[:, K["r_hand"], 1] += 0.4 * min_jerk(u2)
        found = R.reaches(R.prepare(both, FPS))
        assert len(found) == expected
        assert all(r["peak_over_mean"] == pytest.approx(1.875, rel=0.015) for r in found)
    # a constant-speed (boxcar) reach is no bell: peak/mean 1, poor fit to minimum jerk
    box = still(3.0)
    box[:, K["l_hand"], 0] += 0.5 * np.clip(u, 0.0, 1.0)
    flat = R.reaches(R.prepare(box, FPS))[0]
    assert flat["peak_over_mean"] < 1.3
    assert flat["bell_r2"] < 0.8


def test_trunk_pitch_of_a_leaning_body() -> None:
    kp = still(1.0)
    pelvis = 0.5 * (kp[0, K["l_thigh"]] + kp[0, K["r_thigh"]])
    a = np.radians(10.0)
    rot = np.array([[np.cos(a), 0.0, np.sin(a)], [0.0, 1.0, 0.0], [-np.sin(a), 0.0, np.cos(a)]])
    upper = [K[n] for n in ("spine", "head", "l_upper_arm", "r_upper_arm")]
    kp[:, upper] = (kp[:, upper] - pelvis) @ rot.T + pelvis  # tip the trunk toward +x (facing)
    assert np.median(R.trunk_pitch(R.prepare(kp, FPS))) == pytest.approx(10.0, abs=0.2)


def test_frechet_distance_of_known_gaussians() -> None:
    rng = np.random.default_rng(0)
    x = rng.standard_normal((400, 4))
    x -= x.mean(0)
    x = x @ np.linalg.inv(np.linalg.cholesky(np.cov(x, rowvar=False))).T  # sample cov = I
    mu = np.array([1.0, -2.0, 0.0, 0.5])
    assert R.frechet_distance(x, x) == pytest.approx(0.0, abs=1e-6)
    # N(0, I) against N(mu, 4 I): |mu|^2 + tr(I + 4I - 2 * 2I) = |mu|^2 + D
    assert R.frechet_distance(x, 2.0 * x + mu) == pytest.approx(mu @ mu + 4.0, rel=1e-6)
    with pytest.raises(ValueError):
        R.frechet_distance(x, x[:, :3])


def real_walk() -> R.Motion:
    """CMU 02_01 (a whole walk): the copy in tests/data/cmu when shipped, else ../shared."""
    for path in (ROOT / "tests" / "data" / "cmu" / "02_01.bvh",
                 ROOT.parent / "shared" / "mocap" / "cmu" / "02_01.bvh"):
        if path.is_file():
            clip = read_bvh(path)
            return R.prepare(keypoints(clip, mapping_for(clip.skeleton))[1:], clip.fps, "02_01")
    pytest.skip("no copy of CMU 02_01.bvh (tests/data/cmu or ../shared/mocap/cmu)")


def test_real_cmu_walk_figures() -> None:
    m = real_walk()
    out = R.measure(m)
    assert out["walking_speed"]["p95"] == pytest.approx(1.39, abs=0.05)
    assert out["walking_speed"]["median"] == pytest.approx(1.14, abs=0.05)
    cad = np.median([s["cadence"] for s in out["steps"]])
    length = np.median([s["step_length"] for s in out["steps"]])
    assert 95 < cad < 125 and 0.55 < length < 0.75
    # real feet roll over and jitter: sliding well above the synthetic 0.1 cm/s
    assert 0.03 < out["foot_sliding_walking"]["median"] < 0.09
    assert 3.0 < out["derivatives_walking"]["legs"]["speed_p99"] < 5.0


def run_benchmark(real: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "realism.py"), "--no-cmu", "--real",
         str(real), "--out", str(tmp_path / "realism.json"), "--plot", str(tmp_path / "r.png"),
         "--no-results-md"], capture_output=True, text=True, timeout=120)


def test_benchmark_refuses_a_folder_without_bvh(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("no clips here\n")
    proc = run_benchmark(tmp_path, tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0
    assert f"{tmp_path}: no .bvh file" in proc.stderr
    assert not (tmp_path / "realism.json").exists()


def test_benchmark_names_the_file_of_an_unknown_rig(tmp_path: Path) -> None:
    sk = Skeleton(tuple(f"J{i}" for i in range(21)), ROKOKO21.parents, ROKOKO21.offsets)
    rest = np.broadcast_to(np.eye(3), (10, 21, 3, 3)).copy()
    write_bvh(Clip(sk, FPS, np.full((10, 3), 0.95), rest), tmp_path / "odd.bvh")
    proc = run_benchmark(tmp_path, tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0
    assert f"{tmp_path / 'odd.bvh'}: skeleton: no known keypoint mapping" in proc.stderr
    assert not (tmp_path / "realism.json").exists()

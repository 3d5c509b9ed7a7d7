"""The realism measures (hrc_sim.human.mocap.realism) give known values on constructed motion, and
the figures of a real CMU walk; the benchmark refuses a folder without BVH in one line, reads a
clip on every rig of the rig table, and reports what a clip that never walks cannot give."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from hrc_sim.human.mocap import (
    ROKOKO21,
    Clip,
    Skeleton,
    keypoints,
    mapping_for,
    read_bvh,
    write_bvh,
)
from hrc_sim.human.mocap import realism as R
from hrc_sim.human.mocap.gait import min_jerk
from hrc_sim.human.mocap.rigs import LIMBS, RIGS, Rig
from hrc_sim.human.mocap.skeleton import KEYPOINTS, ROKOKO21_MAPPING

FPS = 100.0
K = {n: i for i, n in enumerate(KEYPOINTS)}
ROOT = Path(__file__).resolve().parents[3]
BENCH = ROOT / "benchmarks" / "studies"
STANDING = ROOT / "tests" / "data" / "cmu_standing"
"""One CMU clip (131_01's first 2.5 s, 3dsMax naming) in which the subject never walks."""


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


def run_benchmark(real: Path, tmp_path: Path, *flags: str) -> subprocess.CompletedProcess:
    """``benchmarks/studies/realism.py`` on the clips of ``real`` only, writing into
    ``tmp_path/out`` (a data cache of its own under ``tmp_path``)."""
    env = {**os.environ, "HRC_SIM_CACHE": str(tmp_path / "cache")}
    return subprocess.run(
        [sys.executable, str(BENCH / "realism.py"), "--no-cmu", "--real", str(real),
         "--out", str(tmp_path / "out"), *flags], capture_output=True, text=True, timeout=300,
        env=env)


def test_benchmark_refuses_a_folder_without_bvh(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("no clips here\n")
    proc = run_benchmark(tmp_path, tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0
    assert f"{tmp_path}: no .bvh file" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_benchmark_names_the_file_of_an_unknown_rig(tmp_path: Path) -> None:
    sk = Skeleton(tuple(f"J{i}" for i in range(21)), ROKOKO21.parents, ROKOKO21.offsets)
    rest = np.broadcast_to(np.eye(3), (10, 21, 3, 3)).copy()
    write_bvh(Clip(sk, FPS, np.full((10, 3), 0.95), rest), tmp_path / "odd.bvh")
    proc = run_benchmark(tmp_path, tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0
    assert f"{tmp_path / 'odd.bvh'}: skeleton: no known keypoint mapping" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_benchmark_reports_what_a_clip_that_never_walks_cannot_give(tmp_path: Path) -> None:
    """Issue 30 §7: a folder holding one CMU clip in the ``Hips / LHipJoint / LeftHip /
    LeftKnee`` naming in which the subject only stands and shifts stopped the benchmark with
    ``KeyError: 'trunk_speed_p99'``. Now every walking measure is absent with its reason (no
    real range, no verdict), the rest is measured, and the figure and section are written."""
    proc = run_benchmark(STANDING, tmp_path, "--sessions", "2", "--motion", "v1")
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = tmp_path / "out"
    doc = json.loads((out / "realism.json").read_text())
    gone = doc["absent"]["131_01_start"]
    walking = ("cadence", "step_length", "foot_sliding_cm_s", "foot_contact_share",
               "trunk_speed_p99", "arms_acc_p95", "legs_jerk_p95", "trunk_pitch_deg")
    assert all(gone[k].startswith("no walking bout") for k in walking)
    assert math.isfinite(doc["per_clip"]["131_01_start"]["walk_speed_median"])
    assert "walk_speed_median" not in gone
    rows = {r["key"]: r for r in doc["versions"]["v1"]["rows"]}
    trunk = rows["trunk_speed_p99"]
    assert trunk["absent"] == {"131_01_start": gone["trunk_speed_p99"]}
    assert trunk["inside"] is None and not all(map(math.isfinite, trunk["real"]))
    assert math.isfinite(trunk["synthetic"])  # the synthetic side is measured as ever
    assert (out / "realism.png").read_bytes()[:4] == b"\x89PNG"
    section = " ".join((out / "realism.md").read_text().split())  # the prose is wrapped
    assert "<!-- BEGIN realism -->" in section and "`131_01_start`" in section
    assert "no walking bout" in section


def renamed(clip: Clip, src: Rig, dst: Rig, prefix: str = "") -> Clip:
    """``clip``, whose joints rig ``src`` names, with each mapped joint under rig ``dst``'s
    name (the upper arm's parent as the clavicle) and every other joint under a neutral name."""
    sk = clip.skeleton
    names = [f"x{j}" for j in range(sk.n_joints)]

    def put(theirs: str, ours: str) -> None:
        if ours and ours not in names:  # a rig without toes names the foot twice
            names[sk.index(theirs)] = ours

    for part in ("root", "spine", "chest", "neck", "head"):
        put(getattr(src, part), getattr(dst, part))
    for side in "lr":
        for part in LIMBS:
            put(src.joint(side, part), dst.joint(side, part))
        arm = sk.index(src.joint(side, "upper_arm"))
        put(sk.names[sk.parents[arm]], dst.clavicle_joint(side) if dst.clavicle else "")
    named = Skeleton(tuple(prefix + n for n in names), sk.parents, sk.offsets, sk.end_sites)
    return Clip(named, clip.fps, clip.root_pos, clip.rotations)


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    """``benchmarks/studies/realism.py`` as a module (its folder on the path, for its helpers)."""
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    spec = importlib.util.spec_from_file_location("benchmark_realism", BENCH / "realism.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_benchmark_reads_a_clip_on_every_rig_of_the_table(bench, cmu_dir: Path,
                                                          tmp_path: Path) -> None:
    """CMU 02_01 under the joint names of each rig the retargeter reads (Mixamo's with its
    ``mixamorig:`` prefix) maps onto the same keypoints and suit joints and gives every measure;
    on Perception Neuron, which has no toe joint, the toe is the foot."""
    shutil.copy(cmu_dir / "02_01.bvh", tmp_path)
    src = read_bvh(cmu_dir / "02_01.bvh")
    cmu = next(r for r in RIGS if r.key == "cmu_motionbuilder")
    for rig in RIGS:
        write_bvh(renamed(src, cmu, rig, "mixamorig:" if rig.key == "mixamo" else ""),
                  tmp_path / f"as_{rig.key}.bvh")
    clips, unmeasured = bench.measurable(bench.load_real([tmp_path]))
    assert unmeasured == {}
    by_name = {c["name"]: c for c in clips}
    ref = by_name["02_01"]
    for rig in RIGS:
        c = by_name[f"as_{rig.key}"]
        kp = [i for i, k in enumerate(KEYPOINTS) if rig.has_toes or not k.endswith("toe")]
        suit = [i for i, j in enumerate(ROKOKO21.names) if rig.has_toes or not j.endswith("toe")]
        np.testing.assert_allclose(c["kp"][:, kp], ref["kp"][:, kp], atol=1e-4, err_msg=rig.key)
        np.testing.assert_allclose(c["suit"][:, suit], ref["suit"][:, suit], atol=1e-4,
                                   err_msg=rig.key)
        assert bench.absent(c["measures"]) == {}, rig.key

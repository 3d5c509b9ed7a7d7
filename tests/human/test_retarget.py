"""Retargeting onto the CMU humanoid: real MuJoCo models, real mink IK, real CMU clips."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hrc_sim.app.retarget import main
from hrc_sim.human.humanoid import (
    KEYPOINTS,
    BodyShape,
    humanoid_model,
    keypoint_sites,
)
from hrc_sim.human.retarget import (
    RetargetError,
    RetargetResult,
    _posture,
    load_result,
    retarget,
    retarget_clip,
)

ROOT = Path(__file__).resolve().parents[2]


# --- helpers ---


def _fk_motion(shape: BodyShape | None, n: int = 100, seed: int = 0) -> tuple[np.ndarray, ...]:
    """Smooth random joint motion of the humanoid (60 % of every range around its middle), the
    root walking forward while turning; returns (qpos, keypoints) from MuJoCo's FK."""
    model = humanoid_model(shape)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    base = _posture(model)
    lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
    t = np.arange(n)[:, None] / 100.0
    phase = rng.uniform(0, 2 * np.pi, model.nq - 7)
    freq = rng.uniform(0.3, 1.5, model.nq - 7)
    qpos = np.tile(base, (n, 1))
    qpos[:, 7:] = (lo + hi) / 2 + 0.3 * (hi - lo) * np.sin(2 * np.pi * freq * t + phase)
    qpos[:, 0] += 1.2 * t[:, 0]
    qpos[:, 2] -= 0.15
    site_ids = [model.site(s).id for s in keypoint_sites().values()]
    kp = np.empty((n, len(KEYPOINTS), 3))
    for i in range(n):
        yaw = np.empty(4)
        mujoco.mju_axisAngle2Quat(yaw, np.array([0.0, 0.0, 1.0]), 0.8 * t[i, 0])
        mujoco.mju_mulQuat(qpos[i, 3:7], yaw, base[3:7].copy())
        data.qpos[:] = qpos[i]
        mujoco.mj_kinematics(model, data)
        kp[i] = data.site_xpos[site_ids]
    return qpos, kp


def _assert_valid_motion(result: RetargetResult) -> None:
    """Joint limits hold (to MuJoCo's 1e-6 rad slack), root quaternions are unit, no NaN."""
    model = humanoid_model(result.shape)
    assert np.isfinite(result.qpos).all()
    np.testing.assert_allclose(np.linalg.norm(result.qpos[:, 3:7], axis=1), 1.0, atol=1e-9)
    limited = np.flatnonzero(model.jnt_limited)
    adr = model.jnt_qposadr[limited]
    lo, hi = model.jnt_range[limited, 0], model.jnt_range[limited, 1]
    q = result.qpos[:, adr]
    assert (q >= lo - 1e-6).all() and (q <= hi + 1e-6).all(), "joint limit violated"


def _rokoko_walk(n: int = 60, fps: float = 100.0):
    """A hand-made ROKOKO21 clip: arms down, legs swinging, knees bending, walking at 1.2 m/s."""
    mocap = pytest.importorskip("hrc_sim.human.mocap",
                                reason="hrc_sim.human.mocap (BVH, Clip) is absent")
    from hrc_sim.human.mocap.rotations import euler_to_matrix

    sk = mocap.ROKOKO21
    t = np.arange(n) / fps
    swing = 0.4 * np.sin(2 * np.pi * 1.0 * t)
    angles = np.zeros((n, sk.n_joints, 3))  # (x, y, z) Euler angles per joint, "XYZ" order
    j = sk.index
    angles[:, j("l_upper_arm"), 0] = -1.3
    angles[:, j("r_upper_arm"), 0] = 1.3
    angles[:, j("l_forearm"), 2] = 0.3
    angles[:, j("r_forearm"), 2] = -0.3
    angles[:, j("l_thigh"), 1] = -swing
    angles[:, j("r_thigh"), 1] = swing
    angles[:, j("l_shin"), 1] = 0.3 + 0.3 * np.clip(swing, 0, None)
    angles[:, j("r_shin"), 1] = 0.3 + 0.3 * np.clip(-swing, 0, None)
    angles[:, j("spine"), 1] = 0.1
    rotations = euler_to_matrix(angles, "XYZ")
    root = np.stack([1.2 * t, 0.3 + 0 * t, 0.97 + 0.01 * np.cos(4 * np.pi * t)], axis=1)
    return mocap.Clip(sk, fps, root, rotations)


# --- IK on targets the humanoid can reach exactly ---


def test_recovers_fk_keypoints_within_1cm() -> None:
    qpos, kp = _fk_motion(None)
    result = retarget(kp, KEYPOINTS, fps=100.0, scale=1.0)
    assert result.qpos.shape == (len(kp), humanoid_model().nq)
    assert result.errors.shape == (len(kp), len(KEYPOINTS))
    assert result.max_err < 0.01, result.summary()
    assert result.mean_err < 0.003, result.summary()
    _assert_valid_motion(result)


def test_fits_the_body_shape_of_a_reshaped_humanoid() -> None:
    true = BodyShape(scale=1.0, segments=(("thigh", 1.12), ("shin", 1.08), ("upper_arm", 0.9),
                                          ("forearm", 1.15), ("hip_width", 0.85), ("foot", 0.9)))
    _, kp = _fk_motion(true, n=80, seed=1)
    result = retarget(kp, KEYPOINTS, fps=100.0)  # shape fitted from the keypoints
    for name, factor in true.segments:  # rigid bones: their length is exact in every frame
        assert result.shape.factor(name) == pytest.approx(factor, rel=1e-6), name
    assert result.shape.scale == pytest.approx((1.12 * 0.404945 + 1.08 * 0.415693)
                                               / (0.404945 + 0.415693), rel=1e-4)
    assert result.max_err < 0.03 and result.mean_err < 0.01, result.summary()
    _assert_valid_motion(result)


def test_a_subset_of_keypoints_is_enough() -> None:
    _, kp = _fk_motion(None, n=40)
    names = ("pelvis", "l_hip", "r_hip", "neck", "l_wrist", "r_wrist", "l_ankle", "r_ankle")
    idx = [KEYPOINTS.index(n) for n in names]
    result = retarget(kp[:, idx], names, fps=100.0, scale=1.0)
    assert result.errors.shape == (40, len(names))
    assert result.max_err < 0.01, result.summary()


# --- real and hand-made clips ---

CMU_CLIPS = [  # (file in tests/data/cmu, first frame, frames): frame 0 of 02_01 and 007_04 is a
    # T-pose, kept in; the spans are those of the full clips (131_01 from 640, 006_02 from 200)
    ("02_01.bvh", 0, 100),  # CMU MotionBuilder names, ASF units
    ("131_01.bvh", 40, 100),  # 3dsMax names; start-walk-stop, arms moving most here
    ("007_04.bvh", 0, 100),  # Character Creator rig, centimetres
    ("006_02.bvh", 0, 100),  # Character Creator rig, dribbling a ball
]


@pytest.mark.parametrize(("name", "start", "frames"), CMU_CLIPS)
def test_real_cmu_clip_meets_the_error_bounds(cmu_dir: Path, name: str, start: int,
                                              frames: int) -> None:
    mocap = pytest.importorskip("hrc_sim.human.mocap",
                                reason="hrc_sim.human.mocap (BVH reader) is absent")
    clip = mocap.read_bvh(cmu_dir / name).slice(start, start + frames)
    result = retarget_clip(clip)
    assert result.qpos.shape[0] == frames and result.fps == pytest.approx(clip.fps)
    assert result.mean_err <= 0.03 and result.max_err <= 0.08, f"{name}: {result.summary()}"
    _assert_valid_motion(result)
    # the fitted body is the source's size: CMU subjects around 1, the CC rig larger
    assert 0.8 < result.shape.scale < 1.4


def test_rokoko_clip_retargets_and_the_cli_writes_the_npz(tmp_path: Path) -> None:
    mocap = pytest.importorskip("hrc_sim.human.mocap",
                                reason="hrc_sim.human.mocap (BVH writer) is absent")
    clip = _rokoko_walk()
    direct = retarget_clip(clip)
    assert direct.mean_err <= 0.03 and direct.max_err <= 0.08, direct.summary()
    _assert_valid_motion(direct)

    bvh = tmp_path / "walk.bvh"
    mocap.write_bvh(clip, bvh)
    out = tmp_path / "walk.npz"
    proc = subprocess.run(
        [sys.executable, "-m", "hrc_sim.retarget", str(bvh), "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    line = proc.stdout.strip().splitlines()[-1]
    assert line.startswith("mean_err_cm=") and " max_err_cm=" in line
    mean_cm, max_cm = (float(part.split("=")[1]) for part in line.split())
    with np.load(out) as z:
        assert z["qpos"].shape == (clip.n_frames, humanoid_model(direct.shape).nq)
        assert float(z["fps"]) == pytest.approx(clip.fps, rel=1e-6)
        assert z["errors"].shape == (clip.n_frames, len(KEYPOINTS))
        assert mean_cm == pytest.approx(100 * z["errors"].mean(), abs=0.006)
        assert max_cm == pytest.approx(100 * z["errors"].max(), abs=0.006)
    loaded = load_result(out)  # the BVH holds 5 decimals: the fitted shape agrees to ~1e-4
    assert loaded.names == direct.names
    assert loaded.shape.scale == pytest.approx(direct.shape.scale, rel=1e-3)
    for name, factor in direct.shape.segments:
        assert loaded.shape.factor(name) == pytest.approx(factor, rel=1e-3), name
    assert [p.name for p in tmp_path.iterdir()] != [] and not list(tmp_path.glob("*.tmp*"))


def test_synthetic_session_meets_the_error_bounds(tmp_path: Path) -> None:
    """A session from our generator (``python -m hrc_sim.mocap generate``): three 2 s slices."""
    import importlib.util

    if importlib.util.find_spec("hrc_sim.app.mocap") is None:
        pytest.skip("hrc_sim.human.mocap has no generator CLI yet "
                    "(python -m hrc_sim.mocap generate)")
    mocap = pytest.importorskip("hrc_sim.human.mocap")
    proc = subprocess.run(
        [sys.executable, "-m", "hrc_sim.mocap", "generate", "--sessions", "1", "--seed", "3",
         "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    (bvh,) = sorted(tmp_path.glob("session_*.bvh"))
    clip = mocap.read_bvh(bvh)
    n = int(2 * clip.fps)
    for start in np.linspace(0, clip.n_frames - n, 3).astype(int):
        result = retarget_clip(clip.slice(start, start + n))
        assert result.mean_err <= 0.03 and result.max_err <= 0.08, (start, result.summary())
        _assert_valid_motion(result)


# --- bad input ---


@pytest.mark.parametrize(
    ("keypoints", "names", "fps", "scale", "message"),
    [
        (np.zeros((5, 2)), ("pelvis", "head"), 100.0, None, "shape"),
        (np.zeros((5, 2, 3)), ("pelvis",), 100.0, None, "names for"),
        (np.zeros((5, 2, 3)), ("pelvis", "tail"), 100.0, None, "unknown keypoint"),
        (np.zeros((5, 2, 3)), ("pelvis", "pelvis"), 100.0, None, "duplicate"),
        (np.full((5, 2, 3), np.nan), ("pelvis", "head"), 100.0, None, "NaN"),
        (np.zeros((5, 2, 3)), ("pelvis", "head"), 0.0, None, "fps"),
        (np.zeros((5, 2, 3)), ("pelvis", "head"), 100.0, -1.0, "scale"),
    ],
)
def test_bad_input_gives_one_line_errors(keypoints, names, fps, scale, message) -> None:
    with pytest.raises(RetargetError, match=message) as info:
        retarget(keypoints, names, fps, scale=scale)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, ValueError)


def test_cli_reports_a_missing_file_in_one_line(tmp_path: Path, capsys) -> None:
    pytest.importorskip("hrc_sim.human.mocap", reason="hrc_sim.human.mocap (BVH reader) is absent")
    out = tmp_path / "x.npz"
    assert main([str(tmp_path / "nope.bvh"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "nope.bvh" in err and "no such file" in err and "\n" not in err
    assert not out.exists()
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")
    assert main([str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.bvh" in err and "\n" not in err
    assert not out.exists()

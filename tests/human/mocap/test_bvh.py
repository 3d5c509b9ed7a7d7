"""BVH read/write: our own files and the real CMU clips, and one-line errors for bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrc_sim.human.mocap import (
    KEYPOINTS,
    ROKOKO21,
    MocapError,
    keypoints,
    mapping_for,
    read_bvh,
    write_bvh,
)
from tests.human.mocap.clips import random_clip

CMU_FILES = ["006_01.bvh", "006_02.bvh", "007_04.bvh", "02_01.bvh", "131_01.bvh"]


def test_round_trip_own_clip(tmp_path: Path) -> None:
    clip = random_clip()
    path = tmp_path / "own.bvh"
    write_bvh(clip, path)
    back = read_bvh(path)
    assert back.skeleton.names == ROKOKO21.names and back.skeleton.parents == ROKOKO21.parents
    assert back.meta["unit_scale"] == 0.01
    assert back.fps == pytest.approx(100.0)
    assert np.abs(back.skeleton.offsets - ROKOKO21.offsets).max() < 1e-7
    assert np.abs(back.positions() - clip.positions()).max() < 1e-5
    assert np.abs(back.rotations - clip.rotations).max() < 1e-5
    assert not list(tmp_path.glob(".*tmp")), "temporary file left behind"


def test_bvh_axes_are_z_up(tmp_path: Path) -> None:
    """A hand-written Y-up file: +y (BVH up) becomes world +z, +z (facing) world +x."""
    text = ("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
            "Zrotation Xrotation Yrotation\n JOINT Head\n {\n  OFFSET 0 50 0\n  CHANNELS 3 "
            "Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\n"
            "MOTION\nFrames: 2\nFrame Time: 0.01\n0 95 0 0 0 0 0 0 0\n"
            "10 95 20 0 90 0 0 0 0\n")
    path = tmp_path / "yup.bvh"
    path.write_text(text.replace("\n", "\r\n"))
    clip = read_bvh(path)
    assert clip.meta["unit_scale"] == 0.01
    p = clip.positions()
    assert np.allclose(p[0], [[0, 0, 0.95], [0, 0, 1.45]])
    # frame 1: root at BVH (10, 95, 20) cm -> world (0.2, 0.1, 0.95); Xrotation +90 deg tips the
    # BVH +y (up) onto BVH +z (forward), i.e. world +x
    assert np.allclose(p[1], [[0.2, 0.1, 0.95], [0.7, 0.1, 0.95]])
    assert read_bvh(path, scale=1.0).root_pos[0, 2] == pytest.approx(95.0)


@pytest.mark.parametrize("name", CMU_FILES)
def test_cmu_clip_reads_in_metres(cmu_dir: Path, name: str) -> None:
    clip = read_bvh(cmu_dir / name)
    mapping = mapping_for(clip.skeleton)
    kp = keypoints(clip, mapping)
    assert kp.shape == (clip.n_frames, len(KEYPOINTS), 3)
    k = {n: i for i, n in enumerate(mapping)}
    hip_height = np.median(clip.root_pos[:, 2])
    assert 0.85 < hip_height < 1.15
    for a, b, lo, hi in (("l_thigh", "l_shin", 0.36, 0.52), ("l_shin", "l_foot", 0.36, 0.52),
                         ("l_upper_arm", "l_forearm", 0.22, 0.34),
                         ("r_forearm", "r_hand", 0.18, 0.3)):
        bone = np.linalg.norm(kp[:, k[a]] - kp[:, k[b]], axis=1)
        assert lo < bone.mean() < hi, (name, a, b, bone.mean())
        assert np.ptp(bone) < 1e-9  # rigid
    # z is up: the head is above the hips, the ankles near the floor
    assert np.median(kp[:, k["head"], 2] - kp[:, k["hips"], 2]) > 0.3
    assert -0.05 < np.percentile(kp[:, k["l_foot"], 2], 5) < 0.2
    # all five clips are walks: the root travels horizontally, not vertically (from frame 1:
    # frame 0 of 007_04 is a T-pose at the origin, 2 m from where the walk starts)
    travel = clip.root_pos[-1] - clip.root_pos[1]
    assert np.hypot(travel[0], travel[1]) > 1.0 and abs(travel[2]) < 0.15
    expected_fps = 60.0 if name.startswith("00") else 120.0
    assert clip.fps == pytest.approx(expected_fps, rel=1e-3)


# ---------------------------------------------------------------------------------- bad files


@pytest.fixture
def good_file(tmp_path: Path) -> Path:
    path = tmp_path / "good.bvh"
    write_bvh(random_clip(10), path)
    return path


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _motion_start(lines: list[str]) -> int:
    return next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time")) + 1


def _expect_error(path: Path, line: int | None, pattern: str) -> None:
    with pytest.raises(MocapError) as info:
        read_bvh(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}:"), msg
    if line is not None:
        assert msg.startswith(f"{path}:{line}:"), msg
    assert pattern in msg, msg


def test_the_fast_reader_gives_the_checked_readers_doubles(good_file: Path,
                                                           cmu_dir: Path) -> None:
    """Well-formed motion blocks (ours and a real CMU clip) are read by numpy's C reader: the
    same doubles bit for bit as the line-by-line reader that names faults; a block with a short
    line, a stray value or a NaN goes to the checked reader."""
    from hrc_sim.human.mocap import bvh

    for path in (good_file, cmu_dir / "02_01.bvh"):
        lines = _lines(path)
        start = _motion_start(lines)
        n_frames = len([ln for ln in lines[start:] if ln.strip()])
        n_channels = len(lines[start].split())
        fast, first = bvh._well_formed_values(lines, start, n_frames, n_channels)
        checked, line_nos = bvh._checked_values(str(path), lines, start, n_frames, n_channels, 0)
        assert fast.tobytes() == checked.tobytes() and first == line_nos[0] == start + 1
        short = list(lines)
        short[start + 1] = " ".join(short[start + 1].split()[:-1])
        assert bvh._well_formed_values(short, start, n_frames, n_channels) is None
        assert bvh._well_formed_values(lines + ["1 " * n_channels], start, n_frames,
                                       n_channels) is None
        nan = list(lines)
        nan[start] = "nan " + " ".join(nan[start].split()[1:])
        assert bvh._well_formed_values(nan, start, n_frames, n_channels) is None


def test_truncated_motion(good_file: Path) -> None:
    lines = _lines(good_file)
    good_file.write_text("\n".join(lines[:-3]) + "\n")
    _expect_error(good_file, len(lines) - 3, "truncated")


def test_truncated_mid_line(good_file: Path) -> None:
    text = good_file.read_text()
    good_file.write_text(text[: len(text) - 40])
    _expect_error(good_file, len(_lines(good_file)), "channels")


def test_truncated_hierarchy(good_file: Path) -> None:
    lines = _lines(good_file)
    good_file.write_text("\n".join(lines[:30]) + "\n")
    _expect_error(good_file, None, "truncated")


def test_channel_count_mismatch(good_file: Path) -> None:
    lines = _lines(good_file)
    k = _motion_start(lines) + 4
    lines[k] = " ".join(lines[k].split()[:-1])
    good_file.write_text("\n".join(lines) + "\n")
    _expect_error(good_file, k + 1, "65 values, but the hierarchy declares 66 channels")


def test_nan_value(good_file: Path) -> None:
    lines = _lines(good_file)
    k = _motion_start(lines) + 2
    parts = lines[k].split()
    parts[7] = "nan"
    lines[k] = " ".join(parts)
    good_file.write_text("\n".join(lines) + "\n")
    _expect_error(good_file, k + 1, "non-finite value 'nan' in channel 8")


def test_non_numeric_value(good_file: Path) -> None:
    lines = _lines(good_file)
    k = _motion_start(lines)
    lines[k] = lines[k].replace(" ", " abc ", 1)
    lines[k] = " ".join(lines[k].split()[:-1])
    good_file.write_text("\n".join(lines) + "\n")
    _expect_error(good_file, k + 1, "cannot parse 'abc'")


def test_bad_offset_and_channel(good_file: Path) -> None:
    lines = _lines(good_file)
    k = next(i for i, ln in enumerate(lines) if "OFFSET" in ln and i > 5)
    bad = list(lines)
    bad[k] = bad[k].replace("OFFSET", "OFFSET x")
    good_file.write_text("\n".join(bad) + "\n")
    _expect_error(good_file, k + 1, "cannot parse")
    bad = list(lines)
    c = next(i for i, ln in enumerate(lines) if "CHANNELS 3" in ln)
    bad[c] = bad[c].replace("Yrotation", "Wrotation")
    good_file.write_text("\n".join(bad) + "\n")
    _expect_error(good_file, c + 1, "unknown channel 'Wrotation'")


def test_unknown_joint_in_mapping(good_file: Path) -> None:
    clip = read_bvh(good_file)
    with pytest.raises(MocapError) as info:
        keypoints(clip, {"hips": "hips", "head": "Head_Top"})
    msg = str(info.value)
    assert msg.startswith(f"{good_file}:2:") and "'Head_Top'" in msg and "\n" not in msg


def test_write_refuses_nan(tmp_path: Path) -> None:
    clip = random_clip(5)
    clip.rotations[2, 3, 0, 0] = np.nan
    with pytest.raises(MocapError):
        write_bvh(clip, tmp_path / "x.bvh")
    assert not list(tmp_path.iterdir())

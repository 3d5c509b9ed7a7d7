"""Property-based tests of the BVH reader on mutated real (CMU) and synthetic files.

Whatever bytes a damaged file holds, ``read_bvh`` either returns a valid clip (finite values,
shapes that fit its skeleton) or raises our own :class:`MocapError` with a one-line message that
names the file; never another exception, and no warning on the way. Mutations: deleting,
duplicating, flipping and truncating bytes, and replacing one number by something that is not a
usable number. Each base file is cut to its hierarchy and 20 frames so that one example parses
in milliseconds. ``HRC_FUZZ_EXAMPLES=5000`` runs a deeper search (default: 60 per strategy).
"""

from __future__ import annotations

import os
import re
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrc_sim.human.mocap import Clip, MocapError, read_bvh, write_bvh
from hrc_sim.human.mocap.generator import generate_session

FRAMES = 20
SETTINGS = settings(max_examples=int(os.environ.get("HRC_FUZZ_EXAMPLES", "60")), deadline=None,
                    database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])
BAD_NUMBERS = ["nan", "NaN", "inf", "-inf", "1e309", "-1e400", "1e308", "1e-400", "", "abc",
               "1.2.3", "0x10", "--1", "1e", "١٢", "9" * 400, "0", "-0", "1_000", "+", "e5"]


def _cut(text: str, frames: int = FRAMES) -> bytes:
    """The hierarchy and the first ``frames`` motion lines, with a matching Frames: count."""
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if line.strip().lower().startswith("frame time"))
    head = [re.sub(r"(?i)^(\s*frames:\s*)\d+", rf"\g<1>{frames}", line) for line in lines[:k + 1]]
    return ("\n".join(head + lines[k + 1:k + 1 + frames]) + "\n").encode()


@pytest.fixture(scope="module")
def synthetic() -> bytes:
    clip = generate_session(0, seed=4).clip
    short = Clip(clip.skeleton, clip.fps, clip.root_pos[:FRAMES], clip.rotations[:FRAMES])
    with tempfile.TemporaryDirectory() as d:
        write_bvh(short, Path(d) / "s.bvh")
        return (Path(d) / "s.bvh").read_bytes()


@pytest.fixture(scope="module")
def cmu(cmu_dir: Path) -> list[bytes]:
    files = sorted(cmu_dir.glob("*.bvh"))
    assert len(files) == 5, f"expected the 5 CMU clips in {cmu_dir}"
    return [_cut(f.read_bytes().decode("latin-1")) for f in files]


def check(data: bytes, tmp: Path) -> None:
    """The property: a valid clip, or one line of MocapError naming the file."""
    fd, name = tempfile.mkstemp(suffix=".bvh", dir=tmp)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no RuntimeWarning (overflow...) on the way either
            clip = read_bvh(name)
            pos = clip.positions()
    except MocapError as exc:
        msg = str(exc)
        assert msg.startswith(f"{name}:"), msg[:300]
        assert "\n" not in msg and "\r" not in msg and len(msg) < 1000, msg[:300]
        return
    finally:
        os.unlink(name)
    t, j = clip.n_frames, clip.skeleton.n_joints
    assert t >= 1 and j >= 1
    assert np.isfinite(clip.fps) and clip.fps > 0
    assert clip.root_pos.shape == (t, 3) and clip.rotations.shape == (t, j, 3, 3)
    assert pos.shape == (t, j, 3)
    for arr in (clip.root_pos, clip.rotations, pos, clip.skeleton.offsets):
        assert np.isfinite(arr).all()


@st.composite
def mutated(draw, base: bytes) -> bytes:
    """One to three byte-level mutations of ``base``."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 3))):
        n = len(data)
        if n == 0:
            break
        kind = draw(st.sampled_from(["delete", "duplicate", "flip", "truncate", "insert"]))
        i = draw(st.integers(0, n - 1))
        span = draw(st.integers(1, 64))
        if kind == "delete":
            del data[i:i + span]
        elif kind == "duplicate":
            data[i:i] = data[i:i + span]
        elif kind == "flip":
            data[i] ^= draw(st.integers(1, 255))
        elif kind == "truncate":
            del data[i:]
        else:
            data[i:i] = draw(st.sampled_from([b"\n", b" ", b"\r", b"\t", b"{", b"}", b"\x00",
                                              b"MOTION\n", b"JOINT x\n", b"End Site\n"]))
    return bytes(data)


@st.composite
def mangled_number(draw, base: bytes) -> bytes:
    """``base`` with one numeric token (hierarchy or motion) replaced by a bad one."""
    text = base.decode("latin-1")
    spans = [m.span() for m in re.finditer(r"-?\d+(\.\d+)?(e-?\d+)?", text)]
    a, b = spans[draw(st.integers(0, len(spans) - 1))]
    return (text[:a] + draw(st.sampled_from(BAD_NUMBERS)) + text[b:]).encode("utf-8")


def test_the_base_files_are_valid(synthetic, tmp_path) -> None:
    clip = read_bvh(_write(tmp_path, synthetic))
    assert clip.n_frames == FRAMES


def _write(tmp: Path, data: bytes) -> Path:
    p = tmp / "base.bvh"
    p.write_bytes(data)
    return p


@SETTINGS
@given(data=st.data())
def test_synthetic_byte_mutations(synthetic, tmp_path, data) -> None:
    check(data.draw(mutated(synthetic)), tmp_path)


@SETTINGS
@given(data=st.data())
def test_synthetic_mangled_numbers(synthetic, tmp_path, data) -> None:
    check(data.draw(mangled_number(synthetic)), tmp_path)


@SETTINGS
@given(data=st.data())
def test_cmu_byte_mutations(cmu, tmp_path, data) -> None:
    base = data.draw(st.sampled_from(cmu))
    check(data.draw(mutated(base)), tmp_path)


@SETTINGS
@given(data=st.data())
def test_cmu_mangled_numbers(cmu, tmp_path, data) -> None:
    base = data.draw(st.sampled_from(cmu))
    check(data.draw(mangled_number(base)), tmp_path)


@SETTINGS
@given(raw=st.binary(max_size=400))
def test_arbitrary_bytes(tmp_path, raw) -> None:
    check(raw, tmp_path)

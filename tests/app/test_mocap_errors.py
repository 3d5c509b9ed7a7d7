"""``python -m hrc_sim.mocap`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hrc_sim.human.mocap import write_bvh
from tests.app.bad_inputs import OLD, Case, one_line_tests

CASES: list[Case] = [
    Case("mocap-info-missing", "hrc_sim.mocap", ("info", "{d}/missing.bvh"),
         ("missing.bvh", "cannot read")),
    Case("mocap-info-truncated", "hrc_sim.mocap", ("info", "{d}/trunc.bvh"),
         ("trunc.bvh:", "truncated")),
    Case("mocap-info-header-truncated", "hrc_sim.mocap", ("info", "{d}/head.bvh"),
         ("head.bvh:", "truncated")),
    Case("mocap-info-garbled", "hrc_sim.mocap", ("info", "{d}/garbled.bvh"),
         ("garbled.bvh:1", "expected 'HIERARCHY'")),
    Case("mocap-info-nan", "hrc_sim.mocap", ("info", "{d}/nan.bvh"),
         ("nan.bvh:", "non-finite value 'nan'")),
    Case("mocap-info-annotation-contradicts", "hrc_sim.mocap",
         ("info", "{d}/contra/session_0000.bvh"), ("session_0000.json", "after the clip's end")),
    Case("mocap-generate-zero", "hrc_sim.mocap",
         ("generate", "--sessions", "0", "--out", "{d}/gen0"), ("--sessions",), out="gen0"),
    Case("mocap-generate-bad-knob", "hrc_sim.mocap",
         ("generate", "--sessions", "1", "--noise-deg", "lots", "--out", "{d}/gen1"),
         ("--noise-deg", "'lots'"), out="gen1"),
    Case("mocap-generate-out-under-a-file", "hrc_sim.mocap",
         ("generate", "--sessions", "1", "--workers", "1", "--out", "{d}/afile/x"),
         ("afile", "Not a directory")),
    Case("mocap-unknown-command", "hrc_sim.mocap", ("convert", "x.bvh"), ("invalid choice",)),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)


def test_write_bvh_refuses_nan_and_keeps_the_old_file(tmp_path) -> None:
    from hrc_sim.human.mocap import MocapError
    from hrc_sim.human.mocap.generator import generate_session

    clip = generate_session(0, seed=1).clip
    out = tmp_path / "x.bvh"
    out.write_bytes(OLD)
    rot = clip.rotations.copy()
    rot[3, 2, 0, 0] = np.nan
    with pytest.raises(MocapError, match="non-finite"):
        write_bvh(dataclasses.replace(clip, rotations=rot), out)
    assert out.read_bytes() == OLD and [p.name for p in tmp_path.iterdir()] == ["x.bvh"]

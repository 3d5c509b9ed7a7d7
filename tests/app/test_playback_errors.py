"""``python -m hrc_sim.playback`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from tests.app.bad_inputs import Case, one_line_tests

CASES: list[Case] = [
    Case("playback-missing", "hrc_sim.playback", ("{d}/missing.bvh",), ("missing.bvh",)),
    Case("playback-truncated", "hrc_sim.playback", ("{d}/trunc.bvh",), ("trunc.bvh:",)),
    Case("playback-annotation-contradicts", "hrc_sim.playback",
         ("{d}/contra/session_0000.bvh",), ("session_0000.json", "after the clip's end")),
    Case("playback-no-annotation", "hrc_sim.playback", ("{d}/good.bvh",),
         ("good.json", "cannot read the annotation")),
    Case("playback-start-nan", "hrc_sim.playback",
         ("{d}/sess/session_0000.bvh", "--start", "nan"), ("start_s=nan", "not finite")),
    Case("playback-range-past-the-end", "hrc_sim.playback",
         ("{d}/sess/session_0000.bvh", "--start", "9999"), ("start_s=9999", "bad range")),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)

"""``python -m hrc_sim.scene`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from tests.app.bad_inputs import Case, one_line_tests

CASES: list[Case] = [
    Case("scene-unknown-camera", "hrc_sim.scene", ("--render", "{d}/s1.png", "--camera", "top"),
         ("--camera", "'top'"), out="s1.png"),
    Case("scene-tiny-width", "hrc_sim.scene", ("--render", "{d}/s2.png", "--width", "4"),
         ("--width",), out="s2.png"),
    Case("scene-not-png", "hrc_sim.scene", ("--render", "{d}/s3.jpg"), ("s3.jpg", "PNG"),
         out="s3.jpg"),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)

"""``python -m hrc_sim.retarget`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from tests.app.bad_inputs import Case, one_line_tests

CASES: list[Case] = [
    Case("retarget-missing", "hrc_sim.retarget", ("{d}/missing.bvh", "--out", "{d}/r1.npz"),
         ("missing.bvh", "no such file"), out="r1.npz"),
    Case("retarget-truncated", "hrc_sim.retarget", ("{d}/trunc.bvh", "--out", "{d}/r2.npz"),
         ("trunc.bvh:", "truncated"), out="r2.npz"),
    Case("retarget-nan-keeps-old", "hrc_sim.retarget", ("{d}/nan.bvh", "--out", "{d}/r3.npz"),
         ("nan.bvh:", "non-finite"), out="r3.npz", keep=True),
    Case("retarget-garbled", "hrc_sim.retarget", ("{d}/garbled.bvh", "--out", "{d}/r4.npz"),
         ("garbled.bvh:1",), out="r4.npz"),
    Case("retarget-unit-scale-zero", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/r5.npz", "--unit-scale", "0"),
         ("good.bvh", "unit scale", "0.0"), out="r5.npz"),
    Case("retarget-unit-scale-nan", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/r6.npz", "--unit-scale", "nan"),
         ("good.bvh", "unit scale", "nan"), out="r6.npz"),
    Case("retarget-empty-range", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/r7.npz", "--start", "99999"),
         ("good.bvh", "--start 99999", "no frame"), out="r7.npz"),
    Case("retarget-out-folder-missing", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/nodir/r.npz"), ("nodir", "does not exist")),
    Case("retarget-negative-scale", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/r8.npz", "--scale", "-1", "--stop", "5"),
         ("scale must be positive", "-1"), out="r8.npz"),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)

"""``python -m hrc_sim.evaluate`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from tests.app.bad_inputs import Case, one_line_tests

CASES: list[Case] = [
    Case("evaluate-unknown-policy", "hrc_sim.evaluate",
         ("--policy", "greedy", "--out", "{d}/e1.json"), ("--policy", "'greedy'"),
         out="e1.json"),
    Case("evaluate-zero-episodes", "hrc_sim.evaluate",
         ("--policy", "oracle", "--episodes", "0", "--out", "{d}/e2.json"), ("--episodes",),
         out="e2.json"),
    Case("evaluate-missing-run", "hrc_sim.evaluate",
         ("--checkpoint", "{d}/norun", "--data", "{d}/sess", "--out", "{d}/e3.json"),
         ("norun", "no such run"), out="e3.json"),
    Case("evaluate-garbage-run-keeps-old", "hrc_sim.evaluate",
         ("--checkpoint", "{d}/run_garbage", "--reward", "fixed", "--data", "{d}/sess",
          "--allow-unfinished", "--out", "{d}/e4.json"),
         ("run_garbage/", "not a readable checkpoint"), out="e4.json", keep=True),
    Case("evaluate-unfinished-run", "hrc_sim.evaluate",
         ("--checkpoint", "{d}/run_garbage", "--out", "{d}/e4b.json"),
         ("run_garbage: an unfinished training run", "--resume", "--allow-unfinished"),
         out="e4b.json"),
    Case("evaluate-missing-data", "hrc_sim.evaluate",
         ("--policy", "oracle", "--data", "{d}/nodata", "--out", "{d}/e5.json"),
         ("nodata", "not a folder of sessions"), out="e5.json"),
    Case("evaluate-annotation-contradicts", "hrc_sim.evaluate",
         ("--policy", "oracle", "--reward", "fixed", "--data", "{d}/contra",
          "--out", "{d}/e6.json"), ("contra/session_", ".json", "after the clip's end"),
         out="e6.json"),
    Case("evaluate-out-under-a-file", "hrc_sim.evaluate",
         ("--policy", "oracle", "--reward", "fixed", "--data", "{d}/sess",
          "--out", "{d}/afile/e.json"), ("afile",)),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)

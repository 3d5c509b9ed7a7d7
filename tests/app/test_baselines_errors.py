"""``python -m hrc_sim.baselines`` fed the mistakes users make: one line on stderr, non-zero
exit, no traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from tests.app.bad_inputs import Case, one_line_tests

CASES: list[Case] = [
    Case("baselines-missing-run", "hrc_sim.baselines", ("{d}/norun",),
         ("norun", "not a finished training run"), out="norun"),
    Case("baselines-config-wrong-key", "hrc_sim.baselines", ("{d}/run_badkey",),
         ("run_badkey/config.json", "unknown key(s) latnt_dim"),
         out="run_badkey/baselines.json"),
    Case("baselines-corrupt-config", "hrc_sim.baselines", ("{d}/run_badjson",),
         ("run_badjson/config.json", "not valid JSON"), out="run_badjson/baselines.json"),
    Case("baselines-unknown-method", "hrc_sim.baselines", ("{d}/run_badkey", "--methods", "svm"),
         ("--methods", "'svm'")),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)

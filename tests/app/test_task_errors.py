"""``python -m hrc_sim.task`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from tests.app.bad_inputs import Case, one_line_tests

CASES: list[Case] = [
    Case("task-unknown-flag", "hrc_sim.task", ("--show", "--tree", "1"), ("--tree",)),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)

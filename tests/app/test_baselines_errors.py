"""``python -m hrc_sim.baselines`` fed the mistakes users make: one line on stderr, non-zero
exit, no traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.app.bad_inputs import Case, check_case, run_cases, work_folder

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


@pytest.fixture(scope="module")
def ran(tmp_path_factory) -> tuple[Path, dict]:
    work = work_folder(tmp_path_factory)
    return work, run_cases(CASES, work)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_gives_one_line_and_no_output(case: Case, ran) -> None:
    work, results = ran
    check_case(case, results[case.id], work)

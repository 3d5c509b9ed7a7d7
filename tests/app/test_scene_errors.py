"""``python -m hrc_sim.scene`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.app.bad_inputs import Case, check_case, run_cases, work_folder

CASES: list[Case] = [
    Case("scene-unknown-camera", "hrc_sim.scene", ("--render", "{d}/s1.png", "--camera", "top"),
         ("--camera", "'top'"), out="s1.png"),
    Case("scene-tiny-width", "hrc_sim.scene", ("--render", "{d}/s2.png", "--width", "4"),
         ("--width",), out="s2.png"),
    Case("scene-not-png", "hrc_sim.scene", ("--render", "{d}/s3.jpg"), ("s3.jpg", "PNG"),
         out="s3.jpg"),
]


@pytest.fixture(scope="module")
def ran(tmp_path_factory) -> tuple[Path, dict]:
    work = work_folder(tmp_path_factory)
    return work, run_cases(CASES, work)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_gives_one_line_and_no_output(case: Case, ran) -> None:
    work, results = ran
    check_case(case, results[case.id], work)

"""hrc_sim.app.bench_sweep: each sweep script's grid file, named after it, shrunk by its flags."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hrc_sim.app import bench_sweep as P
from hrc_sim.app.bench_outputs import CHECKOUT

BENCH = CHECKOUT / "benchmarks"


def _sweep_scripts() -> dict[str, Path]:
    """Each benchmark script that reads a sweep file: its name and its path."""
    return {p.stem: p for p in sorted(BENCH.glob("*/*.py"))
            if "P.build_sweep(NAME" in p.read_text()}


def test_every_sweep_file_is_named_after_the_script_that_reads_it():
    scripts = _sweep_scripts()
    assert {"paper_fig4", "paper_fig5", "paper_fig6", "beta_sweep", "motion_learning",
            "reward_sources"} <= set(scripts)
    files = {p.stem for p in (BENCH / "sweeps").glob("*.json")}
    assert set(scripts) <= files
    assert files - set(scripts) == {"learning"}  # learning.py's, read also by end_to_end.py
    assert "P.build_sweep(\"learning\"" in (BENCH / "paper" / "learning.py").read_text()


@pytest.mark.parametrize("name", ["paper_fig4", "motion_learning", "learning"])
def test_the_shrink_flags_apply_to_the_sweep(name, tmp_path):
    raw = json.loads((BENCH / "sweeps" / f"{name}.json").read_text())
    full = P.build_sweep(name, P.parser(name, "doc").parse_args(["--out", str(tmp_path)]))
    assert len(full.jobs) == len(raw["seeds"]) * max(1, _grid_size(raw))
    args = P.parser(name, "doc").parse_args(["--seeds", "1", "--iterations", "3", "--sessions",
                                             "8", "--set", "lstm_hidden=16", "--out",
                                             str(tmp_path)])
    small = P.build_sweep(name, args)
    assert len(small.jobs) == max(1, _grid_size(raw)) and small.out == tmp_path
    for job in small.jobs:
        assert job.overrides["seed"] == raw["seeds"][0]
        assert (job.overrides["iterations"], job.overrides["sessions"]) == (3, 8)
        if "lstm_hidden" not in raw.get("grid", {}):
            assert job.overrides["lstm_hidden"] == 16
    full_note, note = P.reduced_note(small)
    assert not full_note and "REDUCED" in note


def test_a_bad_shrink_flag_is_refused(tmp_path):
    with pytest.raises(ValueError, match="--set 'x': expected KEY=VALUE"):
        P.build_sweep("learning", P.parser("learning", "doc").parse_args(
            ["--set", "x", "--out", str(tmp_path)]))


def _grid_size(raw: dict) -> int:
    n = 1
    for values in raw.get("grid", {}).values():
        n *= len(values)
    return n if raw.get("grid") else 0

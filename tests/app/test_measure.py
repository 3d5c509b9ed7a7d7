"""The measure command: it writes a valid durations file and refuses a corrupt one in one line."""

from __future__ import annotations

import json

from hrc_sim.app import measure as measure_cmd
from hrc_sim.work.timing import SKILL_VARIANTS, DurationTable


def test_measure_cli_writes_a_valid_file(tmp_path, capsys):
    out = tmp_path / "d.json"
    assert measure_cmd.main(["--trials", "1", "--seed", "2", "--out", str(out),
                            "--no-progress"]) == 0
    table = DurationTable.load(out)
    assert table.trials == 1 and table.seed == 2
    for v in SKILL_VARIANTS:
        s = table.skills[v]
        assert s.successes == 1 and s.trials == 1
        assert s.mean_s >= s.lower_bound_s > 0
        assert s.max_speed_ratio <= 1.05
    doc = json.loads(out.read_text())
    assert [r["cap_s"] for r in doc["rewards"]["fixed"]] == [4.0, 3.5, 3.5, 3.5, 3.5, 4.5, 4.5,
                                                             3.5]
    assert len(doc["rewards"]["timing"]) == 8
    text = capsys.readouterr().out
    assert "ready_item1_L" in text and "fixed" in text and "timing" in text


def test_corrupt_durations_file_gives_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": 1, "seed": 0, "trials": 1, "skills": {"lift": {}}')
    assert measure_cmd.main(["--show", str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and "JSON" in err
    bad.write_text(json.dumps({"schema": 1, "seed": 0, "trials": 1, "skills": {}}))
    assert measure_cmd.main(["--show", str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "skills.ready_item1_L: missing" in err

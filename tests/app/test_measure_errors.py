"""``python -m hrc_sim.measure`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

import dataclasses

from tests.app.bad_inputs import OLD, Case, one_line_tests

CASES: list[Case] = [
    Case("measure-show-missing", "hrc_sim.measure", ("--show", "{d}/missing.json"),
         ("missing.json", "cannot read")),
    Case("measure-show-schema", "hrc_sim.measure", ("--show", "{d}/dur_schema.json"),
         ("dur_schema.json", "schema: expected 1, got 2")),
    Case("measure-show-wrong-key", "hrc_sim.measure", ("--show", "{d}/dur_key.json"),
         ("dur_key.json", "skills.lift.mean_sec", "unknown key")),
    Case("measure-show-extra-top-key", "hrc_sim.measure", ("--show", "{d}/dur_extra.json"),
         ("dur_extra.json", "extra", "unknown key")),
    Case("measure-show-nan", "hrc_sim.measure", ("--show", "{d}/dur_nan.json"),
         ("dur_nan.json", "skills.lift.mean_s", "not a finite number")),
    Case("measure-show-truncated", "hrc_sim.measure", ("--show", "{d}/dur_trunc.json"),
         ("dur_trunc.json", "not valid JSON")),
    Case("measure-trials-zero", "hrc_sim.measure", ("--trials", "0", "--out", "{d}/m1.json"),
         ("--trials",), out="m1.json"),
    Case("measure-out-is-a-folder", "hrc_sim.measure", ("--trials", "1", "--out", "{d}/sess"),
         ("sess", "is a folder")),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)


def _one_measure_episode(monkeypatch, init) -> None:
    from hrc_sim.robot import measure
    from hrc_sim.robot.episodes import EpisodeSpec

    monkeypatch.setattr(measure, "episode_specs",
                        lambda trials: [EpisodeSpec("pick_place", 1, "L", 0)])
    monkeypatch.setattr(measure, "_init_worker", init)


def _measure_error(tmp_path, capsys) -> str:
    from hrc_sim.app import measure as measure_cmd

    out = tmp_path / "durations.json"
    out.write_bytes(OLD)
    assert measure_cmd.main(["--trials", "1", "--out", str(out), "--no-progress"]) == 1
    assert out.read_bytes() == OLD
    assert not list(tmp_path.glob(".durations.json.*"))
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(err) == 1
    return err[0]


def test_measure_with_a_box_out_of_reach_reports_the_unreachable_waypoint(
        monkeypatch, tmp_path, capsys) -> None:
    from hrc_sim.cell.layout import DEFAULT_LAYOUT
    from hrc_sim.robot import measure
    from hrc_sim.robot.skills import SkillWorld

    far = dataclasses.replace(DEFAULT_LAYOUT, box_positions={"L": (0.7, 0.11),
                                                             "R": (0.7, -0.11)})

    def init(safety: str = "pfl") -> None:
        measure._WORLD = SkillWorld(far)

    _one_measure_episode(monkeypatch, init)
    err = _measure_error(tmp_path, capsys)
    assert "ready.hover" in err and "unreachable" in err and "0.7" in err


def test_measure_that_goes_unstable_stops_with_one_line(monkeypatch, tmp_path, capsys) -> None:
    from hrc_sim.robot import measure
    from hrc_sim.robot.skills import SkillWorld

    def init(safety: str = "pfl") -> None:
        measure._WORLD = SkillWorld()
        measure._WORLD.model.opt.gravity[:] = (0.0, 0.0, -1e12)  # accelerations blow up

    _one_measure_episode(monkeypatch, init)
    err = _measure_error(tmp_path, capsys)
    assert "simulation unstable" in err and "BADQACC" in err

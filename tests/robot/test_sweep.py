"""hrc_sim.robot.sweep: every skill's swept tool, as shipped and as the measure command makes it."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.app.measure import main as measure_main
from hrc_sim.cell.layout import DEFAULT_LAYOUT
from hrc_sim.robot.sweep import DEFAULT_SWEEPS, SweepError, load_sweeps, save_sweeps
from hrc_sim.work.timing import SKILL_VARIANTS, TimingReward


def test_the_shipped_sweeps_have_every_variant_at_its_measured_duration():
    sweeps = load_sweeps()
    durations = TimingReward.default().durations
    assert list(sweeps) == list(SKILL_VARIANTS)
    for v, s in sweeps.items():
        assert s.spheres.shape[1:] == ((4, 4) if v in ("lift", "unlift") else (2, 4))
        # one trial against the mean of twenty (their spread is about 0.07 s)
        assert s.duration_s == pytest.approx(durations.mean(v), abs=0.35), v
        tail = np.flatnonzero(s.last_path)
        assert tail[-1] == len(s.spheres) - 1 and np.all(np.diff(tail) == 1)  # a suffix
    for p in ("L", "R"):
        x, y, _ = DEFAULT_LAYOUT.box_position(p)
        hover = sweeps[f"ready_item1_{p}"].spheres[-1, -1, :3]  # the TCP where it waits
        assert np.hypot(hover[0] - x, hover[1] - y) < 0.05


def test_a_sweeps_file_without_a_variant_or_not_one_is_refused(tmp_path):
    sweeps = load_sweeps()
    del sweeps["unlift"]
    short = tmp_path / "short.npz"
    save_sweeps(short, sweeps)
    with pytest.raises(SweepError, match=r"short\.npz: no sweep of unlift"):
        load_sweeps(short)
    junk = tmp_path / "junk.npz"
    junk.write_text("not a zip")
    with pytest.raises(SweepError, match=r"junk\.npz: cannot read sweeps"):
        load_sweeps(junk)


def test_measure_sweeps_remakes_the_shipped_file(tmp_path):
    out = tmp_path / "sweeps.npz"
    assert measure_main(["--sweeps", str(out)]) == 0
    made, shipped = load_sweeps(out), load_sweeps(DEFAULT_SWEEPS)
    for v in SKILL_VARIANTS:
        assert made[v].spheres.shape == shipped[v].spheres.shape, v
        assert np.abs(made[v].spheres - shipped[v].spheres).max() < 1e-3, v
        assert np.array_equal(made[v].last_path, shipped[v].last_path), v
        assert made[v].body.shape == shipped[v].body.shape, v  # shipped as float16
        assert np.abs(made[v].body - shipped[v].body).max() < 2e-3, v

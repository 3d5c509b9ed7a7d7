"""hrc_sim.robot.sweep: every skill's swept tool, as shipped and as the measure command makes it."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.app.measure import main as measure_main
from hrc_sim.cell.layout import DEFAULT_LAYOUT
from hrc_sim.robot.sweep import (
    DEFAULT_SWEEPS,
    SweepError,
    load_sweeps,
    placed_variant,
    save_sweeps,
)
from hrc_sim.work.timing import SKILL_VARIANTS, TimingReward

PLACED = sorted([placed_variant(v, f"box{k}_{p}") for v in ("lift", "unlift") for k in (1, 2)
                 for p in ("L", "R")] + [placed_variant(f"return_item{k}", p) for k in (1, 2)
                                         for p in ("L", "R")])


def test_the_shipped_sweeps_have_every_variant_at_its_measured_duration():
    sweeps = load_sweeps()
    durations = TimingReward.default().durations
    assert list(sweeps) == [*SKILL_VARIANTS, *PLACED]
    for v, s in sweeps.items():
        lifts = v.split("@")[0] in ("lift", "unlift")
        assert s.spheres.shape[1:] == ((4, 4) if lifts else (2, 4))
        # one trial against the mean of twenty (their spread is about 0.07 s)
        assert s.duration_s == pytest.approx(durations.mean(v.split("@")[0]), abs=0.35), v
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
    assert list(made) == list(shipped)
    for v in made:
        assert made[v].spheres.shape == shipped[v].spheres.shape, v
        assert np.abs(made[v].spheres - shipped[v].spheres).max() < 1e-3, v
        assert np.array_equal(made[v].last_path, shipped[v].last_path), v
        assert made[v].body.shape == shipped[v].body.shape, v  # shipped as float16
        assert np.abs(made[v].body - shipped[v].body).max() < 2e-3, v


def test_a_lift_and_a_return_have_a_sweep_for_each_place_they_start_from():
    """The lift's grippers go to where the box is, the return's start over the position the
    item was carried to: the sweep of one place is 0.1-0.4 m off another's."""
    sweeps = load_sweeps()
    for v in PLACED:
        base = sweeps[v.split("@")[0]].spheres
        here = sweeps[v].spheres
        n = min(len(base), len(here))
        off = float(np.linalg.norm(here[:n, :, :3] - base[:n, :, :3], axis=2).max())
        if v in ("lift@box1_L", "unlift@box1_L"):  # the measurement trial's own place
            assert off < 1e-6, v
        elif v in ("return_item1@L", "return_item2@R"):  # its place, after a reroute there
            assert off < 0.05, (v, off)
        else:
            assert off > 0.1, (v, off)
    for p in ("L", "R"):  # the return starts where the ready over p waits
        for k in (1, 2):
            start = sweeps[placed_variant(f"return_item{k}", p)].spheres[0, -1, :3]
            hover = sweeps[f"ready_item{k}_{p}"].spheres[-1, -1, :3]
            assert np.linalg.norm(start - hover) < 0.01

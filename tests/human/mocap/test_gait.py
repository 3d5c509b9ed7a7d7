"""hrc_sim.human.mocap.gait: the walk's phase keeps the walk ratio."""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap.gait import walk_ratio_phase


def test_walk_ratio_phase_keeps_the_walk_ratio() -> None:
    fps, step, cruise = 100.0, 0.75, 1.36
    for v in (0.6, 1.0, 1.36):
        speed = np.full(1001, v)  # 10 s at constant speed
        phi = walk_ratio_phase(speed, fps, step, cruise)
        cadence = phi[-1] / 10.0  # steps/s
        expected = np.sqrt(v / (step**2 / cruise))
        assert abs(cadence - expected) / expected < 0.05  # rounded to whole steps
        assert abs((v / cadence) / cadence - step**2 / cruise) / (step**2 / cruise) < 0.1
    assert walk_ratio_phase(np.full(50, 0.3), fps, step, cruise, 3)[-1] == 3  # at least min

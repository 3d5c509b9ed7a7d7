"""hrc_sim.robot.executor: the time-scaled reference keeps to the speed limits."""

from __future__ import annotations

import numpy as np

from hrc_sim.robot.executor import time_scale
from hrc_sim.robot.planner import VMAX, step_times


def test_reference_respects_the_speed_limits():
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.normal(scale=0.02, size=(60, 14)), axis=0)
    q, qd = time_scale(path, 0.8, 0.15, 0.002)
    assert np.max(np.abs(qd) / VMAX) <= 0.8 + 1e-9
    np.testing.assert_allclose(q[-1], path[-1], atol=1e-9)
    assert len(q) * 0.002 >= step_times(path).sum() / 0.8

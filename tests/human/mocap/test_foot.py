"""hrc_sim.human.mocap.foot: the rolling foot's pose is continuous and keeps its pivots."""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap.foot import FootShape, ankle_pose


def test_rolling_foot_pose_is_continuous_and_keeps_its_pivots() -> None:
    shape = FootShape(ankle_h=0.08, toe_x=0.14, heel_x=0.065)
    fp, yaw, r = np.array([1.0, 2.0]), np.array(0.3), 0.03
    flat = ankle_pose(fp, yaw, np.array(0.0), shape, r)
    np.testing.assert_allclose(flat, [1.0, 2.0, 0.08], atol=1e-12)
    for eps in (1e-4, -1e-4):  # both branches meet at flat
        assert np.linalg.norm(ankle_pose(fp, yaw, np.array(eps), shape, r) - flat) < 2e-5
    fwd = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    for p in (-0.42, -0.2):  # toe up: the heel point stays where it was on the floor
        a = ankle_pose(fp, yaw, np.array(p), shape, r)
        heel = a + (-shape.heel_x * np.cos(p) - shape.ankle_h * np.sin(p)) * fwd \
            + np.array([0, 0, shape.heel_x * np.sin(p) - shape.ankle_h * np.cos(p)])
        np.testing.assert_allclose(heel, [*(fp - shape.heel_x * fwd[:2]), 0.0], atol=1e-12)
    p = 0.7  # toe down: rolls on the forefoot; the toe joint stays within 2 cm of the floor
    a = ankle_pose(fp, yaw, np.array(p), shape, r)
    toe_z = a[2] - shape.toe_x * np.sin(p) - (shape.ankle_h - 0.02) * np.cos(p)
    assert 0.0 < toe_z < 0.04 and a[2] > 0.14  # the heel is up, the ankle 7 cm higher

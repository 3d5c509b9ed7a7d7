"""hrc_sim.human.mocap.rotations: Euler angles round-trip in every order."""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap.rotations import (
    euler_to_matrix,
    matrix_to_euler,
)


def test_euler_round_trip() -> None:
    rng = np.random.default_rng(1)
    for order in ("ZYX", "ZXY", "YXZ", "XYZ", "XZY", "YZX"):
        ang = rng.uniform(-np.pi, np.pi, (200, 3))
        ang[:, 1] = rng.uniform(-1.5, 1.5, 200)
        r = euler_to_matrix(ang, order)
        back = euler_to_matrix(matrix_to_euler(r, order), order)
        assert np.abs(back - r).max() < 1e-10, order
    # gimbal lock still reproduces the matrix
    r = euler_to_matrix(np.array([0.3, np.pi / 2, 0.4]), "YXZ")
    assert np.abs(euler_to_matrix(matrix_to_euler(r, "YXZ"), "YXZ") - r).max() < 1e-9

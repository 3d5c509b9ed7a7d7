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


def test_matmul_has_the_bits_of_einsum_and_broadcasts_like_the_operator() -> None:
    """The products summed in the inner index's order, as ``einsum`` does without BLAS (the
    bits BVH files and generated sessions were made with), for stacks, a single matrix against
    a stack either side and broadcast stack axes; a C-contiguous result; a shape that does not
    chain is refused."""
    import pytest

    from hrc_sim.human.mocap.rotations import matmul

    rng = np.random.default_rng(2)
    for sa, sb in (((3, 3), (3, 3)), ((50, 3, 3), (3, 3)), ((3, 3), (7, 4, 3, 3)),
                   ((6, 1, 3, 3), (6, 5, 3, 3)), ((2, 3), (3, 4)), ((9, 4, 4), (9, 4, 4))):
        a, b = rng.normal(size=sa), rng.normal(size=sb)
        got = matmul(a, b)
        want = np.einsum("...ij,...jk->...ik", a, b)
        assert got.shape == (a @ b).shape and got.flags.c_contiguous
        assert got.tobytes() == want.tobytes(), (sa, sb)
        assert np.allclose(got, a @ b, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="do not chain"):
        matmul(np.ones((3, 2)), np.ones((3, 3)))

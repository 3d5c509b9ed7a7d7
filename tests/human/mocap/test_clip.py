"""hrc_sim.human.mocap.clip: forward kinematics, by hand and over a long clip."""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap import (
    ROKOKO21,
    Clip,
    Skeleton,
)
from hrc_sim.human.mocap.rotations import (
    rot_x,
    rot_z,
)
from tests.human.mocap.clips import random_clip


def test_fk_two_bone_by_hand() -> None:
    sk = Skeleton(("a", "b", "c"), (-1, 0, 1), np.array([[0, 0, 0], [1.0, 0, 0], [0, 2.0, 0]]))
    rot = np.tile(np.eye(3), (2, 3, 1, 1))
    rot[1, 0] = rot_z(np.pi / 2)  # root turns 90 deg about z
    rot[1, 1] = rot_x(np.pi / 2)  # joint b bends 90 deg about its x
    root = np.array([[0.0, 0, 0], [1.0, 1.0, 1.0]])
    p = Clip(sk, 10, root, rot).positions()
    assert np.allclose(p[0], [[0, 0, 0], [1, 0, 0], [1, 2, 0]])
    # frame 1: b = root + Rz(90) (1,0,0) = (1,2,1); c = b + Rz(90) Rx(90) (0,2,0) = b + (0,0,2)
    assert np.allclose(p[1], [[1, 1, 1], [1, 2, 1], [1, 2, 3]])
    bones = np.linalg.norm(p[:, 1:] - p[:, [0, 1]], axis=2)
    assert np.allclose(bones, [1.0, 2.0])


def test_fk_keeps_bone_lengths_on_a_long_clip() -> None:
    """A 10-minute clip (its speed is measured in benchmarks/studies/motion.py, not here)."""
    clip = random_clip(60_000)
    p = clip.positions()
    child, parent = np.array(ROKOKO21.edges).T
    lengths = np.linalg.norm(p[:, child] - p[:, parent], axis=2)
    assert np.abs(lengths - ROKOKO21.bone_lengths()[child]).max() < 1e-12

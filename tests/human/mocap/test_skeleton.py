"""hrc_sim.human.mocap.skeleton: the Rokoko suit's 21 joints, their tree and rest pose."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.human.mocap import (
    ROKOKO21,
    Clip,
    MocapError,
)


def test_rokoko21_interface() -> None:
    assert ROKOKO21.names == (
        "hips", "spine", "chest", "neck", "head", "l_shoulder", "l_upper_arm", "l_forearm",
        "l_hand", "r_shoulder", "r_upper_arm", "r_forearm", "r_hand", "l_thigh", "l_shin",
        "l_foot", "l_toe", "r_thigh", "r_shin", "r_foot", "r_toe")
    n = ROKOKO21.index
    assert ROKOKO21.parents[n("l_forearm")] == n("l_upper_arm")
    assert ROKOKO21.parents[n("r_thigh")] == n("hips")
    assert (n("l_toe"), n("l_foot")) in ROKOKO21.edges and len(ROKOKO21.edges) == 20
    with pytest.raises(MocapError, match="nose"):
        ROKOKO21.index("nose")
    # rest pose: standing T-pose, 1.72 m tall with the feet on z = 0 when the hips are at 0.99
    clip = Clip(ROKOKO21, 100, np.array([[0, 0, 0.99]]), np.tile(np.eye(3), (1, 21, 1, 1)))
    p = clip.positions()[0]
    assert p[n("l_toe"), 2] == pytest.approx(0.02)
    assert p[n("l_foot"), 2] == pytest.approx(0.08)
    assert p[n("l_hand"), 1] > 0.5 and p[n("r_hand"), 1] < -0.5  # left is +y

"""hrc_sim.human.mocap.capsules: the person's upper body as capsules from the suit joints."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.human.mocap.capsules import CAPSULES, HAND_LENGTH_M, HEAD_LIFT_M, body_capsules
from hrc_sim.human.mocap.skeleton import ROKOKO21


def rest_pose() -> np.ndarray:
    """ROKOKO21's joints in its rest pose (offsets summed along the chain), (1, 21, 3)."""
    pos = np.zeros((len(ROKOKO21.names), 3))
    for j, parent in enumerate(ROKOKO21.parents):
        pos[j] = ROKOKO21.offsets[j] + (pos[parent] if parent >= 0 else 0.0)
    return pos[None].astype(np.float32)


def test_the_parts_lie_between_their_joints():
    frames = rest_pose()
    a, b, r = body_capsules(frames)
    names = [c.name for c in CAPSULES]
    idx = {n: i for i, n in enumerate(ROKOKO21.names)}
    j = frames[0]
    assert a.shape == b.shape == (1, len(CAPSULES), 3) and r.shape == (len(CAPSULES),)
    fore = names.index("l_forearm")
    assert np.allclose(a[0, fore], j[idx["l_forearm"]])
    assert np.allclose(b[0, fore], j[idx["l_hand"]])
    hand = names.index("l_hand")
    along = j[idx["l_hand"]] - j[idx["l_forearm"]]
    expect = j[idx["l_hand"]] + HAND_LENGTH_M * along / np.linalg.norm(along)
    assert np.allclose(b[0, hand], expect, atol=1e-6)  # on along the forearm
    head = names.index("head")
    assert np.allclose(a[0, head], j[idx["head"]] + [0, 0, HEAD_LIFT_M])
    assert np.allclose(a[0, head], b[0, head])  # a sphere


def test_frames_of_another_shape_are_refused():
    with pytest.raises(ValueError, match=r"expected \(T, 21, 3\), got \(5, 17, 3\)"):
        body_capsules(np.zeros((5, 17, 3), np.float32))

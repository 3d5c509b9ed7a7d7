"""hrc_sim.human.mocap.pose: the soft leg IK keeps the knee from snapping straight."""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap.pose import two_bone_ik
from hrc_sim.human.mocap.styles import V2


def test_soft_leg_ik_keeps_the_knee_from_snapping() -> None:
    """A foothold moving 5 mm per frame (0.5 m/s at 100 fps) through full extension: the hard
    clamp moves the knee by 4.6 cm in the frame the leg bends again; soft IK (v2) by at most
    1 cm, twice the foot's step, as a knee near extension moves."""
    a, b = 0.43, 0.43
    hip = np.zeros((81, 3))
    target = np.stack([np.zeros(81), np.zeros(81), -np.linspace(0.70, 1.10, 81)[::-1]], -1)
    pole = np.tile([1.0, 0.0, 0.0], (81, 1))
    steps = {}
    for soft in (0.0, V2.leg_soft_reach):
        u, _, _, miss = two_bone_ik(hip, target, a, b, pole, soft)
        knee = a * u
        steps[soft] = np.linalg.norm(np.diff(knee, axis=0), axis=1).max()
        reach = np.linalg.norm(target, axis=1)
        assert np.all(miss[reach < (a + b) * (1 - V2.leg_soft_reach) - 1e-9] < 1e-9)
        assert np.all(miss[reach > a + b] > reach[reach > a + b] - (a + b) - 1e-6)
    assert steps[0.0] > 0.035  # the snap
    assert steps[V2.leg_soft_reach] < 0.0125

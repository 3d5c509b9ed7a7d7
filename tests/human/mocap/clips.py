"""Hand-made clips for the mocap tests."""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap import (
    ROKOKO21,
    Clip,
)
from hrc_sim.human.mocap.rotations import (
    rotvec_to_matrix,
)


def random_clip(n: int = 40, seed: int = 0) -> Clip:
    rng = np.random.default_rng(seed)
    rot = rotvec_to_matrix(rng.normal(0, 1.2, (n, ROKOKO21.n_joints, 3)))
    root = rng.normal(0, 0.2, (n, 3)) + [0, 0, 0.95]
    return Clip(ROKOKO21, 100.0, root, rot)

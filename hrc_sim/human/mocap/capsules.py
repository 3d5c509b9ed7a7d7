"""The person's upper body as capsules, straight from the suit's joint positions.

The safe timing model (:mod:`hrc_sim.robot.holds`) needs the person's geometry near the table at
every suit frame of every session, thousands of sessions' worth, with no retargeting: the
retargeted humanoid follows these joints within a centimetre or so
(docs/results/retarget_speed.md), so capsules between them, with the humanoid's limb radii, stand
for its geoms. Legs are left out: the robot's grippers stay above the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_sim.human.mocap.skeleton import ROKOKO21

HAND_LENGTH_M = 0.17
"""Wrist to fingertips, along the forearm: the humanoid's hand (0.09 m) and fingers (0.08 m)."""
HEAD_LIFT_M = 0.08
"""The head's centre above ROKOKO21's head joint (its end site is 0.12 m above)."""


@dataclass(frozen=True)
class Capsule:
    """One body part: a segment between two suit joints (or a joint and an extension)."""

    name: str
    start: str
    end: str | None  # None: the start joint extended (the hand along the forearm, the head up)
    radius_m: float
    region: str  # its ISO/TS 15066 body region (hrc_sim.robot.pfl.REGIONS)


CAPSULES: tuple[Capsule, ...] = (
    Capsule("l_upper_arm", "l_upper_arm", "l_forearm", 0.045, "upper_arm"),
    Capsule("l_forearm", "l_forearm", "l_hand", 0.06, "lower_arm"),
    Capsule("l_hand", "l_hand", None, 0.058, "hand"),
    Capsule("r_upper_arm", "r_upper_arm", "r_forearm", 0.045, "upper_arm"),
    Capsule("r_forearm", "r_forearm", "r_hand", 0.06, "lower_arm"),
    Capsule("r_hand", "r_hand", None, 0.058, "hand"),
    Capsule("head", "head", None, 0.11, "skull"),
    Capsule("torso", "hips", "spine", 0.155, "chest"),
)
"""The parts checked, with radii of dm_control's CMU humanoid (humerus 0.042, radius 0.03, hand
0.035 half-width with fingers, head 0.095 plus the neck, thorax 0.095 by its 0.057 half-length
and the back's clavicles)."""


def body_capsules(frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The :data:`CAPSULES` at every frame of ``frames`` ((T, 21, 3) ROKOKO21 joint positions).

    Returns:
        ``(a, b, radius)``: the segments' ends, each (T, C, 3) float32, and the radii (C,).
    """
    if frames.ndim != 3 or frames.shape[1:] != (len(ROKOKO21.names), 3):
        raise ValueError(f"frames: expected (T, {len(ROKOKO21.names)}, 3), got {frames.shape}")
    idx = {n: i for i, n in enumerate(ROKOKO21.names)}
    f = frames.astype(np.float32, copy=False)
    a = np.stack([f[:, idx[c.start]] for c in CAPSULES], axis=1)
    b = np.empty_like(a)
    for j, c in enumerate(CAPSULES):
        if c.end is not None:
            b[:, j] = f[:, idx[c.end]]
        elif c.name == "head":
            b[:, j] = a[:, j] + np.float32(HEAD_LIFT_M) * np.array([0, 0, 1], np.float32)
            a[:, j] = b[:, j]  # a sphere at the head's centre
        else:  # the hand: on along its forearm
            elbow = f[:, idx[c.start.replace("hand", "forearm")]]
            along = a[:, j] - elbow
            along /= np.maximum(np.linalg.norm(along, axis=1, keepdims=True), 1e-6)
            b[:, j] = a[:, j] + np.float32(HAND_LENGTH_M) * along
    return a, b, np.array([c.radius_m for c in CAPSULES], dtype=np.float32)


__all__ = ["CAPSULES", "Capsule", "body_capsules"]

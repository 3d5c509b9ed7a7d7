"""Constants of our ABB YuMi (IRB 14000) model: file paths, joint names, limits and payload.

The MJCF (`yumi.xml`) holds the geometry, dynamics and actuators; this module holds what the code
around it needs to know by name: the joints of each arm in chain order, the joint velocity limits
that the IK enforces (the one place they live), the gripper's travel and speed, the TCP sites and
the payload. Numbers are ABB's specification as collected in ``docs/facts.md`` ("FACTS" in
comments; see README.md in this folder for each number's source).
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = [
    "ARM_ACTUATORS",
    "ARM_JOINTS",
    "GRIPPER_ACTUATORS",
    "GRIPPER_JOINTS",
    "GRIPPER_MAX_SPEED",
    "GRIPPER_TRAVEL",
    "HOME_KEYFRAME",
    "MESH_DIR",
    "MIRROR_SIGNS",
    "PAYLOAD_KG",
    "ROOT_BODY",
    "SCENE_XML",
    "SIDES",
    "TCP_SITES",
    "VELOCITY_LIMITS",
    "YUMI_XML",
    "YumiAssetError",
]


class YumiAssetError(FileNotFoundError):
    """A file of the YuMi model is missing from the installed package."""


_HERE = Path(__file__).resolve().parent

YUMI_XML: Path = _HERE / "yumi.xml"
"""The robot alone: root body ``yumi_body`` at the file's origin, ready to attach."""

SCENE_XML: Path = _HERE / "scene.xml"
"""A standalone viewer scene: the robot on a table, with floor and lights."""

MESH_DIR: Path = _HERE / "assets"
"""The visual meshes (the Orebro description's coarse STLs) and their licence."""

for _path in (YUMI_XML, SCENE_XML, MESH_DIR / "link_1.stl", MESH_DIR / "LICENSE"):
    if not _path.is_file():
        raise YumiAssetError(f"{_path}: YuMi model file is missing (broken install?)")

SIDES: tuple[str, str] = ("r", "l")
"""Arm suffixes: ``r`` is the robot's right arm (on -y), ``l`` its left arm (on +y)."""

ROOT_BODY = "yumi_body"

_CHAIN_AXES = (1, 2, 7, 3, 4, 5, 6)  # ABB axis numbers in chain order (axis 7 is third)

ARM_JOINTS: dict[str, tuple[str, ...]] = {
    s: tuple(f"yumi_joint_{a}_{s}" for a in _CHAIN_AXES) for s in SIDES
}
"""The 7 arm joints of each side, in chain order (base to flange): 1, 2, 7, 3, 4, 5, 6."""

ARM_ACTUATORS: dict[str, tuple[str, ...]] = {
    s: tuple(f"act_{j}" for j in ARM_JOINTS[s]) for s in SIDES
}
"""Position actuators of the arm joints, in the same order as ``ARM_JOINTS`` (ctrl in rad)."""

GRIPPER_JOINTS: dict[str, tuple[str, str]] = {
    s: (f"gripper_{s}_joint", f"gripper_{s}_joint_m") for s in SIDES
}
"""The two prismatic finger joints of each gripper (the second follows the first)."""

GRIPPER_ACTUATORS: dict[str, str] = {s: f"act_gripper_{s}" for s in SIDES}
"""One position actuator per gripper; ctrl is the opening of each finger in m, 0..GRIPPER_TRAVEL."""

MIRROR_SIGNS: tuple[int, ...] = (-1, 1, -1, 1, -1, 1, -1)
"""Chain-order signs that turn a right-arm configuration into its y-mirrored left-arm one."""

_DEG_PER_S_MAIN = 180.0  # ABB max axis speed, axes 1, 2, 7, 3
_DEG_PER_S_WRIST = 400.0  # ABB max axis speed, axes 4, 5, 6

VELOCITY_LIMITS: dict[str, float] = {
    f"yumi_joint_{a}_{s}": math.radians(_DEG_PER_S_MAIN if a in (1, 2, 7, 3) else _DEG_PER_S_WRIST)
    for s in SIDES
    for a in _CHAIN_AXES
}
"""Joint velocity limit in rad/s for every arm joint (ABB datasheet): what the IK enforces."""

GRIPPER_TRAVEL = 0.025
"""Travel of each finger in m (0 = closed, fingers touching; jaw opening is twice this)."""

GRIPPER_MAX_SPEED = 0.025
"""Highest finger speed in m/s that ABB's smart-gripper driver allows; skills ramp ctrl at most
this fast (the position actuator itself would close faster)."""

TCP_SITES: dict[str, str] = {s: f"tcp_{s}" for s in SIDES}
"""Tool centre point sites, between the fingertips; site z axis is the approach direction."""

PAYLOAD_KG = 0.5
"""ABB's rated payload per arm in kg."""

HOME_KEYFRAME = "home"
"""Name of the keyframe with both arms folded in YuMi's usual home pose, grippers open."""

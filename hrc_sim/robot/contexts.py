"""What a skill acts on and what it reports: poses, the skill context, the result.

Plain data shared by :mod:`hrc_sim.robot.skills` (which fills them from the physics state) and
its users (the skill measurements, the closed loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

ARM_FOR_ITEM: dict[int, str] = {1: "r", 2: "l"}
"""The arm that serves each bin (and carries its items to either position)."""

RIM_YAWS = (math.pi / 2, -math.pi / 2)
"""Jaw yaw of each arm on the box rim."""


@dataclass(frozen=True)
class ItemPose:
    """An upright item: centre x, y (m), bottom height (m), yaw (rad)."""

    x: float
    y: float
    bottom: float
    yaw: float


@dataclass(frozen=True)
class BoxPose:
    """A box standing on the table: floor centre x, y (m), yaw (rad)."""

    x: float
    y: float
    yaw: float = 0.0


@dataclass(frozen=True)
class Context:
    """What a skill acts on.

    Attributes:
        k: item type (and bin) of the item the arm picks or holds; for the box lift, the box
            type.
        item: item body name (``item{k}_{i}``); ``None`` for the box lift.
        slot: the item's pose in its bin when the episode began (where it is put back).
        p: box position the skill starts from or goes to.
        p_to: the position a reroute goes to.
        box_k: type of the box on the table (``None``: no box on the table).
        box_pose: its pose.
        yaw0: nominal jaw yaw for this arm and item (chosen by the nominal plan).
        rim_yaw: jaw yaw of each arm on the box rim.
    """

    k: int
    item: str | None
    slot: ItemPose | None
    p: str
    p_to: str | None = None
    box_k: int | None = None
    box_pose: BoxPose | None = None
    yaw0: float = 0.0
    rim_yaw: tuple[float, float] = RIM_YAWS

    @property
    def side(self) -> str:
        return ARM_FOR_ITEM[self.k]


@dataclass
class SkillResult:
    """One executed skill.

    Attributes:
        skill: the script's name (``ready``, ``place``, ...).
        success: the state check passed.
        duration_s: simulated time from the skill's start until its end condition held.
        lower_bound_s: time-optimal traversal of the executed joint paths under the axis speed
            limits plus the gripper's travel at its top speed where it moves alone.
        max_speed_ratio: largest ``|qvel| / VMAX`` of any arm joint during the skill.
        reason: why it failed ("" on success).
        ik_pos_err_m: largest TCP residual of the waypoints' IK solutions (m).
        ik_ori_err_deg: largest orientation residual (degrees).
    """

    skill: str
    success: bool
    duration_s: float
    lower_bound_s: float
    max_speed_ratio: float
    reason: str = ""
    ik_pos_err_m: float = 0.0
    ik_ori_err_deg: float = 0.0

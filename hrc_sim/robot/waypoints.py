"""The skills as data: each is a script of TCP waypoints and gripper actions.

A :class:`Move` names an *anchor* (a reference point that :mod:`hrc_sim.robot.skills` computes
from the state: the item to pick, the hover point over a box position, the release point in the
box, the item's slot in its bin, the box rim under each gripper, or home) and a height ``dz``
above it, the speed (fraction of the axis speed limits) for the motion there, and whether the arm
must come to rest there (``fine``: grasp and release points, a skill's last waypoint). A
:class:`Grip` closes or opens the grippers; a :class:`Wait` holds until a state condition holds.
Heights are in m, measured for the TCP (the fingertips).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Anchor = Literal["item", "hover", "box", "slot", "rim", "home"]
JOINT_RAMP_S = 0.3  # s: acceleration ramp of joint-space moves (and of going home)
LINEAR_RAMP_S = 0.15  # s: acceleration ramp of straight TCP moves


@dataclass(frozen=True)
class Move:
    """Go to ``dz`` above ``anchor``.

    Attributes:
        name: waypoint name (errors and reports use it).
        anchor: what the target is relative to (see the module docstring).
        dz: TCP height above the anchor's reference height (m).
        speed: peak speed as a fraction of the axis speed limits.
        fine: come to rest here before the next step.
        gripper: gripper command that starts with this move ("preshape": open just wider than
            what is grasped next; "open": fully open).
        touches_box: the fingers go around the box wall or hold the box on purpose (no
            arm-vs-box collision avoidance).
        joint: move in joint space (MoveJ; transfers) instead of a straight TCP line (MoveL;
            approach, descent, lift).
        place: a fine move that puts down what the arm holds: it also ends once that rests on
            its support (touches something besides the fingers) and the arm has stopped.
        ramp_s: time to reach the peak speed from rest (default: ``JOINT_RAMP_S`` for
            joint-space moves, which turn the heavy shoulder axes a long way against their
            torque limits, else ``LINEAR_RAMP_S``).
    """

    name: str
    anchor: Anchor
    dz: float = 0.0
    speed: float = 0.9
    fine: bool = False
    gripper: Literal["preshape", "open"] | None = None
    touches_box: bool = False
    joint: bool = False
    place: bool = False
    ramp_s: float | None = None

    @property
    def ramp(self) -> float:
        """The acceleration ramp (s): ``ramp_s``, or the default of the move's kind."""
        if self.ramp_s is not None:
            return self.ramp_s
        return JOINT_RAMP_S if (self.joint or self.anchor == "home") else LINEAR_RAMP_S


@dataclass(frozen=True)
class Grip:
    """Close on the object between the fingers, or release it (open a little)."""

    action: Literal["close", "release"]


@dataclass(frozen=True)
class Wait:
    """Hold still until a named state condition holds (``"lifted"``)."""

    condition: Literal["lifted"]
    timeout_s: float = 1.5


Step = Move | Grip | Wait


@dataclass(frozen=True)
class Script:
    """A skill: its steps and whether it uses one arm (``"one"``) or both (``"both"``)."""

    name: str
    steps: tuple[Step, ...]
    arms: Literal["one", "both"] = "one"


APPROACH_DZ = 0.10  # above an item or a slot before going straight down
LIFT_DZ = 0.17  # straight up after a grasp or a release: clear of the tallest box
RETURN_DZ = 0.16  # a returned item goes over its slot at hover height, then straight down
RIM_DZ = 0.08  # above the box rim before going down onto it
BOX_LIFT_DZ = 0.07  # how far the box is lifted

READY = Script("ready", (
    Move("above_item", "item", APPROACH_DZ, speed=0.85, gripper="preshape", joint=True),
    Move("grasp", "item", 0.0, speed=0.25, fine=True),
    Grip("close"),
    Move("lift", "item", LIFT_DZ, speed=0.4),
    Move("hover", "hover", 0.0, speed=0.85, fine=True),
))
"""From home: pick the item from its bin and carry it to hover over the box position."""

PLACE = Script("place", (
    Move("release_point", "box", 0.0, speed=0.5, fine=True, place=True),
    Grip("release"),
    Move("retract", "box", LIFT_DZ, speed=0.5, gripper="open"),
    Move("home", "home", speed=0.85, fine=True),
))
"""From hover: put the item into the box, let go, and go home."""

REROUTE = Script("reroute", (
    Move("hover", "hover", 0.0, speed=0.85, fine=True),
))
"""Carry the held item from hover over one position to hover over the other."""

RETURN = Script("return", (
    Move("above_slot", "slot", RETURN_DZ, speed=0.85),
    Move("slot", "slot", 0.0, speed=0.5, fine=True, place=True),
    Grip("release"),
    Move("retract", "slot", APPROACH_DZ, speed=0.5, gripper="open"),
    Move("home", "home", speed=0.85, fine=True),
))
"""From hover: put the item back where it came from in its bin, let go, and go home."""

LIFT = Script("lift", (
    Move("above_rim", "rim", RIM_DZ, speed=0.85, gripper="preshape", joint=True),
    Move("rim", "rim", 0.0, speed=0.25, fine=True, touches_box=True),
    Grip("close"),
    Move("raise", "rim", BOX_LIFT_DZ, speed=0.25, fine=True, touches_box=True),
    Wait("lifted"),
), arms="both")
"""Both arms pinch the box's side walls at the rim and lift it; ends when it hangs still."""

UNLIFT = Script("unlift", (
    Move("lower", "rim", 0.001, speed=0.25, fine=True, touches_box=True, place=True),
    Grip("release"),
    Move("above_rim", "rim", RIM_DZ, speed=0.5, gripper="open", touches_box=True),
    Move("home", "home", speed=0.85, fine=True),
), arms="both")
"""Put the lifted box back down, let go of it, and bring both arms home."""

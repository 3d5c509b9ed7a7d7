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
        holding_box: the arms hold the box (no arm-vs-box collision avoidance).
        joint: move in joint space (MoveJ; transfers) instead of a straight TCP line (MoveL;
            approach, descent, lift).
    """

    name: str
    anchor: Anchor
    dz: float = 0.0
    speed: float = 0.9
    fine: bool = False
    gripper: Literal["preshape", "open"] | None = None
    holding_box: bool = False
    joint: bool = False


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
LIFT_DZ = 0.15  # straight up after a grasp: the held item clears the tallest box
RIM_DZ = 0.06  # above the box rim before going down onto it
BOX_LIFT_DZ = 0.07  # how far the box is lifted

READY = Script("ready", (
    Move("above_item", "item", APPROACH_DZ, speed=0.9, gripper="preshape", joint=True),
    Move("grasp", "item", 0.0, speed=0.25, fine=True),
    Grip("close"),
    Move("lift", "item", LIFT_DZ, speed=0.4),
    Move("hover", "hover", 0.0, speed=0.9, fine=True),
))
"""From home: pick the item from its bin and carry it to hover over the box position."""

PLACE = Script("place", (
    Move("release_point", "box", 0.0, speed=0.5, fine=True),
    Grip("release"),
    Move("retract", "box", LIFT_DZ, speed=0.5, gripper="open"),
    Move("home", "home", speed=0.9, fine=True),
))
"""From hover: put the item into the box, let go, and go home."""

REROUTE = Script("reroute", (
    Move("hover", "hover", 0.0, speed=0.9, fine=True),
))
"""Carry the held item from hover over one position to hover over the other."""

RETURN = Script("return", (
    Move("above_slot", "slot", APPROACH_DZ, speed=0.9, joint=True),
    Move("slot", "slot", 0.0, speed=0.4, fine=True),
    Grip("release"),
    Move("retract", "slot", APPROACH_DZ, speed=0.5, gripper="open"),
    Move("home", "home", speed=0.9, fine=True),
))
"""From hover: put the item back where it came from in its bin, let go, and go home."""

LIFT = Script("lift", (
    Move("above_rim", "rim", RIM_DZ, speed=0.9, gripper="preshape", joint=True),
    Move("rim", "rim", 0.0, speed=0.25, fine=True),
    Grip("close"),
    Move("raise", "rim", BOX_LIFT_DZ, speed=0.25, fine=True, holding_box=True),
    Wait("lifted"),
), arms="both")
"""Both arms pinch the box's side walls at the rim and lift it; ends when it hangs still."""

UNLIFT = Script("unlift", (
    Move("lower", "rim", 0.001, speed=0.25, fine=True, holding_box=True),
    Grip("release"),
    Move("above_rim", "rim", RIM_DZ, speed=0.5, gripper="open"),
    Move("home", "home", speed=0.9, fine=True),
), arms="both")
"""Put the lifted box back down, let go of it, and bring both arms home."""

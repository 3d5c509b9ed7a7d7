"""Where everything in the packaging cell stands: the one place that holds object coordinates.

World frame: metres, z up, +x points away from YuMi toward the person, +y to YuMi's left.
YuMi's ``yumi_body`` frame sits 0.1 m above the table top at (0, 0) in x, y (its feet on the
table). Everyone (the scene builder, the robot skills, the motion generator) reads this module;
nobody copies a coordinate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class BoxType:
    """A cardboard box type: outer size (x, y, z) in m, wall thickness, mass, colour."""

    name: str
    size: Vec3
    wall: float
    mass: float
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class ItemType:
    """A graspable item kind, stored in its own bin: half sizes of a box geom, mass, colour."""

    name: str
    half_size: Vec3
    mass: float
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Layout:
    """Positions and sizes of the packaging cell (see the module docstring for the frame)."""

    table_height: float = 0.75
    table_center: tuple[float, float] = (0.2, 0.0)
    table_half_size: tuple[float, float] = (0.55, 0.75)
    table_thickness: float = 0.04
    yumi_body_height: float = 0.10  # yumi_body origin above the table top (URDF world_joint)

    # Bins on the table, bin k (k = 1, 2) holds items for box type k. Bin 1 is on YuMi's right.
    # The bins are long along y so that three items stand in a row with room between them and
    # beside the end ones for a gripper (item2 is 50 mm long; the grippers close along x);
    # centred at |y| = 0.36 so that a gripper pinching the rim of box 2 (up to 1 cm off its
    # position) clears the bin wall, yet the far items stay in reach (IK-checked, hrc_sim.robot).
    bin_centers: tuple[tuple[float, float], tuple[float, float]] = ((0.33, -0.36), (0.33, 0.36))
    bin_half_size: Vec3 = (0.07, 0.11, 0.04)
    bin_wall: float = 0.006
    items_per_bin: int = 3

    # Box positions on the table, in front of the robot. Each arm serves its own bin and both
    # positions; the mink IK reaches into a box at the far position only up to x = 0.44 at
    # |y| = 0.12 (arm stretched), so the positions sit at x = 0.40 (margin for the jitter).
    box_positions: dict[str, tuple[float, float]] = field(
        default_factory=lambda: {"L": (0.40, 0.11), "R": (0.40, -0.11)}
    )
    scanner_offset: Vec3 = (0.16, 0.0, 0.03)  # scanner site relative to a box position

    # Away from the table, where the person fetches things (1.5 to 3 m from the table centre).
    box_storage: tuple[tuple[float, float], tuple[float, float]] = ((2.3, 1.15), (2.3, 1.65))
    storage_height: float = 0.45
    bubble_stack: tuple[float, float] = (1.9, -1.3)
    tape_roll: tuple[float, float] = (2.0, -0.75)
    side_table_height: float = 0.75

    # Where the person stands to put a box down, and where the humanoid is attached.
    human_work_spot: tuple[float, float] = (1.05, 0.0)
    human_start: tuple[float, float] = (1.6, 0.3)

    box_types: tuple[BoxType, BoxType] = (
        BoxType("box1", (0.20, 0.16, 0.12), 0.005, 0.25, (0.72, 0.55, 0.35, 1.0)),
        BoxType("box2", (0.16, 0.20, 0.10), 0.005, 0.20, (0.35, 0.50, 0.72, 1.0)),
    )
    item_types: tuple[ItemType, ItemType] = (
        ItemType("item1", (0.015, 0.015, 0.02), 0.08, (0.85, 0.2, 0.2, 1.0)),
        ItemType("item2", (0.012, 0.025, 0.015), 0.06, (0.2, 0.7, 0.3, 1.0)),
    )

    @property
    def table_top(self) -> float:
        """Height of the table's top surface."""
        return self.table_height

    def box_position(self, p: str) -> Vec3:
        """World position of the centre of box position ``p`` ("L" or "R") on the table top."""
        if p not in self.box_positions:
            raise ValueError(f"unknown box position {p!r}; expected L or R")
        x, y = self.box_positions[p]
        return (x, y, self.table_top)

    def bin_center(self, k: int) -> Vec3:
        """World position of the floor centre of bin ``k`` (1 or 2)."""
        if k not in (1, 2):
            raise ValueError(f"unknown bin {k!r}; expected 1 or 2")
        x, y = self.bin_centers[k - 1]
        return (x, y, self.table_top)

    def storage_position(self, box_type: int) -> Vec3:
        """World position where box type 1 or 2 stands before the person picks it."""
        if box_type not in (1, 2):
            raise ValueError(f"unknown box type {box_type!r}; expected 1 or 2")
        x, y = self.box_storage[box_type - 1]
        return (x, y, self.storage_height)

    def bubble_position(self) -> Vec3:
        """World position of the top of the air-bubble sheet stack's table."""
        return (*self.bubble_stack, self.side_table_height)

    def tape_position(self) -> Vec3:
        """World position of the tape roll's table top."""
        return (*self.tape_roll, self.side_table_height)


DEFAULT_LAYOUT = Layout()

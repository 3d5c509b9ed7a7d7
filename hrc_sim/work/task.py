"""The packaging task: phases, the robot's action set, ground truth, and which reward row applies.

Our reading of the paper (§1.1, §4.1, Table 1): docs/design.md §3. A session is a sequence of
phases (box, bubble, wrap), each one RL episode. Actions are ``wait`` (index 0), "item k to
position p" (k in 1, 2; p in L, R; outside the box phase "item k into the box") and "lift the
box". ``t_b = t_event - t_decision`` is how early the robot acted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

PhaseKind = Literal["box", "bubble", "wrap"]
PHASES: tuple[PhaseKind, ...] = ("box", "bubble", "wrap")
POSITIONS: tuple[str, str] = ("L", "R")
ITEMS: tuple[int, int] = (1, 2)


FOLLOWS: dict[str, tuple[PhaseKind, ...]] = {
    "box": ("bubble", "wrap"), "bubble": ("bubble", "wrap"), "wrap": ("box",)}
"""The phase order: a session starts with a box; a box or a sheet is followed by another sheet
or the wrap-up; a wrap by the next box (or the session's end)."""


def phase_order_problem(kinds: Sequence[str], nexts: Sequence[str] | None = None
                        ) -> tuple[int, str] | None:
    """The first phase that breaks :data:`FOLLOWS`, as (index, problem), or None.

    ``nexts`` (each phase's ``truth.next``, optional) must name the kind of the phase after a
    box or bubble phase (``"wrap"`` after the last one, and for every wrap phase), as the
    generator writes it.
    """
    for i, kind in enumerate(kinds):
        if kind not in FOLLOWS:
            return i, f"unknown phase kind {kind!r}"
        if i == 0 and kind != "box":
            return i, f"the first phase is {kind!r}; a session starts with a box"
        if i > 0 and kind not in FOLLOWS[kinds[i - 1]]:
            return i, (f"{kind} after {kinds[i - 1]}; the task model allows only "
                       f"{' or '.join(FOLLOWS[kinds[i - 1]])} there")
    for i, (kind, nxt) in enumerate(zip(kinds, nexts or (), strict=False)):
        after = kinds[i + 1] if kind != "wrap" and i + 1 < len(kinds) else "wrap"
        if nxt != after:
            return i, f"truth.next is {nxt!r} but the phase after it makes it {after!r}"
    return None


@dataclass(frozen=True)
class Action:
    """One robot choice: ``wait``, ``item`` (an item type to a box position) or ``lift``."""

    kind: Literal["wait", "item", "lift"]
    item: int | None = None
    position: str | None = None

    @property
    def name(self) -> str:
        """Short stable name, e.g. ``wait``, ``item1_L``, ``lift``."""
        if self.kind == "item":
            return f"item{self.item}_{self.position}"
        return self.kind


ACTIONS: tuple[Action, ...] = (
    Action("wait"),
    *(Action("item", k, p) for k in ITEMS for p in POSITIONS),
    Action("lift"),
)
ACTION_NAMES: tuple[str, ...] = tuple(a.name for a in ACTIONS)
WAIT = 0
N_ACTIONS = len(ACTIONS)

DECISION_FRAMES = 25
"""The decision grid: the robot decides every this many suit frames (0.25 s at 100 fps) from a
phase's start, and each decision sees the last this many frames (paper §4.1). The env's episodes,
the closed-loop tree and the VAE's window all use this one value."""


def decision_frames(start_s: float, event_s: float, fps: float, n_frames: int | None = None,
                    every: int = DECISION_FRAMES) -> np.ndarray:
    """Suit frames of a phase's decisions: every ``every`` frames from its start (the first one
    a full window in), each strictly before the event (and within a clip of ``n_frames``)."""
    first = max(int(round(start_s * fps)), 0) + every
    last = int(np.ceil(event_s * fps))
    if n_frames is not None:
        last = min(last, n_frames + 1)
    frames = np.arange(first, last, every)
    return frames[frames / fps < event_s]


@dataclass(frozen=True)
class Truth:
    """What the person is really doing in a phase: the box type, its position, what comes next."""

    box_type: int
    position: str
    next: Literal["bubble", "wrap"]

    def __post_init__(self) -> None:
        if self.box_type not in ITEMS:
            raise ValueError(f"truth.box_type must be 1 or 2, got {self.box_type!r}")
        if self.position not in POSITIONS:
            raise ValueError(f"truth.position must be 'L' or 'R', got {self.position!r}")
        if self.next not in ("bubble", "wrap"):
            raise ValueError(f"truth.next must be 'bubble' or 'wrap', got {self.next!r}")


@dataclass(frozen=True)
class RowKey:
    """Identifies one row of the reward table (paper Table 1): phase and robot outcome."""

    phase: PhaseKind
    robot: str


# The eight rows of the paper's Table 1, in its order: (phase, human activity, robot outcome).
TABLE_ROWS: tuple[tuple[PhaseKind, str, str], ...] = (
    ("box", "picks up, carries and places a box", "right item, right position"),
    ("box", "picks up, carries and places a box", "right item, wrong position"),
    ("box", "picks up, carries and places a box", "wrong item"),
    ("bubble", "picks up and places air-bubble sheets", "right item"),
    ("bubble", "picks up and places air-bubble sheets", "wrong item"),
    ("bubble", "picks up and places air-bubble sheets", "lift the box"),
    ("wrap", "wraps up", "lift the box"),
    ("wrap", "wraps up", "pick up an item"),
)


def correct_action(phase: PhaseKind, truth: Truth) -> int:
    """Index of the right proactive action in ``phase`` (never ``wait``)."""
    if phase == "wrap":
        return ACTION_NAMES.index("lift")
    return ACTION_NAMES.index(f"item{truth.box_type}_{truth.position}")


def outcome(phase: PhaseKind, truth: Truth, action: int) -> RowKey | None:
    """The reward-table row that taking ``action`` in ``phase`` falls into; None for ``wait``."""
    if phase not in PHASES:
        raise ValueError(f"unknown phase {phase!r}; expected one of {PHASES}")
    if not 0 <= action < N_ACTIONS:
        raise ValueError(f"action index {action} out of range 0..{N_ACTIONS - 1}")
    a = ACTIONS[action]
    if a.kind == "wait":
        return None
    if phase == "box":
        if a.kind == "item" and a.item == truth.box_type:
            right_pos = a.position == truth.position
            return RowKey("box", "right item, right position" if right_pos else
                          "right item, wrong position")
        return RowKey("box", "wrong item")
    if phase == "bubble":
        if a.kind == "lift":
            return RowKey("bubble", "lift the box")
        return RowKey("bubble", "right item" if a.item == truth.box_type else "wrong item")
    if a.kind == "lift":
        return RowKey("wrap", "lift the box")
    return RowKey("wrap", "pick up an item")

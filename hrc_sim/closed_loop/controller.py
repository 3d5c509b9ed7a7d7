"""The behaviour tree deciding for the robot in the closed loop: :class:`TreeController` (paper
Fig. 2B), a :class:`~hrc_sim.closed_loop.world.Controller` whose value node asks a policy at every
decision."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from py_trees.common import Status

from hrc_sim.closed_loop.world import ClosedLoopWorld, Controller
from hrc_sim.work.behavior import PackagingTree
from hrc_sim.work.task import DECISION_FRAMES


class TreeSkills:
    """The behaviour tree's :class:`~hrc_sim.work.behavior.SkillExecutor` in the closed loop."""

    def __init__(self, world: ClosedLoopWorld) -> None:
        self.world = world

    def start(self, skill: str) -> None:
        self.world.act(skill)

    def status(self) -> Status:
        return Status.RUNNING if self.world.acting else Status.SUCCESS


class TreeController(Controller):
    """The behaviour tree (paper Fig. 2B) decides: its value node asks ``policy`` each decision.

    Args:
        policy: ``policy(observation) -> action index``; the observation is
            ``{"frames": (N, J, 3) float32 suit frames, "bt": tree state}`` like the env's.
        frames: the session's suit frames (T, J, 3) (default: the clip's forward kinematics).

    The tree is ticked at every decision (every ``N`` suit frames from the phase's start), when
    the phase's event comes and when a robot program ends. For a bubble or wrap phase the
    tree's box stage is marked done (the barcode read the box before).
    """

    def __init__(self, policy: Callable[[Any], int], frames: np.ndarray | None = None) -> None:
        self.policy = policy
        self.frames = frames
        self.tree: PackagingTree | None = None

    def attach(self, world: ClosedLoopWorld) -> None:
        if self.frames is None:
            self.frames = np.asarray(world.player.clip.positions(), dtype=np.float32)
        self.tree = PackagingTree(TreeSkills(world), self.policy)
        self.phase = world.phases[world.phase_index]
        self.fps = world.player.fps
        box = world.known_box(world.phase_index)
        board = self.tree.board
        if box is not None:
            board.barcode_read = True
            board.box_type, board.position = box
            self.subtree = self.tree.after_phase
        else:
            self.subtree = self.tree.box_phase
        first = int(round(float(self.phase["start_s"]) * self.fps)) + DECISION_FRAMES
        now = int(math.ceil(world.time * self.fps - 1e-6))
        # the next decision on the env's grid (every N frames from the phase's start)
        self.next_frame = first + DECISION_FRAMES * max(0, -(-(now - first) // DECISION_FRAMES))
        self.seen_event = False
        self.was_acting = False
        self._observe(world)
        if world.time * self.fps >= self.next_frame - 1e-6:
            self._tick(world)

    def _observe(self, world: ClosedLoopWorld) -> None:
        end = int(np.clip(round(world.time * self.fps), 1, len(self.frames)))
        window = self.frames[max(0, end - DECISION_FRAMES):end]
        if len(window) < DECISION_FRAMES:
            window = np.concatenate([np.repeat(window[:1], DECISION_FRAMES - len(window), 0),
                                     window])
        self.tree.board.observation = {"frames": window, "bt": self.tree.state()}

    def _tick(self, world: ClosedLoopWorld) -> None:
        self.subtree.tick_once()
        self.next_frame += DECISION_FRAMES

    def tick(self, world: ClosedLoopWorld) -> None:
        board = self.tree.board
        event = world.event
        fire = False
        if event is not None and not self.seen_event:
            self.seen_event = True
            setattr(board, event.kind, True)
            if event.kind == "barcode_read":
                board.box_type, board.position = event.box_type, event.position
            fire = True
        if self.was_acting and not world.acting:
            fire = True
        self.was_acting = world.acting
        if world.time * self.fps >= self.next_frame - 1e-6 and not self.seen_event:
            fire = True
        if fire and self.subtree.status != Status.SUCCESS:
            self._observe(world)
            self._tick(world)
            self.was_acting = world.acting

    def node_status(self) -> str | None:
        node = self.subtree.children[0] if self.tree is not None else None
        return None if node is None else node.status.name

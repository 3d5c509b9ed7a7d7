"""The robot's behaviour trees (paper Fig. 2), built with py_trees.

The minimal plan (Fig. 2A) and the proactive plan (Fig. 2B) share one shape; the proactive one
puts a value-function node first in each phase's fallback. The driver writes the world's events
and the latest ``observation`` into the blackboard before each tick; skills run through a
:class:`SkillExecutor` (docs/design.md §12).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import py_trees
from py_trees.common import Status

from hrc_sim.work.task import ACTION_NAMES, WAIT

STAGES = ("box", "after_box")
NODE_STATUSES = (Status.INVALID, Status.FAILURE, Status.RUNNING, Status.SUCCESS)
BT_DIM = len(STAGES) + 2 + 2 + len(NODE_STATUSES)


def bt_state(stage: str, box_type: int | None, position: str | None,
             node_status: Status) -> np.ndarray:
    """The tree's state as the observation vector (float32, length ``BT_DIM``).

    Layout: stage one-hot (waiting for a box / a box stands on the table), the barcode's box
    type one-hot and position one-hot (zeros until read), the value node's status one-hot.
    """
    v = np.zeros(BT_DIM, dtype=np.float32)
    v[STAGES.index(stage)] = 1.0
    if box_type is not None:
        v[2 + box_type - 1] = 1.0
    if position is not None:
        v[4 + ("L", "R").index(position)] = 1.0
    v[6 + NODE_STATUSES.index(node_status)] = 1.0
    return v


class SkillExecutor(Protocol):
    """Runs robot skills for the tree: a timer in fast mode, the physics robot in physics mode."""

    def start(self, skill: str) -> None:
        """Begin ``skill`` (an action name such as ``item1_L`` or ``lift``, or ``reactive``)."""
        ...

    def status(self) -> Status:
        """RUNNING while the last started skill runs, then SUCCESS or FAILURE."""
        ...


Policy = Callable[[Any], int]


class Blackboard:
    """The world as the tree sees it (plain attributes: cheap to set every control step)."""

    def __init__(self) -> None:
        self.barcode_read = False
        self.sheet_placed = False
        self.tape_picked = False
        self.box_type: int | None = None
        self.position: str | None = None
        self.observation: Any = None
        self.last_action: int = WAIT


class EventCondition(py_trees.behaviour.Behaviour):
    """SUCCESS once the blackboard flag ``key`` is set, FAILURE before."""

    def __init__(self, name: str, board: Blackboard, key: str) -> None:
        super().__init__(name)
        self.board, self.key = board, key

    def update(self) -> Status:
        return Status.SUCCESS if getattr(self.board, self.key) else Status.FAILURE


class RobotSkill(py_trees.behaviour.Behaviour):
    """Runs one reactive skill through the executor; RUNNING until it ends."""

    def __init__(self, name: str, executor: SkillExecutor, skill: Callable[[], str]) -> None:
        super().__init__(name)
        self.executor, self.skill = executor, skill

    def initialise(self) -> None:
        self.executor.start(self.skill())

    def update(self) -> Status:
        return self.executor.status()


class ValueFunctionNode(py_trees.behaviour.Behaviour):
    """The paper's Q-function node: FAILURE while ``wait`` is best, RUNNING, then SUCCESS.

    Once the phase's event has happened (``closed_by`` flags) the reactive plan has the robot,
    and the node fails without asking the policy.
    """

    def __init__(self, name: str, board: Blackboard, executor: SkillExecutor,
                 policy: Policy, closed_by: tuple[str, ...]) -> None:
        super().__init__(name)
        self.board, self.executor, self.policy = board, executor, policy
        self.closed_by = closed_by
        self.acting = False

    def update(self) -> Status:
        if not self.acting:
            if any(getattr(self.board, key) for key in self.closed_by):
                return Status.FAILURE
            action = int(self.policy(self.board.observation))
            self.board.last_action = action
            if action == WAIT:
                return Status.FAILURE
            self.executor.start(ACTION_NAMES[action])
            self.acting = True
        status = self.executor.status()
        if status != Status.RUNNING:
            self.acting = False
        return status


def _reactive_box_skill(board: Blackboard) -> Callable[[], str]:
    return lambda: f"item{board.box_type}_{board.position}"


def build_tree(board: Blackboard, executor: SkillExecutor,
               policy: Policy | None = None) -> py_trees.behaviour.Behaviour:
    """The packaging tree: the minimal plan, plus value-function nodes when ``policy`` is given."""

    def waiting(name: str) -> py_trees.behaviour.Behaviour:
        return py_trees.behaviours.Running(name=name)

    def phase(name: str, branches: list[py_trees.behaviour.Behaviour], wait_name: str,
              closed_by: tuple[str, ...]) -> py_trees.composites.Selector:
        children = list(branches) + [waiting(wait_name)]
        if policy is not None:
            children.insert(0, ValueFunctionNode(f"value function ({name})", board, executor,
                                                 policy, closed_by))
        return py_trees.composites.Selector(name, memory=False, children=children)

    box = phase("box phase", [py_trees.composites.Sequence("reactive pick & place", memory=True,
                children=[EventCondition("barcode read?", board, "barcode_read"),
                          RobotSkill("pick item k, place at p", executor,
                                     _reactive_box_skill(board))])],
                "wait for the barcode", ("barcode_read",))
    more = py_trees.composites.Sequence("more items", memory=True, children=[
        EventCondition("sheet placed?", board, "sheet_placed"),
        RobotSkill("pick another item k", executor, _reactive_box_skill(board))])
    wrap = py_trees.composites.Sequence("wrap up", memory=True, children=[
        EventCondition("tape picked up?", board, "tape_picked"),
        RobotSkill("lift the box", executor, lambda: "lift")])
    after = phase("next request", [more, wrap], "wait for sheet or tape",
                  ("sheet_placed", "tape_picked"))
    return py_trees.composites.Sequence("packaging", memory=True, children=[box, after])


class PackagingTree:
    """A ticked tree with its blackboard: the driver's handle on the robot's decision logic."""

    def __init__(self, executor: SkillExecutor, policy: Policy | None = None) -> None:
        self.board = Blackboard()
        self.root = build_tree(self.board, executor, policy)
        self.box_phase, self.after_phase = self.root.children

    @property
    def stage(self) -> str:
        """``box`` until the box phase's subtree has succeeded, then ``after_box``."""
        return "after_box" if self.box_phase.status == Status.SUCCESS else "box"

    def value_node(self) -> ValueFunctionNode | None:
        """The value-function node of the active phase (None in the minimal plan)."""
        active = self.box_phase if self.stage == "box" else self.after_phase
        first = active.children[0]
        return first if isinstance(first, ValueFunctionNode) else None

    def tick(self) -> Status:
        """Tick the whole tree once and return the root's status."""
        self.root.tick_once()
        return self.root.status

    def state(self) -> np.ndarray:
        """The observation vector of :func:`bt_state` for the tree as it stands."""
        node = self.value_node()
        status = node.status if node is not None else Status.INVALID
        return bt_state(self.stage, self.board.box_type, self.board.position, status)


class _NullExecutor:
    def start(self, skill: str) -> None:  # pragma: no cover - display only
        pass

    def status(self) -> Status:  # pragma: no cover - display only
        return Status.RUNNING


def describe_trees() -> str:
    """Both trees as ASCII art (``python -m hrc_sim.task --show``)."""
    minimal = PackagingTree(_NullExecutor()).root
    proactive = PackagingTree(_NullExecutor(), policy=lambda obs: WAIT).root
    return ("Minimal plan (paper Fig. 2A):\n" + py_trees.display.ascii_tree(minimal)
            + "\nWith the value-function node (paper Fig. 2B):\n"
            + py_trees.display.ascii_tree(proactive))

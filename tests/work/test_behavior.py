"""hrc_sim.work.behavior: the behaviour tree's state encoding, its value node and its plan."""

from __future__ import annotations

from py_trees.common import Status

from hrc_sim.work.behavior import BT_DIM, PackagingTree, bt_state
from hrc_sim.work.task import ACTION_NAMES, N_ACTIONS, WAIT


def test_bt_state_encoding():
    v = bt_state("after_box", 2, "L", Status.FAILURE)
    assert v.shape == (BT_DIM,) and v.sum() == 4
    assert v[1] == 1 and v[3] == 1 and v[4] == 1 and v[7] == 1


class TimerExecutor:
    """Skills that take a fixed number of ticks."""

    def __init__(self, ticks: int = 2) -> None:
        self.ticks, self.left, self.started = ticks, 0, []

    def start(self, skill: str) -> None:
        self.started.append(skill)
        self.left = self.ticks

    def status(self) -> Status:
        self.left -= 1
        return Status.RUNNING if self.left > 0 else Status.SUCCESS


def test_value_node_status_sequence_on_a_scripted_episode():
    """wait, wait, act (RUNNING), completes (SUCCESS); then the tree moves to the next stage."""
    decisions = iter([WAIT, WAIT, ACTION_NAMES.index("item2_R")])
    ex = TimerExecutor(ticks=2)
    tree = PackagingTree(ex, policy=lambda obs: next(decisions, WAIT))
    node = tree.value_node()
    seen = []
    for _ in range(4):
        tree.tick()
        seen.append(node.status)
    assert seen == [Status.FAILURE, Status.FAILURE, Status.RUNNING, Status.SUCCESS]
    assert ex.started == ["item2_R"]
    assert tree.stage == "after_box"
    assert tree.state()[1] == 1.0


def test_minimal_plan_waits_for_events():
    ex = TimerExecutor(ticks=1)
    tree = PackagingTree(ex)
    assert tree.value_node() is None
    for _ in range(3):
        assert tree.tick() == Status.RUNNING
    assert ex.started == []
    tree.board.barcode_read, tree.board.box_type, tree.board.position = True, 1, "L"
    tree.tick()
    assert ex.started == ["item1_L"] and tree.stage == "after_box"
    tree.board.tape_picked = True
    assert tree.tick() == Status.SUCCESS
    assert ex.started == ["item1_L", "lift"]


def test_value_node_yields_to_the_reactive_plan_after_the_event():
    ex = TimerExecutor(ticks=3)
    calls = []
    tree = PackagingTree(ex, policy=lambda obs: calls.append(obs) or WAIT)
    tree.tick()
    tree.board.barcode_read, tree.board.box_type, tree.board.position = True, 2, "R"
    tree.tick()
    tree.tick()
    assert len(calls) == 1 and ex.started == ["item2_R"]
    assert N_ACTIONS == 6

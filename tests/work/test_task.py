"""hrc_sim.work.task: the action set, the correct action and the outcome of each."""

from __future__ import annotations

from hrc_sim.work.task import ACTION_NAMES, WAIT, RowKey, Truth, correct_action, outcome

T = Truth(box_type=2, position="R", next="wrap")


def test_action_set_and_correct_actions():
    assert ACTION_NAMES == ("wait", "item1_L", "item1_R", "item2_L", "item2_R", "lift")
    assert correct_action("box", T) == ACTION_NAMES.index("item2_R")
    assert correct_action("bubble", T) == ACTION_NAMES.index("item2_R")
    assert correct_action("wrap", T) == ACTION_NAMES.index("lift")
    assert outcome("box", T, WAIT) is None
    assert outcome("box", T, ACTION_NAMES.index("item2_L")) == RowKey(
        "box", "right item, wrong position")
    # outside the box phase the position part is ignored
    assert outcome("bubble", T, ACTION_NAMES.index("item2_L")) == RowKey("bubble", "right item")

"""The task model, the two reward models and the behaviour trees."""

from __future__ import annotations

import json
import math

import pytest
from py_trees.common import Status

from hrc_sim.work.behavior import BT_DIM, PackagingTree, bt_state
from hrc_sim.work.task import ACTION_NAMES, N_ACTIONS, WAIT, RowKey, Truth, correct_action, outcome
from hrc_sim.work.timing import (
    SKILL_VARIANTS,
    DurationsError,
    DurationTable,
    FixedTableReward,
    TimingReward,
    make_reward_model,
)

T = Truth(box_type=2, position="R", next="wrap")


def _durations(**over: float) -> dict:
    base = {v: 2.0 for v in SKILL_VARIANTS}
    base.update({"ready_item2_R": 3.0, "reroute_L_to_R": 0.8, "return_item1": 2.6, "lift": 4.1,
                 "unlift": 3.3})
    base.update(over)
    skills = {v: {"mean_s": m, "std_s": 0.1, "min_s": m - 0.2, "max_s": m + 0.2, "trials": 20,
                  "successes": 20, "lower_bound_s": m * 0.6, "max_speed_ratio": 0.9}
              for v, m in base.items()}
    return {"schema": 1, "seed": 0, "trials": 20, "skills": skills}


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


@pytest.mark.parametrize("phase,action,t_b,expected", [
    ("box", "item2_R", 10.0, 4.0), ("box", "item2_R", 1.25, 1.25),
    ("box", "item2_L", 10.0, 3.5), ("box", "item1_R", 10.0, -3.5), ("box", "item1_L", 2.0, -2.0),
    ("bubble", "item2_L", 10.0, 3.5), ("bubble", "item1_R", 10.0, -3.5),
    ("bubble", "lift", 10.0, -4.5), ("bubble", "lift", 0.5, -0.5),
    ("wrap", "lift", 10.0, 4.5), ("wrap", "lift", 3.0, 3.0), ("wrap", "item1_L", 10.0, -3.5),
    ("box", "wait", 10.0, 0.0), ("wrap", "wait", 10.0, 0.0),
])
def test_fixed_model_reproduces_table_1(phase, action, t_b, expected):
    r = FixedTableReward().reward(phase, T, ACTION_NAMES.index(action), t_b)
    assert r == pytest.approx(expected)


def test_fixed_rows_are_table_1_exactly():
    rows = FixedTableReward().rows()
    assert [r.cap_s for r in rows] == [4.0, 3.5, 3.5, 3.5, 3.5, 4.5, 4.5, 3.5]
    assert [r.sign for r in rows] == [1, 1, -1, 1, -1, -1, 1, -1]
    assert [r.phase for r in rows] == ["box"] * 3 + ["bubble"] * 3 + ["wrap"] * 2


def test_timing_model_follows_the_documented_mapping():
    model = TimingReward(DurationTable.from_dict(_durations()))
    a = ACTION_NAMES.index
    assert model.reward("box", T, a("item2_R"), 10.0) == pytest.approx(3.0)        # T_ready(2,R)
    assert model.reward("box", T, a("item2_L"), 10.0) == pytest.approx(3.0 - 0.8)  # - reroute
    assert model.reward("box", T, a("item1_L"), 10.0) == pytest.approx(-2.6)       # T_return(1)
    # finish, then fix: a skill started t_b before the event ends T_first - t_b after it
    assert model.reward("box", T, a("item1_L"), 1.0) == pytest.approx(-(2.6 + 2.0 - 1.0))
    assert model.reward("box", T, a("item2_R"), 1.25) == pytest.approx(1.25)     # min(t_b, cap)
    assert model.reward("box", T, a("item2_L"), 1.5) == pytest.approx(3.0 - 0.8 - (2.0 - 1.5))
    assert model.reward("bubble", T, a("lift"), 1.0) == pytest.approx(-(3.3 + 4.1 - 1.0))
    assert model.reward("wrap", T, a("lift"), 3.0) == pytest.approx(3.0)
    assert model.reward("box", T, a("lift"), 3.0) == 0.0  # no box on the table: cannot start
    assert model.reward("bubble", T, a("lift"), 10.0) == pytest.approx(-3.3)       # T_unlift
    assert model.reward("wrap", T, a("lift"), 10.0) == pytest.approx(4.1)          # T_lift
    assert model.reward("wrap", T, a("item2_L"), 10.0) == pytest.approx(-2.0)      # T_return(2)
    rows = model.rows()
    assert rows[0].cap_s == pytest.approx((2.0 * 3 + 3.0) / 4)
    assert rows[6].cap_s == pytest.approx(4.1)
    assert [r.sign for r in rows] == [r.sign for r in FixedTableReward().rows()]


def test_durations_file_round_trip_and_errors(tmp_path):
    good = tmp_path / "durations.json"
    DurationTable.from_dict(_durations()).save(good)
    doc = json.loads(good.read_text())
    assert [r["cap_s"] for r in doc["rewards"]["fixed"]] == [4.0, 3.5, 3.5, 3.5, 3.5, 4.5, 4.5, 3.5]
    assert DurationTable.load(good).mean("lift") == pytest.approx(4.1)

    def broken(mutate) -> str:
        d = _durations()
        mutate(d)
        p = tmp_path / "bad.json"
        p.write_text(json.dumps(d).replace("NaN", "NaN"))
        with pytest.raises(DurationsError) as e:
            DurationTable.load(p)
        msg = str(e.value)
        assert "\n" not in msg and str(p) in msg
        return msg

    assert "skills.lift: missing" in broken(lambda d: d["skills"].pop("lift"))
    assert "schema" in broken(lambda d: d.update(schema=2))
    assert "skills.unlift.mean_s" in broken(lambda d: d["skills"]["unlift"].update(mean_s=math.nan))
    assert "std_s: missing" in broken(lambda d: d["skills"]["lift"].pop("std_s"))
    p = tmp_path / "trunc.json"
    p.write_text(good.read_text()[:50])
    with pytest.raises(DurationsError, match="not valid JSON"):
        DurationTable.load(p)
    with pytest.raises(DurationsError, match="cannot read"):
        DurationTable.load(tmp_path / "absent.json")
    with pytest.raises(ValueError, match="unknown reward model"):
        make_reward_model("table")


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

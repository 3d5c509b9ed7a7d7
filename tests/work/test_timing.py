"""hrc_sim.work.timing: the two reward models, Table 1 and the durations file."""

from __future__ import annotations

import json
import math

import pytest

from hrc_sim.work.task import ACTION_NAMES, Truth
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

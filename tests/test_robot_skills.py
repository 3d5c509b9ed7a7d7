"""YuMi's skills in real physics: grasps hold by friction, success is read off the state."""

from __future__ import annotations

import json
import time
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from hrc_sim.app import measure as measure_cmd
from hrc_sim.robot import checks
from hrc_sim.robot.episodes import EpisodeSpec, run_episode
from hrc_sim.robot.errors import IKUnreachable
from hrc_sim.robot.executor import time_scale
from hrc_sim.robot.planner import VMAX, TcpTarget, step_times
from hrc_sim.robot.skills import BoxPose, SkillWorld
from hrc_sim.robot.waypoints import LIFT, PLACE, READY, RETURN, UNLIFT
from hrc_sim.work.timing import SKILL_VARIANTS, DurationTable


@pytest.fixture(scope="module")
def world() -> SkillWorld:
    return SkillWorld()


def test_no_weld_or_teleport_constraints(world):
    m = world.model
    # the only equality constraints are the grippers' finger mimics (joint couplings)
    assert m.neq == 2
    assert all(m.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT for i in range(m.neq))


def test_pick_and_place_puts_the_item_inside_the_box(world):
    world.reset(np.random.default_rng(7), box=(2, "L"))
    ctx = world.context(2, "item2_1", "L", box_k=2)
    start_pos = world.data.body("item2_1").xpos.copy()
    ready = world.run(READY, ctx)
    assert ready.success, ready.reason
    # carried over the box position by the fingers alone: both touch it, it left the bin
    assert world.executor.touching("l", np.array([world.model.geom("item2_1_geom").id]))
    assert world.data.body("item2_1").xpos[2] > start_pos[2] + 0.1
    place = world.run(PLACE, ctx, start=world.plan_end(READY, ctx))
    assert place.success, place.reason
    assert checks.item_in_box(world.model, world.data, world.layout, "item2_1", 2)
    assert not checks.item_in_bin(world.model, world.data, world.layout, "item2_1", 2)
    for r in (ready, place):
        assert r.duration_s >= r.lower_bound_s > 0.3
        assert r.max_speed_ratio <= 1.05
        assert r.ik_pos_err_m < 0.005 and r.ik_ori_err_deg < 3.0


def test_a_wrong_item_goes_back_into_its_bin(world):
    world.reset(np.random.default_rng(3), box=(2, "R"))  # box 2 stands there: item 1 is wrong
    ctx = world.context(1, "item1_0", "R", box_k=2)
    assert world.run(READY, ctx).success
    back = world.run(RETURN, ctx, start=world.plan_end(READY, ctx))
    assert back.success, back.reason
    assert checks.item_in_bin(world.model, world.data, world.layout, "item1_0", 1)
    slot = np.array([ctx.slot.x, ctx.slot.y])
    assert np.linalg.norm(world.data.body("item1_0").xpos[:2] - slot) < 0.02


def test_both_arms_lift_the_box_and_put_it_back(world):
    world.reset(np.random.default_rng(5), box=(1, "R"))
    ctx = world.context(1, None, "R", box_k=1)
    lift = world.run(LIFT, ctx)
    assert lift.success, lift.reason
    assert checks.box_height(world.data, world.layout, 1) >= 0.05
    assert checks.box_lifted(world.model, world.data, world.layout, 1)
    unlift = world.run(UNLIFT, ctx, start=world.plan_end(LIFT, ctx))
    assert unlift.success, unlift.reason
    assert checks.box_on_table(world.model, world.data, world.layout, 1)
    assert np.max(np.abs(world.executor.arm_q() - world.home)) < 0.01


def test_an_unreachable_target_raises_a_clear_error_quickly(world):
    t0 = time.perf_counter()
    with pytest.raises(IKUnreachable, match="unreachable.*residual"):
        world.planner.plan(world.home, {"r": TcpTarget((1.2, -0.2, 0.8))}, name="far away")
    assert time.perf_counter() - t0 < 2.0
    # a skill aimed at it fails as a trial, with the IK's reason, and does not move the robot
    world.reset(None, box=(1, "R"))
    ctx = world.context(1, None, "R", box_k=1)
    far = replace(ctx, box_pose=BoxPose(1.3, -0.1))
    result = world.run(LIFT, far)
    assert not result.success and result.reason.startswith("IK:")


def test_same_seed_same_trial(world):
    spec = EpisodeSpec("pick_reroute_return", 2, "R", 4)
    first = run_episode(world, spec, seed=11)
    again = run_episode(world, spec, seed=11)
    assert {v: r.duration_s for v, r in first.items()} == {v: r.duration_s for v, r in
                                                             again.items()}
    assert all(r.success for r in first.values())


def test_reference_respects_the_speed_limits():
    rng = np.random.default_rng(0)
    path = np.cumsum(rng.normal(scale=0.02, size=(60, 14)), axis=0)
    q, qd = time_scale(path, 0.8, 0.15, 0.002)
    assert np.max(np.abs(qd) / VMAX) <= 0.8 + 1e-9
    np.testing.assert_allclose(q[-1], path[-1], atol=1e-9)
    assert len(q) * 0.002 >= step_times(path).sum() / 0.8


def test_measure_cli_writes_a_valid_file(tmp_path, capsys):
    out = tmp_path / "d.json"
    assert measure_cmd.main(["--trials", "1", "--seed", "2", "--out", str(out),
                            "--no-progress"]) == 0
    table = DurationTable.load(out)
    assert table.trials == 1 and table.seed == 2
    for v in SKILL_VARIANTS:
        s = table.skills[v]
        assert s.successes == 1 and s.trials == 1
        assert s.mean_s >= s.lower_bound_s > 0
        assert s.max_speed_ratio <= 1.05
    doc = json.loads(out.read_text())
    assert [r["cap_s"] for r in doc["rewards"]["fixed"]] == [4.0, 3.5, 3.5, 3.5, 3.5, 4.5, 4.5,
                                                             3.5]
    assert len(doc["rewards"]["timing"]) == 8
    text = capsys.readouterr().out
    assert "ready_item1_L" in text and "fixed" in text and "timing" in text


def test_corrupt_durations_file_gives_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": 1, "seed": 0, "trials": 1, "skills": {"lift": {}}')
    assert measure_cmd.main(["--show", str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(bad) in err and "JSON" in err
    bad.write_text(json.dumps({"schema": 1, "seed": 0, "trials": 1, "skills": {}}))
    assert measure_cmd.main(["--show", str(bad)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "skills.ready_item1_L: missing" in err

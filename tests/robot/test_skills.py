"""YuMi's skills in real physics: grasps hold by friction, success is read off the state."""

from __future__ import annotations

import mujoco
import numpy as np

from hrc_sim.robot import checks
from hrc_sim.robot.waypoints import LIFT, PLACE, READY, RETURN, UNLIFT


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

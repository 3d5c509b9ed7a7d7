"""hrc_sim.robot.planner: an unreachable target is a clear error, fast, and a failed trial."""

from __future__ import annotations

import time
from dataclasses import replace

import pytest

from hrc_sim.robot.errors import IKUnreachable
from hrc_sim.robot.planner import TcpTarget
from hrc_sim.robot.skills import BoxPose
from hrc_sim.robot.waypoints import LIFT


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

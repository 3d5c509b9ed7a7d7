"""Fixtures of the robot's tests: one skill world per module."""

from __future__ import annotations

import pytest

from hrc_sim.robot.skills import SkillWorld


@pytest.fixture(scope="module")
def world() -> SkillWorld:
    return SkillWorld()

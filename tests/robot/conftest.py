"""Fixtures of the robot's tests: one skill world per module, the shipped sweeps."""

from __future__ import annotations

import pytest

from hrc_sim.robot.skills import SkillWorld
from hrc_sim.robot.sweep import SweptSkill, load_sweeps


@pytest.fixture(scope="module")
def world() -> SkillWorld:
    return SkillWorld()


@pytest.fixture(scope="module")
def sweeps() -> dict[str, SweptSkill]:
    return load_sweeps()

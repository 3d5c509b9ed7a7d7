"""YuMi's robot skills: planned with mink IK, executed in MuJoCo physics, judged on the state.

The right arm serves bin 1, the left arm bin 2, both arms lift the box. One job per module:
``waypoints`` (the skills as data), ``planner`` (joint paths), ``executor`` (tracking in
physics), ``checks`` (success), ``skills`` (:class:`SkillWorld`), ``episodes`` (measurement
chains), ``measure``; the safety layer ``pfl``, ``guard`` and ``safety``. Which arm does what,
skill by skill: docs/design.md §17.
"""

from hrc_sim.robot.errors import IKUnreachable, RobotError
from hrc_sim.robot.skills import ARM_FOR_ITEM, Context, SkillResult, SkillWorld

__all__ = ["ARM_FOR_ITEM", "Context", "IKUnreachable", "RobotError", "SkillResult", "SkillWorld"]

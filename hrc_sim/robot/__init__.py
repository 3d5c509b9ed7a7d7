"""YuMi's robot skills: planned with mink IK, executed in MuJoCo physics, judged on the state.

Which arm does what:

| skill           | arm(s)      | what happens                                               |
|-----------------|-------------|------------------------------------------------------------|
| ready (k, p)    | bin k's arm | from home: over item k, down, grip, up, carry to hover p   |
| place (k, p)    | bin k's arm | from hover p: down into the box, release, up, home         |
| reroute (p, p') | bin k's arm | from hover p to hover p' (the item stays in the grip)      |
| return (k)      | bin k's arm | from hover: over the item's slot, down, release, up, home  |
| lift            | both        | each pinches the box's side wall on its side, lifts 7 cm   |
| unlift          | both        | put the box down, release, up, home                        |

The right arm (on -y) serves bin 1, the left arm bin 2, each reaching both box positions. The
gripper always points down; item grasps close across the item's narrow axis.

Modules, one job each:

- :mod:`~hrc_sim.robot.waypoints`: the skills as data (scripts of moves and gripper actions);
- :mod:`~hrc_sim.robot.planner`: mink differential IK on a static copy of the cell (joint
  paths, their time-optimal lower bound, :class:`IKUnreachable`);
- :mod:`~hrc_sim.robot.executor`: time-scaling and tracking of the paths with the position
  actuators under ``mj_step``, the smart-gripper behaviour, end-of-phase conditions;
- :mod:`~hrc_sim.robot.checks`: success predicates on the physical state;
- :mod:`~hrc_sim.robot.skills`: :class:`SkillWorld`, which turns a context (item, box pose) into
  goals, plans (cached per nominal context), runs and judges a skill;
- :mod:`~hrc_sim.robot.episodes`: the chains of skills that measure every variant.
"""

from hrc_sim.robot.errors import IKUnreachable, RobotError
from hrc_sim.robot.skills import ARM_FOR_ITEM, Context, SkillResult, SkillWorld

__all__ = ["ARM_FOR_ITEM", "Context", "IKUnreachable", "RobotError", "SkillResult", "SkillWorld"]

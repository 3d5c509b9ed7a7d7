"""The closed-loop cell: the person's recorded motion and YuMi's skills in one MuJoCo ``MjData``.

:class:`ClosedLoopWorld` plays one phase of a session, the robot acting by a decision schedule or
by the behaviour tree (:class:`TreeController`), one control step at a time
(``world.begin(...)``, ``world.step()`` until ``world.done``, ``world.result()``), and logs what
each agent does and when (:class:`PhaseRun`), so that time saved, safety and fluency are measured
from the physics. What the robot's programs do and how they are stepped: docs/design.md §4.
"""

from hrc_sim.closed_loop.controller import TreeController
from hrc_sim.closed_loop.fluency import decision_times, fluency
from hrc_sim.closed_loop.records import (
    EVENT_TIMEOUT_S,
    PHASE_EVENTS,
    PROGRAM_TIMEOUT_S,
    REACTIVE,
    Activity,
    ClosedLoopError,
    PhaseRun,
    Tick,
)
from hrc_sim.closed_loop.world import ClosedLoopWorld, Controller, shared_skills

__all__ = ["EVENT_TIMEOUT_S", "PHASE_EVENTS", "PROGRAM_TIMEOUT_S", "REACTIVE", "Activity",
           "ClosedLoopError", "ClosedLoopWorld", "Controller", "PhaseRun", "Tick",
           "TreeController", "decision_times", "fluency", "shared_skills"]

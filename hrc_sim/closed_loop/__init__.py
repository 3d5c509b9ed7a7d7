"""The closed-loop cell: the person's recorded motion and YuMi's skills in one MuJoCo scene.

One job: play one phase of a session with the humanoid
(:class:`~hrc_sim.human.playback.ScenePlayer`)
and the robot executing its skills (:class:`~hrc_sim.robot.SkillWorld`'s planner and scripts)
in the *same* ``MjData``, drive the robot by a decision schedule or by the behaviour tree, and
log what each agent does and when, so that the time saved against the reactive plan and the
fluency metrics are measured from the physics.

What the robot does (docs/design.md, "The physics referee"; the programs below)
    An action is a robot *program* started at the decision time ``t_d`` (proactive) or at the
    phase's event (reactive: the right action for what the event says):

    ============  =========================================================================
    item k (p)    ``ready(k, p)`` (pick, carry to hover over p; in bubble/wrap p is the box's
                  known position); hold there until the phase's event; then: right item and
                  position -> ``place``; right item, wrong position -> ``reroute`` + ``place``;
                  wrong item -> ``return`` + ``ready``/``place`` of the right item (or
                  ``return`` + ``lift`` when the person takes the tape)
    lift          ``lift``; hold the box up until the event; tape picked -> done; a sheet
                  placed -> ``unlift`` + ``ready``/``place`` of the box's item. In the box phase
                  no box stands on the table: the lift's precondition fails, the robot stays
                  home and the reactive plan runs at the event (no time gained or lost)
    ============  =========================================================================

    **Finish, then fix.** A skill, once started, runs to its end even if the event arrives
    meanwhile; the fix starts from where the skill ends. That is what the behaviour tree does
    (the value-function node stays RUNNING until its action completes, and a running node is
    not preempted by the lower-priority reactive branch) and what a skill-based industrial
    program does (each skill is one atomic robot routine with its own grasp checks; aborting
    mid-grasp leaves an item half-held). :class:`hrc_sim.work.timing.TimingReward` models exactly
    this, including the extra cost of a wrong action started shortly before the event.

    The phase is *complete* when the robot's program ends (the item placed and the arm home,
    the box lifted and the person holding the tape): the reactive run's completion minus the
    proactive run's is the time saved.

Simplifications: every phase starts from a fresh cell (items in their bins, the robot at home,
the box where the person's recording has it); the box's hand-off after wrapping is not played
(the robot holds the box). The person's motion never waits for the robot (it is a recording).

Stepping and threads
    The skills are blocking calls (:meth:`SkillWorld.run`). To step the world one control step
    at a time (a renderer, a behaviour tree ticked between steps), a robot program runs in a
    worker thread that hands control back at every control-step boundary: exactly one thread
    touches MuJoCo at any time, so the results are deterministic. Physics substeps write the
    humanoid and the carried objects, step ``mj_step`` and read the scanner, whichever thread
    runs them.

API (for :mod:`hrc_sim.app.render` and :mod:`envs.physics`)::

    world = ClosedLoopWorld("session_0006.bvh")          # one per session; reusable
    world.begin(phase_index=0, start_s=t_d, action="item1_L")   # or action="reactive"
    while not world.done:
        tick = world.step()      # one control step; tick: phase, time, action, skill, ...
    world.result()               # PhaseRun: completion_s, activities, events, ...

    world.begin(0, start_s, controller=TreeController(policy))   # the tree decides instead

Physics stays off the renderer's loop: :meth:`step` never renders; ``world.model`` /
``world.data`` are the state to draw.

The package, one job per module: :mod:`~hrc_sim.closed_loop.world` (:class:`ClosedLoopWorld`,
the robot's programs, and the :class:`Controller` interface of who decides),
:mod:`~hrc_sim.closed_loop.stepping` (the lock-step robot thread and executor),
:mod:`~hrc_sim.closed_loop.controller` (the behaviour tree as the controller),
:mod:`~hrc_sim.closed_loop.records` (what a run reports), :mod:`~hrc_sim.closed_loop.fluency`
(Hoffman's metrics over runs), :mod:`~hrc_sim.robot.safety` (robot-person separation,
contacts and ISO/TS 15066 speed-and-separation monitoring, checked every physics step; a run's
figures are ``PhaseRun.safety``).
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

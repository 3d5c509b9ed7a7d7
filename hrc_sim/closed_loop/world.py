"""The closed-loop cell: the person's recorded motion and YuMi's skills in one MuJoCo scene.

One job: play one phase of a session with the humanoid (:class:`~hrc_sim.playback.ScenePlayer`)
and the robot executing its skills (:class:`~hrc_sim.robot.SkillWorld`'s planner and scripts)
in the *same* ``MjData``, drive the robot by a decision schedule or by the behaviour tree, and
log what each agent does and when, so that the time saved against the reactive plan and the
fluency metrics are measured from the physics.

What the robot does (DESIGN.md §2; the programs below)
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
    mid-grasp leaves an item half-held). :class:`hrc_sim.timing.TimingReward` models exactly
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

API (for :mod:`hrc_sim.render` and :mod:`envs.physics`)::

    world = ClosedLoopWorld("session_0006.bvh")          # one per session; reusable
    world.begin(phase_index=0, start_s=t_d, action="item1_L")   # or action="reactive"
    while not world.done:
        tick = world.step()      # one control step; tick: phase, time, action, skill, ...
    world.result()               # PhaseRun: completion_s, activities, events, ...

    world.begin(0, start_s, controller=TreeController(policy))   # the tree decides instead

Physics stays off the renderer's loop: :meth:`step` never renders; ``world.model`` /
``world.data`` are the state to draw.
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from py_trees.common import Status

from assets.yumi import GRIPPER_MAX_SPEED
from hrc_sim.behavior import PackagingTree
from hrc_sim.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.playback import PlaybackConfig, PlaybackEvent, ScenePlayer
from hrc_sim.robot import Context, SkillWorld
from hrc_sim.robot.executor import Executor
from hrc_sim.robot.skills import BoxPose
from hrc_sim.robot.waypoints import LIFT, PLACE, READY, REROUTE, RETURN, UNLIFT, Script
from hrc_sim.task import ACTION_NAMES, ACTIONS, WAIT

PHASE_EVENTS = {"box": ("barcode_read",), "bubble": ("sheet_placed", "tape_picked"),
                "wrap": ("sheet_placed", "tape_picked")}
"""The events that close a phase: what the reactive plan waits for (after the box phase, the
robot does not know which of the two comes)."""
REACTIVE = "reactive"
DECISION_FRAMES = 25
EVENT_TIMEOUT_S = 15.0  # s after the annotated event: the phase's event never came
PROGRAM_TIMEOUT_S = 40.0  # s after the start: a program that never ends


class ClosedLoopError(ValueError):
    """A phase that cannot be played closed loop (bad index, a skill that failed, no event)."""


@dataclasses.dataclass(frozen=True)
class Activity:
    """One interval of one agent's activity (clip seconds).

    Attributes:
        agent: ``"robot"`` or ``"human"``.
        kind: the robot's skill (``ready``, ``place``, ``reroute``, ``return``, ``lift``,
            ``unlift``) or ``"wait"`` (holding still for the event); for the person, the
            phase kind (``box``, ``bubble``, ``wrap``).
        start_s, end_s: the interval.
    """

    agent: str
    kind: str
    start_s: float
    end_s: float


@dataclasses.dataclass(frozen=True)
class Tick:
    """The world after one control step: what a renderer overlays.

    Attributes:
        time_s: clip time.
        phase_index, phase_kind: the phase being played.
        action: the action the robot is committed to (``"wait"`` while none; the reactive
            plan's action once it takes over).
        skill: the skill running now (``None`` while the robot holds still or is idle).
        node_status: the value-function node's status (``TreeController`` only; else None).
        event: the phase's event once it has come (``barcode_read``, ...), else None.
        done: the robot's program for this phase has ended.
        saved_s: time saved against the reactive plan once ``done`` and the reactive
            completion is known (``begin(..., reactive_completion_s=...)``), else None.
    """

    time_s: float
    phase_index: int
    phase_kind: str
    action: str
    skill: str | None
    node_status: str | None
    event: str | None
    done: bool
    saved_s: float | None


@dataclasses.dataclass
class PhaseRun:
    """What one closed-loop run of a phase produced.

    Attributes:
        phase_index, phase_kind: the phase.
        action: the committed action (``reactive`` when none was taken before the event).
        start_s: clip time the run began (the decision time of a proactive run).
        decision_s: when the robot committed (None: never before the event).
        event_s: physics time of the phase's event (None if it never came).
        event_kind: which event it was.
        completion_s: physics time the robot's program ended (the phase is complete).
        activities: the robot's intervals (skills and waits) in time order.
        sim_s: simulated seconds.
    """

    phase_index: int
    phase_kind: str
    action: str
    start_s: float
    decision_s: float | None
    event_s: float | None
    event_kind: str | None
    completion_s: float
    activities: list[Activity]
    sim_s: float


class _Abort(BaseException):
    """Raised inside a robot program to end it (the world is rewound or closed)."""


class _RobotThread:
    """A robot program in a worker thread, run in lock-step with the main thread."""

    def __init__(self, program: Callable[[], None]) -> None:
        self._go = threading.Semaphore(0)
        self._back = threading.Semaphore(0)
        self.done = False
        self.abort = False
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._main, args=(program,), daemon=True)
        self.thread.start()

    def _main(self, program: Callable[[], None]) -> None:
        self._go.acquire()
        try:
            if not self.abort:
                program()
        except _Abort:
            pass
        except BaseException as exc:  # re-raised in the main thread by resume()
            self.error = exc
        finally:
            self.done = True
            self._back.release()

    def resume(self) -> None:
        """Main thread: let the program run until it hands back or ends."""
        self._go.release()
        self._back.acquire()
        if self.error is not None:
            err, self.error = self.error, None
            raise err

    def hand_back(self) -> None:
        """Worker thread: pause here until the main thread resumes us."""
        self._back.release()
        self._go.acquire()
        if self.abort:
            raise _Abort

    def close(self) -> None:
        if not self.done:
            self.abort = True
            self._go.release()
            self._back.acquire()
        self.thread.join()


class _SceneExecutor(Executor):
    """The robot executor whose physics step is the closed-loop world's substep."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData,
                 substep: Callable[[], None]) -> None:
        super().__init__(model, data)
        self._substep = substep

    def step(self, n: int = 1) -> None:
        """As :meth:`Executor.step`, with the person and the scanner in every substep."""
        rate = GRIPPER_MAX_SPEED * self.dt
        ctrl, qvel, dadr, inv_vmax = self.data.ctrl, self.data.qvel, self.dadr, self._inv_vmax
        grips = [(self.grip_act[s], self.grip_target[s]) for s in self.grip_act]
        for _ in range(n):
            for a, target in grips:
                c = ctrl[a]
                if c != target:
                    ctrl[a] = c + min(max(target - c, -rate), rate)
            self._substep()
            ratio = float((np.abs(qvel[dadr]) * inv_vmax).max())
            if ratio > self.max_speed_ratio:
                self.max_speed_ratio = ratio


def shared_skills(layout: Layout = DEFAULT_LAYOUT) -> SkillWorld:
    """A :class:`SkillWorld` whose planner and plan cache the closed-loop worlds share."""
    return SkillWorld(layout)


class ClosedLoopWorld:
    """One session's cell with the person and the robot (see the module docstring).

    Args:
        bvh_path: ``session_XXXX.bvh`` with its ``.json`` annotation beside it.
        skills: a :func:`shared_skills` world to share plans with (default: a new one).
        layout: the cell.
        control_dt: control step (s; default one suit frame).
        sleep: MuJoCo island sleeping (props at rest cost nothing).
        cache_dir: retarget cache folder (see :mod:`hrc_sim.playback`).

    Attributes:
        player: the session's :class:`ScenePlayer` (its ``model``/``data`` are the world's).
        model, data: the MuJoCo scene and state (draw these; never rendered here).
        phases: the annotation's phases.
        control_dt, decision_dt: control step and decision interval (s).
    """

    def __init__(self, bvh_path: str | os.PathLike, skills: SkillWorld | None = None,
                 layout: Layout = DEFAULT_LAYOUT, control_dt: float | None = None,
                 sleep: bool = True, cache_dir: str | os.PathLike | None = None) -> None:
        self.path = Path(bvh_path)
        self.player = ScenePlayer(bvh_path, 0.0, None, with_robot=True, layout=layout,
                                  config=PlaybackConfig(control_dt=control_dt),
                                  cache_dir=cache_dir)
        p = self.player
        self.model, self.data = p.model, p.data
        if sleep:
            self.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
        self.layout = layout
        self.phases: list[dict] = list(p.annotation["phases"])
        self.control_dt = p.control_dt
        self.decision_dt = DECISION_FRAMES / p.fps
        base = skills if skills is not None else shared_skills(layout)
        # a view of the shared skill world acting on this scene: same planner and plan cache
        self.skills = _bind(base, self.model, self.data, self._substep)
        self._robot: _RobotThread | None = None
        self._tick_end = 0.0
        self._phase = 0
        self._activities: list[Activity] = []
        self._event: PlaybackEvent | None = None
        self._events: list[PlaybackEvent] = []
        self._skill: str | None = None
        self._action = ACTION_NAMES[WAIT]
        self._decision: float | None = None
        self._completion: float | None = None
        self._start = 0.0
        self._controller: Controller | None = None
        self._reactive_completion: float | None = None
        self._end_time = math.nan
        self._next_frame = 0.0

    # ------------------------------------------------------------------ setup
    @property
    def time(self) -> float:
        """Current clip time (s)."""
        return float(self.data.time)

    @property
    def done(self) -> bool:
        """The robot's program for the phase has ended."""
        return self._completion is not None

    def known_box(self, phase_index: int) -> tuple[int, str] | None:
        """(type, position) of the box the barcode read before ``phase_index`` (None in a box
        phase)."""
        if self.phases[phase_index]["kind"] == "box":
            return None
        for ph in reversed(self.phases[:phase_index]):
            if ph["kind"] == "box":
                return int(ph["truth"]["box_type"]), str(ph["truth"]["position"])
        raise ClosedLoopError(f"{self.path}: phase {phase_index} has no box phase before it")

    def begin(self, phase_index: int, start_s: float, action: str | int | None = None,
              controller: Controller | None = None,
              reactive_completion_s: float | None = None) -> None:
        """Rewind the cell to ``start_s`` (clip s) in phase ``phase_index`` and set who decides.

        Args:
            phase_index: the phase to play.
            start_s: where to start (the person's motion and the props as the recording has
                them; the robot at home).
            action: commit the robot to this action (name or index) at ``start_s``;
                ``"reactive"`` (or ``wait``): the reactive plan, which acts at the event.
            controller: instead of ``action``, a :class:`Controller` ticked every control
                step (e.g. :class:`TreeController`).
            reactive_completion_s: the reactive run's completion, if known: then
                ``Tick.saved_s`` is filled in once done.
        """
        if not 0 <= phase_index < len(self.phases):
            raise ClosedLoopError(f"{self.path}: phase {phase_index} out of range "
                                  f"0..{len(self.phases) - 1}")
        if (action is None) == (controller is None):
            raise ClosedLoopError("begin: give exactly one of action or controller")
        self.close()
        self._rewind(start_s)
        self._phase = phase_index
        self._start = float(start_s)
        self._activities, self._events = [], []
        self._event, self._skill, self._completion, self._decision = None, None, None, None
        self._action = ACTION_NAMES[WAIT]
        self._reactive_completion = reactive_completion_s
        self._controller = controller
        if controller is not None:
            controller.attach(self)
        else:
            name = ACTION_NAMES[action] if isinstance(action, int) else str(action)
            self.act(REACTIVE if name == ACTION_NAMES[WAIT] else name)

    def _rewind(self, t0: float) -> None:
        """The player's state at ``t0`` as if freshly built (ScenePlayer has no public rewind;
        this resets exactly what its constructor sets up)."""
        p, m, d = self.player, self.model, self.data
        mujoco.mj_resetData(m, d)
        m.geom_contype[:] = p._contype
        m.geom_conaffinity[:] = p._conaff
        p.mode = {b: ("rest",) for b in p._jnt}
        p.tape_lifted = False
        p._done = set(p.handoffs)  # the robot holds the packed box: no hand-off is played
        p.events = []
        p.scanner.read = set()
        p._reset(t0)
        self._fix_reused_boxes(t0)
        self._next_frame = t0
        self.skills.executor = _SceneExecutor(m, d, self._substep)

    def _fix_reused_boxes(self, t0: float) -> None:
        """Work around ``ScenePlayer._reset``: it applies the hand-offs before ``t0`` after the
        put-downs, so a box type used by a second box phase starts in its storage although the
        person has put it on the table again. Put such a box (and its sheets) where it is."""
        p, m, d = self.player, self.model, self.data
        moved = False
        for b in ("box1", "box2"):
            placed = [c for c in p.carries if c.body == b and c.place_s is not None
                      and c.place_s < t0]
            gone = max((h.time_s for h in p.handoffs if b in h.bodies and h.time_s < t0),
                       default=-math.inf)
            if placed and placed[-1].place_s > gone and p.mode[b] == ("rest",):
                p._set_pose(b, placed[-1].pos[-1], placed[-1].quat[-1])
                moved = True
        if not moved:
            return
        for c in p.carries:
            if c.kind == "sheet" and p.mode[c.body][0] == "in_box":
                p._set_pose(c.body, c.pos[-1], c.quat[-1])
                p._enter_box(c.body)
        mujoco.mj_forward(m, d)
        p.scanner.read = {b for b in ("box1", "box2")
                          if p.mode[b] == ("rest",) and p.scanner.at(d, b) is not None}

    def close(self) -> None:
        """End a running robot program (its thread)."""
        if self._robot is not None:
            self._robot.close()
            self._robot = None

    # ------------------------------------------------------------------ stepping
    def _substep(self) -> None:
        """One physics step: ``mj_step``; at each suit frame also the person's pose, the carried
        props (their poses, grasps and put-downs) and the scanner.

        The person and what they carry do not collide with anything while carried, so writing
        them once per frame instead of every substep changes nothing the physics sees (a carried
        prop moves on with the velocity written at the frame); it halves the cost of a step.
        """
        p, d = self.player, self.data
        t = float(d.time)
        frame = t >= self._next_frame - 1e-9
        new = p._kinematics(t) if frame else []
        mujoco.mj_step(self.model, d)
        if frame:
            self._next_frame = (math.floor(t * p.fps + 1e-6) + 1) / p.fps
            free = {b for b in ("box1", "box2") if p.mode[b] == ("rest",)}
            new += p.scanner.update(d, float(d.time), free)
        if new:
            self._events += new
            if self._event is None:
                closing = PHASE_EVENTS[self.phases[self._phase]["kind"]]
                for e in new:
                    if e.kind in closing:
                        self._event = e
                        break
        robot = self._robot
        if robot is not None and d.time >= self._tick_end - 1e-9 and \
                threading.current_thread() is robot.thread:
            robot.hand_back()

    def step(self) -> Tick:
        """Advance one control step (robot program, person, physics); then the controller."""
        self._tick_end = self.time + self.control_dt
        if self._robot is not None and not self._robot.done:
            self._robot.resume()
        while self.time < self._tick_end - 1e-9:
            self.skills.executor.step(1)
        if self._robot is not None and self._robot.done and self._completion is None:
            self._completion = self._end_time
        if self._controller is not None:
            self._controller.tick(self)
        if self._completion is None and self.time > self._start + PROGRAM_TIMEOUT_S:
            raise ClosedLoopError(f"{self.path}: phase {self._phase}: the robot's program did "
                                  f"not end within {PROGRAM_TIMEOUT_S:.0f} s")
        return self.tick()

    def tick(self) -> Tick:
        """The world's state now, as the renderer overlays it."""
        phase = self.phases[self._phase]
        saved = None
        if self._completion is not None and self._reactive_completion is not None:
            saved = self._reactive_completion - self._completion
        status = self._controller.node_status() if self._controller is not None else None
        return Tick(self.time, self._phase, phase["kind"], self._action, self._skill, status,
                    self._event.kind if self._event else None, self.done, saved)

    def run(self, on_tick: Callable[[Tick], None] | None = None) -> PhaseRun:
        """Step until the robot's program ends; ``on_tick`` sees every control step.

        Without ``on_tick`` or a controller nobody looks between control steps, so the robot's
        program runs to its end in one go (no thread hand-over per step; same physics).
        """
        if on_tick is None and self._controller is None and self._robot is not None:
            self._tick_end = math.inf
            self._robot.resume()
            if self._robot.done:
                self._completion = self._end_time
        while not self.done:
            tick = self.step()
            if on_tick is not None:
                on_tick(tick)
        return self.result()

    def result(self) -> PhaseRun:
        """The run so far (``completion_s`` is NaN until done)."""
        phase = self.phases[self._phase]
        return PhaseRun(self._phase, phase["kind"], self._action, self._start, self._decision,
                        self._event.time_s if self._event else None,
                        self._event.kind if self._event else None,
                        self._completion if self._completion is not None else math.nan,
                        list(self._activities), self.time - self._start)

    # ------------------------------------------------------------------ acting
    @property
    def acting(self) -> bool:
        """A robot program is running."""
        return self._robot is not None and not self._robot.done

    @property
    def succeeded(self) -> bool:
        """The last program ended (without an error: errors are raised by :meth:`step`)."""
        return self._robot is not None and self._robot.done

    def act(self, action: str) -> None:
        """Start the robot program for ``action`` (an action name, or ``"reactive"``) now."""
        if self.acting:
            raise ClosedLoopError(f"act({action!r}): a program is already running")
        if action != REACTIVE and action not in ACTION_NAMES[1:]:
            raise ClosedLoopError(f"unknown action {action!r}; expected one of "
                                  f"{', '.join(ACTION_NAMES[1:])} or {REACTIVE!r}")
        if action != REACTIVE:
            self._decision = self.time
        self._action = action
        self._robot = _RobotThread(lambda: self._program(action))

    # the programs below run in the robot's worker thread
    def _program(self, action: str) -> None:
        if action == REACTIVE:
            self._await_event()
            self._action = self._right_action()
            self._fulfil(None)
        else:
            a = ACTIONS[ACTION_NAMES.index(action)]
            if a.kind == "lift":
                self._lift()
            else:
                self._item(int(a.item), str(a.position))
        self._end_time = self.time

    def _right_action(self) -> str:
        need = self._need()
        return "lift" if need is None else f"item{need[0]}_{need[1]}"

    def _run(self, script: Script, ctx: Context, start: np.ndarray | None = None) -> None:
        t0 = self.time
        self._skill = script.name
        result = self.skills.run(script, ctx, start)
        self._skill = None
        self._activities.append(Activity("robot", script.name, t0, self.time))
        if not result.success:
            raise ClosedLoopError(f"{self.path}: phase {self._phase}: {script.name} failed at "
                                  f"t={self.time:.2f} s: {result.reason}")

    def _await_event(self) -> None:
        t0 = self.time
        limit = float(self.phases[self._phase]["event_s"]) + EVENT_TIMEOUT_S
        while self._event is None:
            if self.time > limit:
                raise ClosedLoopError(f"{self.path}: phase {self._phase}: its event never came "
                                      f"(waited until t={self.time:.2f} s)")
            self.skills.executor.step(5)
        if self.time > t0:
            self._activities.append(Activity("robot", "wait", t0, self.time))

    def _need(self) -> tuple[int, str] | None:
        """What the event asks for: (item type, box position), or None for the lift."""
        e = self._event
        assert e is not None
        if e.kind == "barcode_read":
            return int(e.box_type), str(e.position)
        if e.kind == "tape_picked":
            return None
        box = self.known_box(self._phase)
        assert box is not None
        return box

    def _box_pose(self, k: int) -> BoxPose:
        """Box ``k``'s pose with its yaw in [-pi/2, pi/2): a box is symmetric under a half
        turn, and the person may put it down facing either way (the skills' rim and release
        goals assume the box's +x points away from the robot)."""
        pose = self.skills.box_pose(k)
        return dataclasses.replace(pose, yaw=(pose.yaw + math.pi / 2) % math.pi - math.pi / 2)

    def _context(self, k: int, item: str | None, p: str, box_k: int | None) -> Context:
        ctx = self.skills.context(k, item, p, box_k=box_k)
        return ctx if box_k is None else dataclasses.replace(ctx, box_pose=self._box_pose(box_k))

    def _ctx(self, k: int, p: str, box: tuple[int, str] | None) -> Context:
        return self._context(k, f"item{k}_0", p, box[0] if box else None)

    def _box_ctx(self, ctx: Context, box_k: int, p: str, p_to: str | None = None) -> Context:
        return dataclasses.replace(ctx, p=p, p_to=p_to, box_k=box_k,
                                   box_pose=self._box_pose(box_k))

    def _fulfil(self, ctx: Context | None, hover: np.ndarray | None = None) -> None:
        """From home (``ctx`` None) or hovering with ``ctx``'s item: do what the event asks."""
        need = self._need()
        if need is None:
            if ctx is not None:
                self._run(RETURN, ctx, hover)
            bk, bp = self.known_box(self._phase)
            self._run(LIFT, self._context(bk, None, bp, bk))
            return
        k, p = need
        if ctx is not None and ctx.k != k:
            self._run(RETURN, ctx, hover)
            ctx = None
        if ctx is None:
            ctx = self._box_ctx(self._ctx(k, p, (k, p)), k, p)
            self._run(READY, ctx)
            hover = self.skills.plan_end(READY, ctx)
        elif ctx.p != p:
            moving = self._box_ctx(ctx, k, ctx.p, p_to=p)
            self._run(REROUTE, moving, hover)
            hover = self.skills.plan_end(REROUTE, moving, hover)
        self._run(PLACE, self._box_ctx(ctx, k, p), hover)

    def _item(self, k: int, p: str) -> None:
        box = self.known_box(self._phase)
        if box is not None:
            p = box[1]  # the box stands at a known position: "item k to p" means into the box
        ctx = self._ctx(k, p, box)
        self._run(READY, ctx)
        hover = self.skills.plan_end(READY, ctx)
        self._await_event()
        self._fulfil(ctx, hover)

    def _lift(self) -> None:
        box = self.known_box(self._phase)
        if box is None:  # no box on the table yet: the lift cannot start
            self._await_event()
            self._action = self._right_action()
            self._fulfil(None)
            return
        bk, bp = box
        ctx = self._context(bk, None, bp, bk)
        self._run(LIFT, ctx)
        self._await_event()
        need = self._need()
        if need is None:
            return  # the box is up and the person holds the tape
        self._run(UNLIFT, ctx, self.skills.plan_end(LIFT, ctx))
        self._fulfil(None)


def _bind(base: SkillWorld, model: mujoco.MjModel, data: mujoco.MjData,
          substep: Callable[[], None]) -> SkillWorld:
    """A shallow copy of ``base`` acting on another scene: the planner, the plan cache and the
    nominal slots are shared; the model, data and executor are the scene's."""
    view = object.__new__(SkillWorld)
    view.__dict__.update(base.__dict__)
    view.model, view.data = model, data
    view.executor = _SceneExecutor(model, data, substep)
    return view


class Controller:
    """Decides for the robot, ticked after every control step (see :class:`TreeController`)."""

    def attach(self, world: ClosedLoopWorld) -> None:
        """Called by :meth:`ClosedLoopWorld.begin`."""

    def tick(self, world: ClosedLoopWorld) -> None:
        """Called after every control step."""

    def node_status(self) -> str | None:
        """The value-function node's status, for display."""
        return None


class _TreeExecutor:
    """The behaviour tree's :class:`~hrc_sim.behavior.SkillExecutor` in the closed loop."""

    def __init__(self, world: ClosedLoopWorld) -> None:
        self.world = world

    def start(self, skill: str) -> None:
        self.world.act(skill)

    def status(self) -> Status:
        return Status.RUNNING if self.world.acting else Status.SUCCESS


class TreeController(Controller):
    """The behaviour tree (paper Fig. 2B) decides: its value node asks ``policy`` each decision.

    Args:
        policy: ``policy(observation) -> action index``; the observation is
            ``{"frames": (N, J, 3) float32 suit frames, "bt": tree state}`` like the env's.
        frames: the session's suit frames (T, J, 3) (default: the clip's forward kinematics).

    The tree is ticked at every decision (every ``N`` suit frames from the phase's start), when
    the phase's event comes and when a robot program ends. For a bubble or wrap phase the
    tree's box stage is marked done (the barcode read the box before).
    """

    def __init__(self, policy: Callable[[Any], int], frames: np.ndarray | None = None) -> None:
        self.policy = policy
        self.frames = frames
        self.tree: PackagingTree | None = None

    def attach(self, world: ClosedLoopWorld) -> None:
        if self.frames is None:
            self.frames = np.asarray(world.player.clip.positions(), dtype=np.float32)
        self.tree = PackagingTree(_TreeExecutor(world), self.policy)
        self.phase = world.phases[world._phase]
        self.fps = world.player.fps
        box = world.known_box(world._phase)
        board = self.tree.board
        if box is not None:
            board.barcode_read = True
            board.box_type, board.position = box
            self.subtree = self.tree.after_phase
        else:
            self.subtree = self.tree.box_phase
        first = int(round(float(self.phase["start_s"]) * self.fps)) + DECISION_FRAMES
        now = int(math.ceil(world.time * self.fps - 1e-6))
        # the next decision on the env's grid (every N frames from the phase's start)
        self.next_frame = first + DECISION_FRAMES * max(0, -(-(now - first) // DECISION_FRAMES))
        self.seen_event = False
        self.was_acting = False
        self._observe(world)
        if world.time * self.fps >= self.next_frame - 1e-6:
            self._tick(world)

    def _observe(self, world: ClosedLoopWorld) -> None:
        end = int(np.clip(round(world.time * self.fps), 1, len(self.frames)))
        window = self.frames[max(0, end - DECISION_FRAMES):end]
        if len(window) < DECISION_FRAMES:
            window = np.concatenate([np.repeat(window[:1], DECISION_FRAMES - len(window), 0),
                                     window])
        self.tree.board.observation = {"frames": window, "bt": self.tree.state()}

    def _tick(self, world: ClosedLoopWorld) -> None:
        self.subtree.tick_once()
        self.next_frame += DECISION_FRAMES

    def tick(self, world: ClosedLoopWorld) -> None:
        board = self.tree.board
        event = world._event
        fire = False
        if event is not None and not self.seen_event:
            self.seen_event = True
            setattr(board, event.kind, True)
            if event.kind == "barcode_read":
                board.box_type, board.position = event.box_type, event.position
            fire = True
        if self.was_acting and not world.acting:
            fire = True
        self.was_acting = world.acting
        if world.time * self.fps >= self.next_frame - 1e-6 and not self.seen_event:
            fire = True
        if fire and self.subtree.status != Status.SUCCESS:
            self._observe(world)
            self._tick(world)
            self.was_acting = world.acting

    def node_status(self) -> str | None:
        node = self.subtree.children[0] if self.tree is not None else None
        return None if node is None else node.status.name


def fluency(phases: list[tuple[float, PhaseRun]]) -> dict[str, float]:
    """Hoffman's (2019) fluency metrics over a session's phases, as shares of the task time.

    Args:
        phases: ``(phase start_s, run)`` for each played phase of one session.

    The task model behind the shares (the recording never waits, so the waits are modelled):
    phases follow each other; in phase j the person works from its start to its event (*human
    active*: the recorded motion until the barcode read, the sheet placed, the tape picked up)
    and then waits until the robot's program for the phase has ended (*human idle*), since the
    next step needs the robot's result (the item in the box, the box lifted). The phase lasts
    ``max(completion, event) - start``; T is the sum. The robot is *active* while it executes a
    skill (wrong ones and undoing included) and idle while at home or holding still for the
    event.

    Returns:
        ``H-IDLE`` (person waiting), ``R-IDLE`` (robot idle), ``C-ACT`` (both active),
        ``F-DEL`` (functional delay: summed gaps from the person's finishing (the event) to
        the robot starting its next skill, where the robot was idle then; the person starts
        the next phase as soon as the robot is done, so the other direction adds none), each
        a share of T; ``T_s`` and ``human_wait_s`` in seconds.
    """
    total = wait = robot = both = delay = 0.0
    for start, run in phases:
        event = run.event_s if run.event_s is not None else start
        end = max(run.completion_s, event)
        total += end - start
        wait += end - event
        skills = [a for a in run.activities if a.kind != "wait"]
        for a in skills:
            lo, hi = max(a.start_s, start), min(a.end_s, end)
            robot += max(hi - lo, 0.0)
            both += max(min(hi, event) - lo, 0.0)
        busy_at_event = any(a.start_s <= event < a.end_s for a in skills)
        later = [a.start_s for a in skills if a.start_s >= event]
        if not busy_at_event and later:
            delay += min(later) - event
    if total <= 0:
        raise ClosedLoopError("fluency: no task time (no phase played)")
    return {"H-IDLE": wait / total, "R-IDLE": 1.0 - robot / total, "C-ACT": both / total,
            "F-DEL": delay / total, "T_s": total, "human_wait_s": wait}


def decision_times(phase: dict, fps: float, frames: int = DECISION_FRAMES) -> np.ndarray:
    """Clip times of a phase's decisions (as :func:`envs.episodes.build_episodes` makes them)."""
    start, event = float(phase["start_s"]), float(phase["event_s"])
    first = max(int(round(start * fps)), 0) + frames
    f = np.arange(first, int(np.ceil(event * fps)) + 1, frames)
    return f[f / fps < event] / fps


__all__ = ["Activity", "ClosedLoopError", "ClosedLoopWorld", "Controller", "PhaseRun",
           "REACTIVE", "Tick", "TreeController", "decision_times", "fluency", "shared_skills"]

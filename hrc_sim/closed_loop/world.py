"""The closed-loop world: one session's cell with the person and the robot, stepped together
(see :mod:`hrc_sim.closed_loop`)."""

from __future__ import annotations

import dataclasses
import math
import os
import threading
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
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
from hrc_sim.closed_loop.stepping import RobotThread, SceneExecutor
from hrc_sim.human.playback import PlaybackConfig, PlaybackEvent, ScenePlayer
from hrc_sim.robot import Context, SkillWorld
from hrc_sim.robot.contexts import BoxPose
from hrc_sim.robot.guard import SafetyLayer
from hrc_sim.robot.pfl import DEFAULT_SAFETY, SAFETY_MODES, SafetyConfig
from hrc_sim.robot.safety import HORIZON_M, SafetyMonitor
from hrc_sim.robot.waypoints import LIFT, PLACE, READY, REROUTE, RETURN, UNLIFT, Script
from hrc_sim.work.task import ACTION_NAMES, ACTIONS, DECISION_FRAMES, WAIT

SCANNER_EVENT = "barcode_read"  # the only event the scanner reports (a rewind resets it)


def shared_skills(layout: Layout = DEFAULT_LAYOUT) -> SkillWorld:
    """A :class:`SkillWorld` whose planner and plan cache the closed-loop worlds share."""
    return SkillWorld(layout)


class Controller:
    """Decides for the robot, ticked after every control step (see :class:`TreeController`)."""

    def attach(self, world: ClosedLoopWorld) -> None:
        """Called by :meth:`ClosedLoopWorld.begin`."""

    def tick(self, world: ClosedLoopWorld) -> None:
        """Called after every control step."""

    def node_status(self) -> str | None:
        """The value-function node's status, for display."""
        return None


class ClosedLoopWorld:
    """One session's cell with the person and the robot (see the module docstring).

    Args:
        bvh_path: ``session_XXXX.bvh`` with its ``.json`` annotation beside it.
        skills: a :func:`shared_skills` world to share plans with (default: a new one).
        layout: the cell.
        control_dt: control step (s; default one suit frame).
        sleep: MuJoCo island sleeping (props at rest cost nothing).
        cache_dir: retarget cache folder (see :mod:`hrc_sim.human.playback`).
        safety: ``"pfl"``: the safety layer (:mod:`hrc_sim.robot.guard`) governs the
            robot's paths; ``"off"``: the paths as planned.
        safety_config: the layer's clearances (default :class:`SafetyConfig`).

    Attributes:
        player: the session's :class:`ScenePlayer` (its ``model``/``data`` are the world's).
        model, data: the MuJoCo scene and state (draw these; never rendered here).
        phases: the annotation's phases.
        control_dt, decision_dt: control step and decision interval (s).
    """

    def __init__(self, bvh_path: str | os.PathLike, skills: SkillWorld | None = None,
                 layout: Layout = DEFAULT_LAYOUT, control_dt: float | None = None,
                 sleep: bool = True, cache_dir: str | os.PathLike | None = None,
                 safety: str = DEFAULT_SAFETY, safety_config: SafetyConfig | None = None,
                 ) -> None:
        if safety not in SAFETY_MODES:
            raise ClosedLoopError(f"safety {safety!r}: expected one of {', '.join(SAFETY_MODES)}")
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
        self.skills = base.acting_on(self.model, self.data,
                                     SceneExecutor(self.model, self.data, self._substep))
        self.safety = SafetyMonitor(self.model, self.data)
        self.guard = SafetyLayer(self.safety, safety_config, layout) if safety == "pfl" else None
        self._attach(self.skills.executor)
        self._robot: RobotThread | None = None
        self._tick_end = 0.0
        self._phase = 0
        self._activities: list[Activity] = []
        self._event: PlaybackEvent | None = None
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
    def phase_index(self) -> int:
        """The phase being played (set by :meth:`begin`)."""
        return self._phase

    @property
    def event(self) -> PlaybackEvent | None:
        """The phase's event once it has come (the barcode read, ...), else None."""
        return self._event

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
        self.safety.reset()
        if self.guard is not None:
            self.guard.reset()
        self._phase = phase_index
        self._start = float(start_s)
        self._activities = []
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
        """The cell at ``t0`` as if freshly built; the robot holds the packed box, so no
        hand-off is played."""
        self.player.rewind(t0, play_handoffs=False)
        self._next_frame = t0
        self.skills.executor = SceneExecutor(self.model, self.data, self._substep)
        self._attach(self.skills.executor)

    def _attach(self, executor: SceneExecutor) -> None:
        """Put the safety layer (if on) in charge of ``executor``'s paths."""
        executor.use(self.guard)

    def close(self) -> None:
        """End a running robot program (its thread)."""
        if self._robot is not None:
            self._robot.close()
            self._robot = None

    # ------------------------------------------------------------------ stepping
    def _substep(self) -> None:
        """One physics step: ``mj_step``; at each suit frame also the person's pose, the carried
        props (their poses, grasps and put-downs) and, until a box phase's barcode read, the
        scanner (nothing else uses what it reports; a rewind resets it).

        The person and what they carry do not collide with anything while carried, so writing
        them once per frame instead of every substep changes nothing the physics sees (a carried
        prop moves on with the velocity written at the frame); it halves the cost of a step.
        """
        d = self.data
        t = float(d.time)
        if t >= self._next_frame - 1e-9:
            self._frame_step(t)
        else:
            mujoco.mj_step(self.model, d)
            self.safety.update()
        robot = self._robot
        if robot is not None and d.time >= self._tick_end - 1e-9 and \
                threading.current_thread() is robot.thread:
            robot.hand_back()

    def _frame_step(self, t: float) -> None:
        """:meth:`_substep` at a suit frame (at clip time ``t``)."""
        p, d = self.player, self.data
        new = p.kinematics(t)
        mujoco.mj_step(self.model, d)
        self.safety.person_moved()
        self.safety.update()
        self._next_frame = (math.floor(t * p.fps + 1e-6) + 1) / p.fps
        if self._event is None:  # after it, nothing the person or the scanner does is used
            closing = PHASE_EVENTS[self.phases[self._phase]["kind"]]
            if SCANNER_EVENT in closing:  # the phase closes on what only the scanner reports
                new += p.scanner.update(d, float(d.time), p.free_boxes())
            for e in new:
                if e.kind in closing:
                    self._event = e
                    break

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
        sm = self.safety
        return Tick(self.time, self._phase, phase["kind"], self._action, self._skill, status,
                    self._event.kind if self._event else None, self.done, saved,
                    sm.separation_m if sm.separation_m < HORIZON_M else None, sm.protective_m,
                    sm.contact_force_n if sm.in_contact else None,
                    self.guard.state if self.guard is not None else None)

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
        figures = self.safety.figures()
        if self.guard is not None:
            self.guard.finish()
            holds = self.guard.holds
            figures = dataclasses.replace(figures, holds=len(holds),
                                          hold_s=float(sum(h[1] for h in holds)))
        return PhaseRun(self._phase, phase["kind"], self._action, self._start, self._decision,
                        self._event.time_s if self._event else None,
                        self._event.kind if self._event else None,
                        self._completion if self._completion is not None else math.nan,
                        list(self._activities), self.time - self._start, figures,
                        list(self.guard.holds) if self.guard is not None else [])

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
        self._robot = RobotThread(lambda: self._program(action))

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

    def _await_event(self, back_off: bool = False) -> None:
        """Wait for the phase's event; ``back_off``: the arm may back away from the person
        along its last path meanwhile (the safety layer; :meth:`Executor.dwell`)."""
        t0 = self.time
        limit = float(self.phases[self._phase]["event_s"]) + EVENT_TIMEOUT_S
        while self._event is None:
            if self.time > limit:
                raise ClosedLoopError(f"{self.path}: phase {self._phase}: its event never came "
                                      f"(waited until t={self.time:.2f} s)")
            self.skills.executor.dwell(5, back_off)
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
        if self.guard is not None:  # the layer keeps the robot from waiting where one works
            self.guard.waits_at = self.skills.plan_end(READY, ctx)
        self._run(READY, ctx)
        hover = self.skills.plan_end(READY, ctx)
        self._await_event(back_off=True)
        if self.guard is not None:
            self.guard.waits_at = None
        if not self.skills.executor.rejoin():
            raise ClosedLoopError(f"{self.path}: phase {self._phase}: the arm did not settle "
                                  f"back over {p} at t={self.time:.2f} s")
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

"""Physics mode: the closed-loop MuJoCo referee of the packaging env.

For an episode and the action taken at a decision, :class:`PhysicsReferee` plays the phase twice
in :class:`hrc_sim.closed_loop.ClosedLoopWorld` (the action committed at the decision time, and
the reactive plan acting at the event, cached per episode) and reports ``saved_s = reactive
completion - proactive completion``. Scoring lives in :mod:`hrc_sim.envs.evaluation`; the
referee's rules: docs/design.md §4.
"""

from __future__ import annotations

import ctypes
import gc
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any

from hrc_sim.closed_loop import REACTIVE, ClosedLoopWorld, PhaseRun, shared_skills
from hrc_sim.envs.episodes import Episode, Session
from hrc_sim.robot.holds import REACTIVE_LEAD_S
from hrc_sim.robot.pfl import DEFAULT_SAFETY, SAFETY_MODES
from hrc_sim.work.task import ACTION_NAMES, WAIT

KEEP_WORLDS = 4  # sessions whose scenes stay built


def give_back_freed_memory() -> None:
    """Collect, then hand the heap's free pages back to the OS (glibc ``malloc_trim``; a no-op
    where the C library has none).

    Why: a dropped world (a scene compiled twice, its robot thread, its run) frees its memory,
    but glibc keeps the freed pages, scattered between live blocks, in the process; over the
    sessions of a data set the resident set kept growing (``benchmarks/speed/soak.py``: +108%
    after warm-up over 150 sessions, 791 -> 1634 MiB) although nothing leaked (Python's traced
    memory and the worlds alive stayed flat). Called once per dropped world (tens of ms).
    """
    gc.collect()  # a world's thread and callbacks hold reference cycles
    trim = getattr(_LIBC, "malloc_trim", None)
    if trim is not None:
        trim(0)


_LIBC = ctypes.CDLL(None)


class PhysicsError(ValueError):
    """An episode the referee cannot play (a session without its BVH file, a failed skill)."""


def _activities(run: PhaseRun) -> list[dict[str, Any]]:
    return [{"kind": a.kind, "start_s": round(a.start_s, 4), "end_s": round(a.end_s, 4)}
            for a in run.activities]


class PhysicsReferee:
    """Plays episodes closed loop and measures the time saved (see the module docstring).

    Args:
        cache_dir: retarget cache folder (default :func:`hrc_sim.human.mocap.dataset.cache_root`).
        safety: ``"pfl"`` (the safety layer, :mod:`hrc_sim.robot.guard`) or ``"off"``.

    Attributes:
        sim_s, wall_s: simulated and wall seconds of every run so far (the real-time factor).
        cpu_s: this process's CPU seconds in those runs (the factor an idle core would give).
    """

    def __init__(self, cache_dir: str | None = None, safety: str = DEFAULT_SAFETY) -> None:
        if safety not in SAFETY_MODES:
            raise PhysicsError(f"safety {safety!r}: expected one of {', '.join(SAFETY_MODES)}")
        self.safety = safety
        # retarget cache (None: hrc_sim.human.mocap.dataset.cache_root())
        self.cache_dir = cache_dir
        self.skills = shared_skills()
        self._worlds: OrderedDict[str, ClosedLoopWorld] = OrderedDict()
        self._reactive: dict[tuple[str, int], PhaseRun] = {}
        self.sim_s = 0.0
        self.wall_s = 0.0
        self.cpu_s = 0.0

    def world(self, session: Session) -> ClosedLoopWorld:
        """The session's closed-loop world (built on first use, kept for a few sessions)."""
        if session.path is None:
            raise PhysicsError(f"session {session.name}: no BVH path (physics mode needs the "
                               "session's .bvh file; load sessions with envs.data)")
        key = str(session.path)
        if key not in self._worlds:
            if not Path(key).is_file():
                raise PhysicsError(f"{key}: session file not found")
            self._worlds[key] = ClosedLoopWorld(key, skills=self.skills, cache_dir=self.cache_dir,
                                                safety=self.safety)
            while len(self._worlds) > KEEP_WORLDS:
                _, old = self._worlds.popitem(last=False)
                old.close()
                del old
                give_back_freed_memory()
        self._worlds.move_to_end(key)
        return self._worlds[key]

    def _run(self, world: ClosedLoopWorld, phase: int, start_s: float, action: str,
             reactive_completion_s: float | None = None) -> PhaseRun:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            world.begin(phase, start_s, action, reactive_completion_s=reactive_completion_s)
            run = world.run()
        except ValueError as exc:  # ClosedLoopError, PlaybackError, ...
            raise PhysicsError(str(exc)) from None
        self.wall_s += time.perf_counter() - t0
        self.cpu_s += time.process_time() - c0
        self.sim_s += run.sim_s
        return run

    def reactive(self, ep: Episode, session: Session) -> PhaseRun:
        """The reactive run of an episode's phase (cached)."""
        key = (str(session.path), ep.phase_index)
        if key not in self._reactive:
            world = self.world(session)
            self._reactive[key] = self._run(world, ep.phase_index,
                                            max(ep.event_s - REACTIVE_LEAD_S, ep.start_s),
                                            REACTIVE)
        return self._reactive[key]

    def play(self, ep: Episode, session: Session, i: int, action: int) -> dict[str, Any]:
        """Play ``action`` taken at decision ``i`` of ``ep`` in physics.

        Returns:
            ``saved_s`` (the physics reward), ``fast_s`` (what the env's reward model gives),
            ``action``, ``decision_s``, ``t_b``, ``event_s`` (physics), the completion times
            of both runs, their robot activities, ``sim_s`` and ``wall_s`` of this call, and
            ``runs``: the (proactive, reactive) :class:`PhaseRun` objects.
        """
        sim0, wall0 = self.sim_s, self.wall_s
        reactive = self.reactive(ep, session)
        decision_s = float(ep.decision_frames[i] / session.fps)
        if action == WAIT:
            proactive = reactive
        else:
            proactive = self._run(self.world(session), ep.phase_index, decision_s,
                                  ACTION_NAMES[action], reactive.completion_s)
        saved = 0.0 if action == WAIT else reactive.completion_s - proactive.completion_s
        return {"saved_s": float(saved), "fast_s": float(ep.rewards[i, action]),
                "action": ACTION_NAMES[action], "decision_s": decision_s,
                "t_b": float(ep.t_b[i]), "event_s": proactive.event_s,
                "completion_s": proactive.completion_s,
                "reactive_completion_s": reactive.completion_s,
                "activities": _activities(proactive),
                "reactive_activities": _activities(reactive),
                "holds": [[round(a, 4), round(b, 4)] for a, b in proactive.holds],
                "sim_s": self.sim_s - sim0, "wall_s": self.wall_s - wall0,
                "runs": (proactive, reactive)}

    def close(self) -> None:
        """End every world's robot thread."""
        for w in self._worlds.values():
            w.close()


__all__ = ["PhysicsError", "PhysicsReferee"]

"""Physics mode: the closed-loop MuJoCo referee of the packaging env.

One job: for an episode (a phase of a session) and the action taken at a decision, play the
phase twice in :class:`hrc_sim.closed_loop.ClosedLoopWorld`, the robot committing to the action
at the decision time (proactive) and the reactive plan acting at the phase's event, and report
``saved_s = reactive completion - proactive completion``, both measured in physics.

Only what matters is simulated: the robot stands at home until the decision, so the proactive
run starts at the decision time; the reactive run starts ``REACTIVE_LEAD_S`` before the
annotated event and depends only on the episode, so it is cached. ``wait`` at the last decision
is the reactive plan itself: saved 0 by construction (the reactive run still gives the fluency
metrics). Worlds (one MuJoCo scene per session) are kept for the last few sessions; every world
shares one skill planner and its plan cache.

:func:`evaluate_physics` is ``python -m hrc_sim.evaluate --mode physics``; :func:`real_time_factor`
is timed by ``benchmarks/env_speed.py``.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from envs.episodes import Episode, Session
from hrc_sim.closed_loop import (
    REACTIVE,
    Activity,
    ClosedLoopWorld,
    PhaseRun,
    fluency,
    shared_skills,
)
from hrc_sim.task import ACTION_NAMES, WAIT

REACTIVE_LEAD_S = 0.3  # the reactive run starts this long before the annotated event
KEEP_WORLDS = 4  # sessions whose scenes stay built


class PhysicsError(ValueError):
    """An episode the referee cannot play (a session without its BVH file, a failed skill)."""


def _activities(run: PhaseRun) -> list[dict[str, Any]]:
    return [{"kind": a.kind, "start_s": round(a.start_s, 4), "end_s": round(a.end_s, 4)}
            for a in run.activities]


class PhysicsReferee:
    """Plays episodes closed loop and measures the time saved (see the module docstring).

    Args:
        cache_dir: retarget cache folder (default :func:`hrc_sim.mocap.dataset.cache_root`).

    Attributes:
        sim_s, wall_s: simulated and wall seconds of every run so far (the real-time factor).
    """

    def __init__(self, cache_dir: str | None = None) -> None:
        self.cache_dir = cache_dir  # retarget cache (None: hrc_sim.mocap.dataset.cache_root())
        self.skills = shared_skills()
        self._worlds: OrderedDict[str, ClosedLoopWorld] = OrderedDict()
        self._reactive: dict[tuple[str, int], PhaseRun] = {}
        self.sim_s = 0.0
        self.wall_s = 0.0

    def world(self, session: Session) -> ClosedLoopWorld:
        """The session's closed-loop world (built on first use, kept for a few sessions)."""
        if session.path is None:
            raise PhysicsError(f"session {session.name}: no BVH path (physics mode needs the "
                               "session's .bvh file; load sessions with envs.data)")
        key = str(session.path)
        if key not in self._worlds:
            if not Path(key).is_file():
                raise PhysicsError(f"{key}: session file not found")
            self._worlds[key] = ClosedLoopWorld(key, skills=self.skills, cache_dir=self.cache_dir)
            while len(self._worlds) > KEEP_WORLDS:
                _, old = self._worlds.popitem(last=False)
                old.close()
        self._worlds.move_to_end(key)
        return self._worlds[key]

    def _run(self, world: ClosedLoopWorld, phase: int, start_s: float, action: str,
             reactive_completion_s: float | None = None) -> PhaseRun:
        t0 = time.perf_counter()
        try:
            world.begin(phase, start_s, action, reactive_completion_s=reactive_completion_s)
            run = world.run()
        except ValueError as exc:  # ClosedLoopError, PlaybackError, ...
            raise PhysicsError(str(exc)) from None
        self.wall_s += time.perf_counter() - t0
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
                "sim_s": self.sim_s - sim0, "wall_s": self.wall_s - wall0,
                "runs": (proactive, reactive)}

    def close(self) -> None:
        """End every world's robot thread."""
        for w in self._worlds.values():
            w.close()


def _human(run: PhaseRun, start_s: float) -> list[Activity]:
    end = run.event_s if run.event_s is not None else start_s
    return [Activity("human", run.phase_kind, start_s, end)]


def session_fluency(plays: Sequence[tuple[Episode, dict[str, Any]]]) -> dict[str, Any]:
    """Fluency metrics of one session's played episodes, with the policy and the reactive plan.

    See :func:`hrc_sim.closed_loop.fluency` for the task model and the definitions.
    """
    ordered = sorted(plays, key=lambda p: p[0].phase_index)
    policy = [(ep.start_s, play["runs"][0]) for ep, play in ordered]
    reactive = [(ep.start_s, play["runs"][1]) for ep, play in ordered]
    return {"phases": [ep.phase_index for ep, _ in ordered],
            "saved_s": float(sum(play["saved_s"] for _, play in ordered)),
            "policy": fluency(policy), "reactive": fluency(reactive)}


def evaluate_physics(env: Any, policy: Callable, indices: np.ndarray,
                     seed: int = 0) -> dict[str, Any]:
    """Play ``policy(episode, decision, rng) -> action`` on ``env``'s episodes, judged in physics.

    Returns the keys of :func:`hrc_sim.evaluate.evaluate_episodes` (from the physics rewards)
    plus ``fast_mean_reward_s``, ``fast_vs_physics_abs_err_mean_s`` (and its median, p90, max),
    ``fluency`` per session (policy and reactive plan side by side), ``real_time_factor``.
    """
    from envs.policies import run_episode
    from hrc_sim.evaluate import summarize

    referee = env.referee if getattr(env, "referee", None) is not None else PhysicsReferee()
    rng = np.random.default_rng(seed)
    physics, fast, kinds, acted_at = [], [], [], []
    by_session: dict[int, list[tuple[Episode, dict[str, Any]]]] = {}
    t0 = time.perf_counter()
    for idx in indices:
        ep = env.episodes[int(idx)]
        _, i, a = run_episode(ep, policy, rng)
        play = referee.play(ep, env.sessions[ep.session], i, a)
        physics.append(play["saved_s"])
        fast.append(play["fast_s"])
        kinds.append(ep.kind)
        acted_at.append(float(ep.t_b[i]) if a != WAIT else 0.0)
        by_session.setdefault(ep.session, [])
        if all(e.phase_index != ep.phase_index for e, _ in by_session[ep.session]):
            by_session[ep.session].append((ep, play))
    wall = time.perf_counter() - t0
    out = summarize(physics, kinds)
    out["mean_t_b_when_acting_s"] = float(np.mean([t for t in acted_at if t > 0] or [0.0]))
    err = np.abs(np.asarray(fast) - np.asarray(physics))
    out["fast_mean_reward_s"] = float(np.mean(fast))
    out["fast_vs_physics_abs_err_mean_s"] = float(err.mean())
    out["fast_vs_physics_abs_err_median_s"] = float(np.median(err))
    out["fast_vs_physics_abs_err_p90_s"] = float(np.percentile(err, 90))
    out["fast_vs_physics_abs_err_max_s"] = float(err.max())
    out["fluency"] = {env.sessions[s].name: session_fluency(plays)
                      for s, plays in sorted(by_session.items())}
    out["real_time_factor"] = referee.sim_s / max(wall, 1e-9)
    return out


def real_time_factor(n_episodes: int, seed: int = 0) -> float:
    """Simulated / wall seconds of the referee over ``n_episodes`` test episodes, each with a
    random action at a random decision (reactive runs included; world builds included)."""
    from envs.packaging import PackagingEnv

    env = PackagingEnv(split="test")
    referee = PhysicsReferee()
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    for idx in rng.choice(len(env.episodes), size=n_episodes, replace=False):
        ep = env.episodes[int(idx)]
        i = int(rng.integers(ep.n_decisions))
        a = int(rng.integers(1, len(ACTION_NAMES)))
        referee.play(ep, env.sessions[ep.session], i, a)
    wall = time.perf_counter() - t0
    referee.close()
    return referee.sim_s / max(wall, 1e-9)


__all__ = ["PhysicsError", "PhysicsReferee", "evaluate_physics", "real_time_factor",
           "session_fluency"]

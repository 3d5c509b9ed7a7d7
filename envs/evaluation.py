"""Every score of a policy on the packaging task, in one place.

The fast mode scores the precomputed rewards of :mod:`envs.episodes` (:func:`evaluate_episodes`,
:func:`score_choices`); the physics mode replays each episode in the closed-loop cell
(:func:`evaluate_physics`). Both report the same keys through :func:`summarize`: the mean time
saved per phase, its 95% interval and the same per phase kind (docs/design.md §15).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hrc_sim.envs.episodes import Episode
from hrc_sim.envs.policies import POLICIES, run_episode
from hrc_sim.util.cli import progress_bar
from hrc_sim.util.stats import ci95
from hrc_sim.work.task import ACTION_NAMES, PHASES, WAIT, outcome


def summarize(rewards: Sequence[float], kinds: Sequence[str]) -> dict[str, Any]:
    """Mean, 95% confidence half-width (Student-t, :func:`hrc_sim.util.stats.ci95`) and the same
    per phase kind."""
    r = np.asarray(rewards, dtype=float)

    def stats(x: np.ndarray) -> dict[str, float]:
        return {"mean_reward_s": float(x.mean()) if x.size else 0.0, "ci95_s": ci95(x, 0.0),
                "episodes": int(x.size)}

    out = stats(r)
    k = np.asarray(kinds)
    out["by_phase"] = {kind: stats(r[k == kind]) for kind in PHASES if np.any(k == kind)}
    return out


def paired_margin(a: Sequence[float], b: Sequence[float]) -> dict[str, float]:
    """Mean of a - b over the same episodes, with its 95% half-width (Student-t)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return {"mean_s": float(d.mean()), "ci95_s": ci95(d, 0.0), "episodes": int(d.size)}


def pick_episodes(n_available: int, episodes: int | None, seed: int) -> np.ndarray:
    """Indices of the episodes to evaluate: all of them, or a seeded sample of ``episodes``."""
    if episodes is None or episodes == n_available:
        return np.arange(n_available)
    rng = np.random.default_rng(seed)
    return rng.choice(n_available, size=episodes, replace=episodes > n_available)


def evaluate_episodes(env: Any, policy: Callable, indices: np.ndarray,
                      seed: int = 0) -> dict[str, Any]:
    """Play ``policy(episode, decision, rng) -> action`` on the env's precomputed episodes."""
    rng = np.random.default_rng(seed)
    rewards, kinds, acted_at = [], [], []
    for idx in indices:
        ep = env.episodes[int(idx)]
        r, i, a = run_episode(ep, policy, rng)
        rewards.append(r)
        kinds.append(ep.kind)
        acted_at.append(float(ep.t_b[i]) if a != 0 else 0.0)
    out = summarize(rewards, kinds)
    out["mean_t_b_when_acting_s"] = float(np.mean([t for t in acted_at if t > 0] or [0.0]))
    return out


def reference_scores(episodes: Sequence[Episode], seed: int) -> dict[str, dict[str, Any]]:
    """:func:`summarize` of the reactive, random, oracle and best policies on ``episodes`` (each
    played with its own generator seeded ``seed``)."""
    kinds = [e.kind for e in episodes]
    out = {}
    for name in ("reactive", "random", "oracle", "best"):
        prng = np.random.default_rng(seed)
        out[name] = summarize([run_episode(e, POLICIES[name], prng)[0] for e in episodes], kinds)
    return out


COSTLY_ROWS = {("box", "wrong item"), ("bubble", "wrong item"), ("bubble", "lift the box"),
               ("wrap", "pick up an item")}
"""Reward-table rows of a wrong action: the robot must undo it (put the item back, put the box
down). The right item at the wrong position is counted apart (``wrong_position_rate``): it
still saves time, less the reroute; a lift in the box phase cannot start (no box yet) and is a
no-op, not a wrong action. Outside the box phase an item action goes to the box's known
position, so item k at L and at R are the same action there."""


def score_choices(episodes: Sequence[Episode],
                  choices: Sequence[tuple[int, int]]) -> dict[str, Any]:
    """Mean reward (with CI and per phase), acting, wrong-action and wrong-position rates (per
    episode) and mean t_b when acting, for one ``(decision index, action)`` per episode."""
    rewards = [float(ep.rewards[i, a]) for ep, (i, a) in zip(episodes, choices, strict=True)]
    out = summarize(rewards, [ep.kind for ep in episodes])
    acted = [(ep, i, a) for ep, (i, a) in zip(episodes, choices, strict=True) if a != WAIT]
    out["acting_rate"] = len(acted) / max(len(episodes), 1)
    rows = [outcome(ep.kind, ep.truth, a) for ep, _, a in acted]
    lifts_in_box = [ep.kind == "box" and ACTION_NAMES[a] == "lift" for ep, _, a in acted]
    out["wrong_action_rate"] = (sum((r.phase, r.robot) in COSTLY_ROWS and not no_op
                                    for r, no_op in zip(rows, lifts_in_box, strict=True))
                                / max(len(episodes), 1))
    out["wrong_position_rate"] = (sum(r.robot == "right item, wrong position" for r in rows)
                                  / max(len(episodes), 1))
    out["mean_t_b_when_acting_s"] = float(np.mean([ep.t_b[i] for ep, i, _ in acted])
                                          if acted else 0.0)
    out["rewards"] = rewards
    return out


def session_fluency(plays: Sequence[tuple[Episode, dict[str, Any]]]) -> dict[str, Any]:
    """Fluency metrics of one session's played episodes, with the policy and the reactive plan.

    See :func:`hrc_sim.closed_loop.fluency` for the task model and the definitions.
    """
    from hrc_sim.closed_loop import fluency

    ordered = sorted(plays, key=lambda p: p[0].phase_index)
    policy = [(ep.start_s, play["runs"][0]) for ep, play in ordered]
    reactive = [(ep.start_s, play["runs"][1]) for ep, play in ordered]
    return {"phases": [ep.phase_index for ep, _ in ordered],
            "saved_s": float(sum(play["saved_s"] for _, play in ordered)),
            "policy": fluency(policy), "reactive": fluency(reactive)}


REAL_TIME_FACTOR_COUNTS = (
    "simulated s / wall s of every physics run this evaluation played: each episode's policy "
    "run and, once per phase, its reactive run (the referee caches it), world builds included")
"""What ``real_time_factor`` of :func:`evaluate_physics` counts (written beside it)."""


def evaluate_physics(env: Any, policy: Callable, indices: np.ndarray,
                     seed: int = 0, safety: str = "pfl") -> dict[str, Any]:
    """Play ``policy(episode, decision, rng) -> action`` on ``env``'s episodes, judged in physics.

    Returns the keys of :func:`evaluate_episodes` (from the physics rewards) plus
    ``fast_mean_reward_s``, ``fast_vs_physics_abs_err_mean_s`` (and its median, p90, max),
    ``fluency`` per session (policy and reactive plan side by side), ``real_time_factor``, and
    ``safety``: the safety layer's mode (``layer``: ``pfl`` or ``off``), the robot-person
    separation and contact figures
    (:class:`hrc_sim.robot.safety.SafetyFigures`) of every episode's policy run and of
    its reactive run, and both summarized (:func:`~hrc_sim.robot.safety_summary.summarize_safety`).
    A progress bar (:func:`hrc_sim.util.cli.progress_bar`) counts the episodes, seconds each.
    """
    from hrc_sim.envs.physics import PhysicsReferee  # heavy: the MuJoCo cell with robot and human
    from hrc_sim.robot.safety_summary import summarize_safety

    referee = env.referee if getattr(env, "referee", None) is not None else PhysicsReferee(
        safety=safety)
    rng = np.random.default_rng(seed)
    physics, fast, kinds, acted_at, safety = [], [], [], [], []
    by_session: dict[int, list[tuple[Episode, dict[str, Any]]]] = {}
    t0 = time.perf_counter()
    bar = progress_bar(len(indices), "physics episodes", unit="episode", delay=0.0)
    for idx in indices:
        ep = env.episodes[int(idx)]
        _, i, a = run_episode(ep, policy, rng)
        play = referee.play(ep, env.sessions[ep.session], i, a)
        bar.update(1)
        physics.append(play["saved_s"])
        fast.append(play["fast_s"])
        kinds.append(ep.kind)
        acted_at.append(float(ep.t_b[i]) if a != WAIT else 0.0)
        proactive, reactive = play["runs"]
        safety.append({"episode": int(idx), "session": env.sessions[ep.session].name,
                       "phase": ep.kind, "action": play["action"],
                       "policy": proactive.safety.as_dict(), "reactive": reactive.safety.as_dict()})
        by_session.setdefault(ep.session, [])
        if all(e.phase_index != ep.phase_index for e, _ in by_session[ep.session]):
            by_session[ep.session].append((ep, play))
    bar.close()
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
    out["real_time_factor_counts"] = REAL_TIME_FACTOR_COUNTS
    out["safety"] = {"summary": {"policy": summarize_safety([e["policy"] for e in safety]),
                                 "reactive": summarize_safety([e["reactive"] for e in safety])},
                     "layer": referee.safety,
                     "episodes": safety}
    return out


__all__ = ["COSTLY_ROWS", "evaluate_episodes", "evaluate_physics", "paired_margin",
           "pick_episodes", "reference_scores", "score_choices",
           "session_fluency", "summarize"]

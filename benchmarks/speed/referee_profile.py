"""Where the physics referee's CPU time goes, warm: physics step, safety monitor, IK, the rest.

    python benchmarks/speed/referee_profile.py [--episodes 40,0,100] [--plays 2] [--sessions 200]
        [--safety pfl|off] [--out DIR] [--publish]
        [--timestep S] [--iterations N] [--solver newton|cg|pgs]

For each test episode index given, its session's world is built and the reactive runs of all of
its phases are played first (scene built, reactive runs cached); then ``--plays`` random
decisions and actions per phase are played three times, with the same results each time: first
(the skill contexts no earlier play used are planned), then counted and warm without counters in
turns, play by play, so that both see the same load (every plan cached, as in any long run; the
uncounted plays give the real-time factor and the share). In the counted pass each
part is wrapped in a ``time.thread_time`` counter, the CPU time of the thread that runs it (the
robot's program runs in a worker thread): ``mj_step``, ``SafetyMonitor.update``,
``SafetyLayer.rate`` (the safety layer, ``--safety pfl``, the default), ``Planner.plan`` (mink
IK) and ``ScenePlayer.kinematics`` (the person and the carried props, once per suit frame); the
rest is the executor, the substep and the thread hand-overs. Printed per simulated second, with the
real-time factor by process CPU time (target >= 40x warm on one core): the ``mj_step`` line
alone bounds what any change outside the physics can reach, and the ratio of the two (target: at
least 40% with the layer on) compares machines.

cProfile is not used because its per-call overhead inflates the Python parts several times over.
The counters cost something too: a clock read is a system call of about a microsecond, two per
counted call, three counted calls per physics step with the layer on. Their cost per call is
measured on an empty function (the CPU the process spends, and what the counter adds to the
part it counts) and printed apart; ``mj_step``'s bound is taken without its counter's cost.
The figures go to ``referee_profile.json`` in ``--out`` (``--publish``: ``benchmarks/results/``).

``--timestep``, ``--iterations`` and ``--solver`` profile a scene with other MuJoCo options
(benchmark only, see ``hrc_sim/app/physics_options.py``; default: the shipped scene).
"""

from __future__ import annotations

import argparse
import math
import time
import types
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

import hrc_sim.closed_loop.world as world_module
from hrc_sim.app import bench_outputs as O
from hrc_sim.app.physics_options import add_arguments, apply
from hrc_sim.envs.packaging import PackagingEnv
from hrc_sim.envs.physics import PhysicsReferee
from hrc_sim.human.playback import player
from hrc_sim.robot import guard, planner, safety

PARTS = ("mj_step", "safety monitor", "safety layer", "IK planning", "person + props")


class _Counters:
    """CPU seconds and calls per part, counted only while ``on``."""

    def __init__(self) -> None:
        self.cpu = dict.fromkeys(PARTS, 0.0)
        self.calls = dict.fromkeys(PARTS, 0)
        self.on = False

    def wrap(self, part: str, fn: Callable) -> Callable:
        clock = time.thread_time

        def counted(*args: Any, **kwargs: Any) -> Any:
            if not self.on:
                return fn(*args, **kwargs)
            self.calls[part] += 1
            t = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                self.cpu[part] += clock() - t
        return counted



def _counter_cost(n: int = 200_000) -> tuple[float, float]:
    """The counters' own cost per call: (the process CPU seconds a counted call of an empty
    function takes beyond the call itself, the seconds its counter adds to its part)."""
    c = _Counters()
    bare = lambda: None  # noqa: E731
    empty = c.wrap("mj_step", bare)
    c.on = True
    t0 = time.process_time()
    for _ in range(n):
        empty()
    spent = time.process_time() - t0
    t0 = time.process_time()
    for _ in range(n):
        bare()
    spent -= time.process_time() - t0
    return spent / n, c.cpu["mj_step"] / n


def _instrument(c: _Counters) -> Callable[[], None]:
    """Wrap the parts where the referee calls them (the world's ``mj_step`` only: the planner's
    and the retargeter's MuJoCo calls are not physics steps); returns what unwraps them."""
    counted = types.ModuleType("mujoco")  # the world module's ``mujoco`` with a counted mj_step
    counted.__dict__.update(mujoco.__dict__)
    counted.mj_step = c.wrap("mj_step", mujoco.mj_step)
    saved = [(world_module, "mujoco", world_module.mujoco)]
    parts = [(safety.SafetyMonitor, "update", "safety monitor"),
             (guard.SafetyLayer, "rate", "safety layer"), (planner.Planner, "plan", "IK planning"),
             (player.ScenePlayer, "kinematics", "person + props")]
    world_module.mujoco = counted
    for owner, name, part in parts:
        saved.append((owner, name, getattr(owner, name)))
        setattr(owner, name, c.wrap(part, getattr(owner, name)))

    def restore() -> None:
        for owner, name, fn in saved:
            setattr(owner, name, fn)
    return restore


def _play(referee: PhysicsReferee, env: PackagingEnv, s: int, job: tuple) -> tuple[float, float,
                                                                                     float]:
    """Play one job of session ``s``: (simulated s, process CPU s, its saved_s)."""
    e, i, a = job
    s0, c0 = referee.sim_s, time.process_time()
    saved = referee.play(e, env.sessions[s], i, a)["saved_s"]
    return referee.sim_s - s0, time.process_time() - c0, saved


def profile(episodes: list[int], plays: int, seed: int = 0, sessions: int = 200,
            layer: str = "pfl") -> dict[str, Any]:
    """Play the plays three times and return the CPU per part (see the module docstring)."""
    c = _Counters()
    env = PackagingEnv(split="test", sessions=sessions)
    referee = PhysicsReferee(safety=layer)
    todo = []
    try:
        for index in episodes:
            s = env.episodes[index].session
            mine = [e for e in env.episodes if e.session == s]
            for e in mine:
                referee.reactive(e, env.sessions[s])
            rng = np.random.default_rng(seed)
            todo += [(s, (e, int(rng.integers(e.n_decisions)), int(rng.integers(1, 6))))
                     for e in mine for _ in range(plays)]
        first = [_play(referee, env, s, job) for s, job in todo]  # new contexts are planned
        again, bare = [], []
        for s, job in todo:  # counted and bare in turns, so that both see the same load
            restore = _instrument(c)
            c.on = True
            try:
                again.append(_play(referee, env, s, job))
            finally:
                c.on = False
                restore()
            bare.append(_play(referee, env, s, job))
    finally:
        referee.close()
    for runs in (again, bare):
        if [x[2] for x in runs] != [x[2] for x in first] or not all(
                math.isclose(a[0], b[0], rel_tol=1e-6) for a, b in zip(first, runs, strict=True)):
            raise RuntimeError("the plays did not repeat exactly: the passes do not compare")
    sim, first_cpu, _ = (sum(x) for x in zip(*first, strict=True))
    again, bare = (tuple(sum(x) for x in zip(*runs, strict=True)) for runs in (again, bare))
    counted_cpu, cpu = again[1], bare[1]
    parts = {k: v / sim * 1e3 for k, v in c.cpu.items()}
    parts["rest"] = (counted_cpu - sum(c.cpu.values())) / sim * 1e3
    per_call, in_part = _counter_cost()
    counters = sum(c.calls.values()) * per_call
    mj_step = c.cpu["mj_step"] - c.calls["mj_step"] * in_part  # without its counter's cost
    return {"episodes": episodes, "plays_per_phase": plays, "sim_s": sim, "cpu_s": cpu,
            "real_time_factor_cpu": sim / cpu, "mj_step_cpu_s": mj_step,
            "mj_step_bound": sim / mj_step, "share_of_bound": mj_step / cpu, "safety": layer,
            "first_plays": {"cpu_s": first_cpu, "real_time_factor_cpu": sim / first_cpu,
                            "share_of_bound": mj_step / first_cpu},
            "cpu_ms_per_sim_s": parts, "counted_calls": c.calls,
            "counters": {"cpu_s": counted_cpu, "us_per_call": per_call * 1e6,
                         "us_in_part_per_call": in_part * 1e6,
                         "cpu_ms_per_sim_s": counters / sim * 1e3}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", default="40,0,100",
                        help="test episode indices whose sessions are played (comma-separated)")
    parser.add_argument("--plays", type=int, default=2, help="random plays per phase")
    parser.add_argument("--sessions", type=int, default=200,
                        help="sessions of the default synthetic data set (its test split is "
                             "played; default: the 200 every figure uses)")
    O.add_arguments(parser, "referee_profile", what="referee_profile.json")
    add_arguments(parser)
    args = parser.parse_args()
    dest = O.outputs(args)
    options = apply(args)
    res = profile([int(x) for x in args.episodes.split(",")], args.plays,
                  sessions=args.sessions, layer=args.safety)
    counted = res["counters"]
    parts = res["cpu_ms_per_sim_s"]
    total = sum(parts.values())
    print(f"{res['sim_s']:.1f} s simulated, each play three times (safety {args.safety}):")
    print(f"  first: {res['first_plays']['cpu_s']:.2f} CPU s, "
          f"{res['first_plays']['real_time_factor_cpu']:.1f}x real time by CPU (new skill "
          f"contexts planned)")
    print(f"  counted, {counted['cpu_s']:.2f} CPU s (the counters cost "
          f"{counted['us_per_call']:.2f} us per call, "
          f"{counted['cpu_ms_per_sim_s']:.1f} ms per simulated s):")
    for k, v in parts.items():
        print(f"    {k:15s} {v:5.1f} ms CPU per simulated s ({v / total:4.0%})")
    print(f"  warm, uncounted: {res['cpu_s']:.2f} CPU s, {res['real_time_factor_cpu']:.1f}x "
          f"real time by CPU (target >= 40)")
    print(f"mj_step alone allows {res['mj_step_bound']:.1f}x: the warm referee runs at "
          f"{res['share_of_bound']:.1%} of it, the first plays at "
          f"{res['first_plays']['share_of_bound']:.1%} (target >= 40%)")
    dest.write_json("referee_profile.json", {**res, "physics_options": options})
    print(dest.describe())


if __name__ == "__main__":
    main()

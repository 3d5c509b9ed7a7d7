"""Physics trials across workers: local processes or Ray tasks, the results as the serial run's.

:func:`run_trials` splits the trials into one shard per worker, a key's trials (a session's)
kept together so that each worker's referee builds a session's world once and plays its
reactive runs once; each worker opens its player once, plays its shard with one BLAS/torch
thread and sends back the results, which come back in the trials' order: the same numbers as
one process playing them in turn. :class:`PhysicsTrials` plays ``(safety, episode, decision,
action)`` with a :class:`~hrc_sim.envs.physics.PhysicsReferee` per safety mode;
:class:`PlayedReferee` answers a scorer from such plays. docs/design.md §13, "Trial pool".
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from hrc_sim.app.executors import EXECUTORS, check_executor, one_thread_env, run_calls
from hrc_sim.envs.physics import PhysicsError

PHYSICS_OPTIONS = ("timestep", "iterations", "solver")


class Player(Protocol):
    """What a worker holds: ``play`` one trial, ``report`` its counters (numbers, summed over
    the workers), ``close`` at the end."""

    def play(self, item: Any) -> Any: ...

    def report(self) -> dict[str, float]: ...

    def close(self) -> None: ...


@dataclass
class PoolRun:
    """A pool's results, in the trials' order (a caught error in place of a failed trial's
    result), the workers' reports summed, and how it ran."""

    results: list[Any]
    report: dict[str, float]
    executor: str
    workers: int
    wall_s: float
    shards: list[dict[str, Any]] = field(default_factory=list)


def shards(keys: Sequence[Hashable], workers: int) -> list[list[int]]:
    """Trial indices split into at most ``workers`` shards, each key's trials in one shard (the
    largest keys placed first, each on the shard with the fewest trials), in the trials' order
    within a key."""
    groups: dict[Hashable, list[int]] = {}
    for i, k in enumerate(keys):
        groups.setdefault(k, []).append(i)
    out: list[list[int]] = [[] for _ in range(max(1, workers))]
    for members in sorted(groups.values(), key=len, reverse=True):
        min(out, key=len).extend(members)
    return [s for s in out if s]


_WORKER: dict[str, Any] = {}
"""Set in a worker process: ``options``, the physics options its scenes were given."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The pool's flags: ``--executor``, ``--workers``, ``--address``."""
    g = parser.add_argument_group("workers (docs/design.md §13, Trial pool)")
    g.add_argument("--executor", choices=EXECUTORS, default="process",
                   help="process: local worker processes (default); ray: Ray tasks")
    g.add_argument("--workers", type=int, default=1,
                   help="parallel workers, the trials split by session (default 1: this "
                        "process plays them in turn)")
    g.add_argument("--address", default=None,
                   help="a Ray cluster's address, HOST:PORT (--executor ray; default: a local "
                        "Ray instance)")


def check_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse ``--workers`` below 1 and ``--address`` without ``--executor ray``."""
    if args.workers < 1:
        parser.error(f"--workers {args.workers}: expected >= 1")
    if args.address is not None and args.executor != "ray":
        parser.error("--address needs --executor ray")


def _one_thread() -> None:
    """A worker of one CPU: torch on one thread (the BLAS variables come with the process)."""
    _WORKER.setdefault("options", {})
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


def play_shard(open_player: Callable[[], Player], items: Sequence[Any],
               catch: tuple[type[BaseException], ...] = (),
               on_result: Callable[[int, Any], None] | None = None,
               worker: bool = True) -> dict[str, Any]:
    """Open a player, play ``items`` in turn (an error of ``catch`` becomes that trial's result),
    close it; returns the results, its report and the shard's timings."""
    if worker:
        _one_thread()
    t0 = time.perf_counter()
    player = open_player()
    t1, c1 = time.perf_counter(), time.process_time()
    results = []
    try:
        for k, item in enumerate(items):
            try:
                results.append(player.play(item))
            except catch as exc:
                results.append(exc)
            if on_result is not None:
                on_result(k, results[-1])
    finally:
        player.close()
    report = dict(player.report())
    report["play_cpu_s"] = time.process_time() - c1
    return {"results": results, "report": report,
            "timing": {"trials": len(items), "open_s": t1 - t0,
                       "play_wall_s": time.perf_counter() - t1,
                       "play_cpu_s": report["play_cpu_s"]}}


def run_trials(open_player: Callable[[], Player], items: Sequence[Any], keys: Sequence[Hashable],
               workers: int = 1, executor: str = "process", address: str | None = None,
               on_result: Callable[[int, Any], None] | None = None,
               catch: tuple[type[BaseException], ...] = ()) -> PoolRun:
    """Play every item, sharded by ``keys`` over ``workers`` (see the module docstring).

    ``workers=1`` with the process executor plays in this process, in the items' order. Else
    each shard is one call of the executor (``address``: a Ray cluster's; None starts a local
    instance). ``on_result(index, result)`` runs in the driver in the items' order, as soon as
    every earlier result is in. An error outside ``catch`` (a worker's crash included) ends the
    pool and is raised here.
    """
    check_executor(executor)
    if workers < 1:
        raise ValueError(f"workers {workers}: expected >= 1")
    if len(keys) != len(items):
        raise ValueError(f"{len(items)} trials but {len(keys)} keys")
    t0 = time.perf_counter()
    if workers == 1 and executor == "process":
        shard = play_shard(open_player, items, catch, on_result, worker=False)
        return PoolRun(shard["results"], shard["report"], executor, 1,
                       time.perf_counter() - t0, [shard["timing"]])
    parts = shards(keys, workers)
    results: list[Any] = [None] * len(items)
    have = [False] * len(items)
    reports: list[dict[str, float]] = []
    timings: list[dict[str, Any]] = [{} for _ in parts]
    nxt = 0

    def on_done(s: int, shard: Any, exc: BaseException | None) -> None:
        nonlocal nxt
        if exc is not None:
            raise RuntimeError(f"trial pool: worker {s} failed: "
                               f"{type(exc).__name__}: {exc}".splitlines()[0]) from exc
        for i, r in zip(parts[s], shard["results"], strict=True):
            results[i], have[i] = r, True
        reports.append(shard["report"])
        timings[s] = shard["timing"]
        while nxt < len(items) and have[nxt]:
            if on_result is not None:
                on_result(nxt, results[nxt])
            nxt += 1

    calls = [(play_shard, (open_player, [items[i] for i in p], catch)) for p in parts]
    with one_thread_env(executor == "process"):
        run_calls(calls, executor, len(parts), on_done, address)
    report: dict[str, float] = {}
    for r in reports:
        for k, v in r.items():
            report[k] = report.get(k, 0.0) + v
    return PoolRun(results, report, executor, len(parts), time.perf_counter() - t0, timings)


@dataclass(frozen=True)
class PhysicsTrials:
    """Opens a :class:`PhysicsPlayer` in a worker: the env of ``env_kwargs`` (split ``test``
    unless given), the physics options of :mod:`hrc_sim.app.physics_options` (``{}``: the
    shipped scene; applied in a worker process, the driver applies its own) and ``hooks``
    (``start()`` where the trials are played, ``report()`` merged in)."""

    env_kwargs: dict[str, Any]
    options: dict[str, Any] = field(default_factory=dict)
    hooks: Any = None

    def __call__(self) -> PhysicsPlayer:
        return PhysicsPlayer(self)


class PhysicsPlayer:
    """Plays ``(safety, episode index, decision, action)`` with one referee per safety mode;
    returns :meth:`PhysicsReferee.play`'s dict."""

    def __init__(self, spec: PhysicsTrials, env: Any = None) -> None:
        from hrc_sim.envs.packaging import PackagingEnv

        if "options" in _WORKER and spec.options != _WORKER["options"]:
            from hrc_sim.app.physics_options import apply

            if _WORKER["options"]:
                raise RuntimeError(f"a worker with physics options {_WORKER['options']} "
                                   f"asked for {spec.options}")
            apply(argparse.Namespace(**{k: spec.options.get(k) for k in PHYSICS_OPTIONS}))
            _WORKER["options"] = dict(spec.options)
        self.env = env if env is not None else PackagingEnv(**{"split": "test",
                                                               **spec.env_kwargs})
        self.hooks = spec.hooks
        if self.hooks is not None:
            self.hooks.start()
        self.referees: dict[str, Any] = {}

    def play(self, item: tuple[str, int, int, int]) -> dict[str, Any]:
        from hrc_sim.envs.physics import PhysicsReferee

        safety, idx, i, a = item
        if safety not in self.referees:
            self.referees[safety] = PhysicsReferee(safety=safety)
        ep = self.env.episodes[idx]
        return self.referees[safety].play(ep, self.env.sessions[ep.session], i, a)

    def report(self) -> dict[str, float]:
        refs = self.referees.values()
        out = {"sim_s": sum(r.sim_s for r in refs), "wall_s": sum(r.wall_s for r in refs),
               "cpu_s": sum(r.cpu_s for r in refs)}
        for mode, r in self.referees.items():
            out[f"sim_s:{mode}"] = r.sim_s
        if self.hooks is not None:
            out.update(self.hooks.report())
        return out

    def close(self) -> None:
        for r in self.referees.values():
            r.close()


def play_physics(env: Any, trials: Sequence[tuple[str, int, int, int]], spec: PhysicsTrials,
                 workers: int = 1, executor: str = "process", address: str | None = None,
                 on_result: Callable[[int, Any], None] | None = None) -> PoolRun:
    """:func:`run_trials` of physics trials on ``env``'s episodes, sharded by session; a
    :class:`PhysicsError` is the failed trial's result. ``env`` is the driver's env of ``spec``
    (the shard keys; played on in this process when it plays the trials itself)."""
    keys = [env.episodes[idx].session for _, idx, _, _ in trials]
    here = workers == 1 and executor == "process"
    return run_trials(functools.partial(PhysicsPlayer, spec, env) if here else spec, trials,
                      keys, workers, executor, address, on_result, catch=(PhysicsError,))


class PlayedReferee:
    """Stands in for a :class:`~hrc_sim.envs.physics.PhysicsReferee` of one safety mode whose
    plays were made elsewhere (by :func:`play_physics`): ``play`` returns the play of the same
    episode, decision and action, or raises the error it failed with."""

    def __init__(self, env: Any, safety: str, trials: Sequence[tuple[str, int, int, int]],
                 results: Sequence[Any], sim_s: float = 0.0) -> None:
        self.safety, self.sim_s, self.wall_s, self.cpu_s = safety, sim_s, 0.0, 0.0
        self._plays = {}
        for (mode, idx, i, a), r in zip(trials, results, strict=True):
            if mode == safety:
                ep = env.episodes[idx]
                self._plays[(ep.session, ep.phase_index, i, a)] = r

    def play(self, ep: Any, session: Any, i: int, action: int) -> dict[str, Any]:
        key = (ep.session, ep.phase_index, int(i), int(action))
        if key not in self._plays:
            raise KeyError(f"no play of session {session.name}, phase {ep.phase_index}, "
                           f"decision {i}, action {action} (the policy chose otherwise than "
                           "when the trials were picked)")
        r = self._plays[key]
        if isinstance(r, BaseException):
            raise r
        return r

    def close(self) -> None:
        """Nothing to end: the worlds were in the workers."""


__all__ = ["PhysicsPlayer", "PhysicsTrials", "PlayedReferee", "Player", "PoolRun",
           "add_arguments", "check_arguments", "play_physics", "play_shard", "run_trials",
           "shards"]

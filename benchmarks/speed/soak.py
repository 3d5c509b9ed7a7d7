"""Soak test: many env episodes under random policies; no NaN, no warning, memory flat.

    python benchmarks/speed/soak.py [--fast-episodes 100000] [--physics-episodes 1000]
                              [--workers 2] [--order sessions|uniform]
                              [--sessions 200 | --data DIR] [--seed 0] [--out DIR] [--publish]

Fast mode (precomputed episodes) and physics mode (the closed-loop referee of
:mod:`envs.physics`) each play their episodes with a random policy: at every decision, wait with
probability ``p`` and otherwise take a uniformly random action, ``p`` itself drawn per episode
from [0, 1] so that early, late and never-acting episodes all occur. Every observation, reward
and numeric ``info`` entry must be finite; every Python warning (``warnings``) and every MuJoCo
warning (the C library's warning callback, which otherwise only prints) is counted and must be
zero.

Physics mode runs over every session of the data set (split ``all``): first the retarget cache
is filled (:func:`hrc_sim.human.playback.prepare.prepare_sessions`, ``--workers`` processes;
reported
apart as ``retarget_fill``: cold when it had to retarget, else a check of the hashes), then
``--workers`` processes play the episodes. ``--order sessions`` (default) draws the episodes
session by session (each session gets ``episodes / sessions`` of them, phases and decisions at
random) and gives worker ``k`` the sessions ``k, k + workers, ...``, so each session's scene is
built once, as an evaluation over the data set runs; ``--order uniform`` draws each episode
uniformly from all of them (nearly every episode then builds a new scene). The rate is reported
per wall second and per CPU second of the workers: the CPU figure is what the same cores give
when nothing else runs on them, and the projection for ``--project`` episodes (default 1,000)
uses it, labelled as a projection.

Memory: each worker's resident set size (``VmRSS``, ``/proc/self/status``) after its env is
built, after the first 10% of its episodes (warm-up: caches and scenes warm) and at every 10%
after. "Flat" means the RSS at the end and at every sample after the warm-up is within
``--max-growth`` (default 10%) of the warm-up value (both are reported: the end alone would pass
a worker whose RSS rose and fell back). Each worker pins glibc's mmap threshold first
(:mod:`hrc_sim.util.memory`), as ``evaluate --mode physics`` does. Exit status 1 when any check
fails, so the script can gate a release. The results go to ``soak.json`` in ``--out``
(``--publish``: ``benchmarks/results/soak.json``).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import signal
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from hrc_sim import envs  # noqa: F401  (registers hrc_sim/Packaging-v0)
from hrc_sim.app import bench_outputs as O
from hrc_sim.envs.packaging import PackagingEnv
from hrc_sim.util.memory import pin_mmap_threshold


def memory_mb() -> dict[str, float]:
    """VmRSS and VmHWM of this process in MiB (Linux ``/proc/self/status``)."""
    out: dict[str, float] = {}
    for line in Path("/proc/self/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            out[key] = int(value.split()[0]) / 1024.0
    return out


def _finite(value: Any) -> bool:
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_finite(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind not in "fc" or bool(np.isfinite(value).all())
    if isinstance(value, float):
        return math.isfinite(value)
    return True


class MujocoWarnings:
    """Counts MuJoCo's C-level warnings while active (they would otherwise only be printed)."""

    def __init__(self) -> None:
        self.messages: list[str] = []
        self._old = None

    def __enter__(self) -> MujocoWarnings:
        self._old = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(lambda msg: self.messages.append(str(msg)))
        return self

    def __exit__(self, *exc) -> None:
        mujoco.set_mju_user_warning(self._old)


def _max_growth(rss: list[tuple[int, float]], warmup: int, warm: float | None) -> float | None:
    """The largest RSS sample after the warm-up sample, relative to it (None before warm-up):
    flat means every later sample is within the limit, not only the last one."""
    later = [v for k, v in rss if k > warmup]
    if not warm or not later:
        return None if not warm else 0.0
    return round((max(later) - warm) / warm, 4)


def soak(env: PackagingEnv, episodes: int | list[int], seed: int, label: str,
         progress: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Play random-policy episodes (a count: drawn by the env; a list: these episode indices);
    the counts, the memory and the speed. ``progress`` (if given) gets the same figures for the
    episodes done so far after every episode, so that a stopped run can report them."""
    rng = np.random.default_rng(seed)
    order = list(episodes) if isinstance(episodes, list) else None
    n = len(order) if order is not None else int(episodes)
    n_actions = env.action_space.n
    bad: list[str] = []
    steps = 0
    rewards = np.empty(n)
    mem: dict[str, Any] = {"start": memory_mb()}
    rss: list[tuple[int, float]] = []
    tenth = max(1, n // 10)
    t0, c0 = time.perf_counter(), time.process_time()

    def figures(done: int) -> dict[str, Any]:
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        end = memory_mb()
        warm = mem.get("warm", {}).get("VmRSS")
        return {"episodes": done, "planned": n, "steps": steps, "wall_s": round(wall, 2),
                "cpu_s": round(cpu, 2), "episodes_per_s": round(done / max(wall, 1e-9), 3),
                "episodes_per_cpu_s": round(done / max(cpu, 1e-9), 3),
                "mean_reward_s": float(rewards[:done].mean()) if done else math.nan,
                "nonfinite": list(bad),
                "python_warnings": sorted({f"{w.category.__name__}: {w.message}"
                                           for w in py_warn}),
                "mujoco_warnings": sorted(set(mj_warn.messages))[:20],
                "memory_mib": {**mem, "end": end}, "rss_mib": list(rss),
                "rss_growth_after_warmup": (round((end["VmRSS"] - warm) / warm, 4)
                                            if warm else None),
                "rss_max_growth_after_warmup": _max_growth(rss, tenth, warm)}

    with warnings.catch_warnings(record=True) as py_warn, MujocoWarnings() as mj_warn:
        warnings.simplefilter("always")
        for k in range(n):
            options = {"episode": order[k]} if order is not None else None
            obs, info = env.reset(seed=int(rng.integers(2**31)) if k == 0 else None,
                                  options=options)
            p_wait = rng.random()
            done = False
            while not done:
                if not (_finite(obs) and _finite(info)) and len(bad) < 20:
                    bad.append(f"episode {k}: non-finite observation or info")
                action = 0 if rng.random() < p_wait else int(rng.integers(n_actions))
                obs, reward, terminated, truncated, info = env.step(action)
                steps += 1
                done = terminated or truncated
            if not (math.isfinite(reward) and _finite(obs) and _finite(info)) and len(bad) < 20:
                bad.append(f"episode {k}: non-finite reward {reward!r} or final obs/info")
            rewards[k] = reward
            if k + 1 == tenth:
                mem["warm"] = memory_mb()
            if (k + 1) % tenth == 0 or k + 1 == n:
                rss.append((k + 1, memory_mb()["VmRSS"]))
                print(f"  {label}: {k + 1}/{n} episodes, RSS {rss[-1][1]:.0f} MiB, "
                      f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
            if progress is not None:
                progress(figures(k + 1))
        return figures(n)


def session_order(env: PackagingEnv, episodes: int, workers: int,
                  seed: int) -> list[list[int]]:
    """Episode indices per worker, session by session (see the module docstring)."""
    rng = np.random.default_rng(seed)
    by_session: dict[int, list[int]] = {}
    for i, ep in enumerate(env.episodes):
        by_session.setdefault(ep.session, []).append(i)
    sessions = sorted(by_session)
    share = np.full(len(sessions), episodes // len(sessions))
    share[rng.choice(len(sessions), episodes % len(sessions), replace=False)] += 1
    out: list[list[int]] = [[] for _ in range(workers)]
    for j, (s, k) in enumerate(zip(sessions, share, strict=True)):
        out[j % workers].extend(int(i) for i in rng.choice(by_session[s], k))
    return out


def physics_worker(args: tuple[dict, int | list[int], int, str, str | None]) -> dict[str, Any]:
    """One worker process of the physics soak; with a progress file it rewrites that file
    (atomically) after every episode."""
    kw, episodes, seed, label, progress_file = args
    pin_mmap_threshold()  # as `evaluate --mode physics` does; see hrc_sim.util.memory
    env = PackagingEnv(mode="physics", **kw)
    referee = env.referee

    def with_referee(r: dict[str, Any]) -> dict[str, Any]:
        return {**r, "sim_s": round(referee.sim_s, 1), "referee_wall_s": round(referee.wall_s, 1),
                "referee_cpu_s": round(referee.cpu_s, 1)}

    def progress(r: dict[str, Any]) -> None:
        from hrc_sim.util.atomic import write_json_atomic

        write_json_atomic(Path(progress_file), with_referee(r))

    try:
        return with_referee(soak(env, episodes, seed, label,
                                 progress if progress_file else None))
    finally:
        referee.close()


def _combine(workers: list[dict[str, Any]], wall: float, sessions: int,
             args: argparse.Namespace, partial: bool) -> dict[str, Any]:
    """The workers' figures summed up (for a partial run: the episodes they completed)."""
    n = sum(w["episodes"] for w in workers)
    cpu = sum(w["cpu_s"] for w in workers)
    sim = sum(w.get("sim_s", 0.0) for w in workers)
    per_cpu = cpu / max(n, 1)
    growth = [w["rss_growth_after_warmup"] for w in workers
              if w["rss_growth_after_warmup"] is not None]
    peak = [w["rss_max_growth_after_warmup"] for w in workers
            if w.get("rss_max_growth_after_warmup") is not None]
    return {
        "episodes": n, "planned": sum(w["planned"] for w in workers), "partial": partial,
        "sessions": sessions, "workers": workers, "wall_s": round(wall, 1),
        "cpu_s": round(cpu, 1), "episodes_per_s": round(n / max(wall, 1e-9), 3),
        "episodes_per_cpu_s": round(n / max(cpu, 1e-9), 4),
        "cpu_s_per_episode": round(per_cpu, 3), "sim_s": round(sim, 1),
        "real_time_factor_cpu": round(sim / max(cpu, 1e-9), 2),
        "projection": {"episodes": args.project, "cores": args.workers,
                       "wall_min_if_cores_free": round(args.project * per_cpu
                                                       / args.workers / 60, 1),
                       "wall_min_at_measured_rate": round(args.project / max(n / wall, 1e-9)
                                                          / 60, 1)},
        "nonfinite": [x for w in workers for x in w["nonfinite"]],
        "python_warnings": sorted({x for w in workers for x in w["python_warnings"]}),
        "mujoco_warnings": sorted({x for w in workers for x in w["mujoco_warnings"]}),
        "rss_growth_after_warmup": max(growth) if growth else None,
        "rss_max_growth_after_warmup": max(peak) if peak else None}


def physics_soak(args: argparse.Namespace, kw: dict) -> dict[str, Any]:
    """Fill the retarget cache, then play the physics episodes in ``--workers`` processes.

    Each worker rewrites a progress file after every episode; when the run is stopped (SIGTERM,
    SIGINT/Ctrl-C, or ``--max-wall-s`` reached) the workers are terminated and the episodes
    they completed are reported, marked ``partial``.
    """
    from hrc_sim.human.playback.prepare import prepare_sessions

    probe = PackagingEnv(mode="fast", **kw)
    bvhs = [s.path for s in probe.sessions]
    fill = prepare_sessions(bvhs, jobs=args.workers, progress=False)
    out: dict[str, Any] = {"retarget_fill": {**vars(fill), "summary": fill.summary(),
                                             "cold": fill.computed > 0}}
    print(fill.summary(), file=sys.stderr, flush=True)
    if args.order == "sessions":
        plans = session_order(probe, args.physics_episodes, args.workers, args.seed)
    else:
        share = [args.physics_episodes // args.workers] * args.workers
        share[0] += args.physics_episodes % args.workers
        plans = share
    with tempfile.TemporaryDirectory(prefix="soak-") as tmp:
        files = [str(Path(tmp) / f"worker{k}.json") for k in range(len(plans))]
        jobs = [(kw, plan, args.seed + 1 + k, f"physics[{k}]", files[k])
                for k, plan in enumerate(plans)]
        t0 = time.perf_counter()
        deadline = math.inf if args.max_wall_s is None else t0 + args.max_wall_s
        pool = mp.get_context("spawn").Pool(args.workers)
        stopped = None
        try:
            pending = pool.map_async(physics_worker, jobs, chunksize=1)
            while not pending.ready() and time.perf_counter() < deadline:
                pending.wait(min(5.0, max(0.0, deadline - time.perf_counter())))
            if pending.ready():
                workers = pending.get()
            else:
                stopped = f"--max-wall-s {args.max_wall_s:g} reached"
        except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM turned into it (main)
            stopped = str(exc) or "interrupted"
        finally:
            if stopped is not None:
                pool.terminate()
            else:
                pool.close()
            pool.join()
        wall = time.perf_counter() - t0
        if stopped is not None:
            print(f"physics soak stopped ({stopped}): reporting the completed episodes",
                  file=sys.stderr, flush=True)
            workers = [json.loads(Path(f).read_text()) for f in files if Path(f).is_file()]
    out["physics"] = _combine(workers, wall, len(bvhs), args, partial=stopped is not None)
    if stopped is not None:
        out["physics"]["stopped"] = stopped
    return out


def _report(mode: str, r: dict[str, Any], max_growth: float) -> bool:
    growth = r["rss_growth_after_warmup"]
    peak = r.get("rss_max_growth_after_warmup")
    fine = (not r["nonfinite"] and not r["python_warnings"] and not r["mujoco_warnings"]
            and growth is not None and growth <= max_growth and not r.get("partial")
            and (peak is None or peak <= max_growth))
    part = f" (PARTIAL: {r['episodes']} of {r['planned']} planned; {r['stopped']})" \
        if r.get("partial") else ""
    print(f"{mode}: {'OK' if fine else 'FAILED'}{part}: {r['episodes']} episodes in "
          f"{r['wall_s']:.1f} s ({r['episodes_per_s']:.2f} episodes/s); non-finite "
          f"{len(r['nonfinite'])}, Python warnings {len(r['python_warnings'])}, MuJoCo warnings "
          f"{len(r['mujoco_warnings'])}; RSS growth after warm-up "
          + (f"{100 * growth:+.1f}% at the end, {100 * peak:+.1f}% at the largest sample"
             if growth is not None and peak is not None else
             f"{100 * growth:+.1f}%" if growth is not None else "n/a (stopped before warm-up)")
          + f" (limit {100 * max_growth:.0f}%)")
    for w in r.get("workers", [r]):
        m = w["memory_mib"]
        warm = f"{m['warm']['VmRSS']:.0f}" if "warm" in m else "-"
        print(f"  RSS {m['start']['VmRSS']:.0f} -> {warm} (10%) -> "
              f"{m['end']['VmRSS']:.0f} MiB, peak {m['end']['VmHWM']:.0f} MiB; every 10%: "
              f"{' '.join(f'{v:.0f}' for _, v in w['rss_mib'])}; {w['episodes']} episodes, "
              f"{w['cpu_s']:.0f} CPU s")
    if "projection" in r:
        p = r["projection"]
        print(f"  {r['cpu_s_per_episode']:.2f} CPU s per episode ({r['episodes_per_cpu_s']:.3f} "
              f"episodes per CPU s; referee {r['real_time_factor_cpu']:.1f}x real time by CPU) "
              f"-> PROJECTION for {p['episodes']} episodes on {p['cores']} cores: "
              f"{p['wall_min_if_cores_free']} min with the cores free, "
              f"{p['wall_min_at_measured_rate']} min at this run's rate")
    for line in r["nonfinite"] + r["python_warnings"] + r["mujoco_warnings"]:
        print(f"  {line}")
    return fine


def _stop(signum: int, frame: Any) -> None:
    """SIGTERM: stop like Ctrl-C (the physics soak reports what it completed)."""
    raise KeyboardInterrupt(f"stopped by {signal.Signals(signum).name}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fast-episodes", type=int, default=100_000)
    parser.add_argument("--physics-episodes", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2, help="physics worker processes")
    parser.add_argument("--order", choices=("sessions", "uniform"), default="sessions")
    parser.add_argument("--project", type=int, default=1000,
                        help="episodes to project the physics time for")
    parser.add_argument("--sessions", type=int, default=200,
                        help="sessions of the default synthetic data set")
    parser.add_argument("--data", default=None, help="a folder of session_*.bvh/.json instead")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-growth", type=float, default=0.10,
                        help="allowed RSS growth after warm-up (fraction)")
    parser.add_argument("--max-wall-s", type=float, default=None,
                        help="stop the physics soak after this many seconds and report the "
                             "episodes completed (also on SIGTERM/SIGINT)")
    O.add_arguments(parser, "soak", what="soak.json")
    args = parser.parse_args()
    dest = O.outputs(args)
    signal.signal(signal.SIGTERM, _stop)
    results: dict[str, Any] = {"args": {k: str(v) for k, v in vars(args).items()
                                        if k not in ("out", "publish", O.PAGE_KEY)}}
    ok = True
    if args.fast_episodes:
        kw = dict(reward="timing", split="train", data=args.data, sessions=args.sessions)
        results["fast"] = soak(PackagingEnv(mode="fast", **kw), args.fast_episodes, args.seed,
                               "fast")
        ok &= _report("fast", results["fast"], args.max_growth)
    if args.physics_episodes:
        kw = dict(reward="timing", split="all", data=args.data, sessions=args.sessions)
        results.update(physics_soak(args, kw))
        print(results["retarget_fill"]["summary"])
        ok &= _report("physics", results["physics"], args.max_growth)
    dest.write_json("soak.json", results)
    print(dest.describe())
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

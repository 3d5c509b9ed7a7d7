"""Soak test: many env episodes under random policies; no NaN, no warning, memory flat.

    python benchmarks/soak.py [--fast-episodes 100000] [--physics-episodes 1000]
                              [--sessions 200 | --data DIR] [--seed 0] [--out soak.json]

Fast mode (precomputed episodes) and physics mode (the closed-loop referee of
:mod:`envs.physics`; skipped with a note when that module is not installed) each play their
episodes with a random policy: at every decision, wait with probability ``p`` and otherwise take
a uniformly random action, ``p`` itself drawn per episode from [0, 1] so that early, late and
never-acting episodes all occur. Every observation, reward and numeric ``info`` entry must be
finite; every Python warning (``warnings``) and every MuJoCo warning (the C library's warning
callback, which otherwise only prints) is counted and must be zero.

Memory: the resident set size (``VmRSS``) and its peak (``VmHWM``) from ``/proc/self/status``,
after the env is built, after the first 10% of the episodes (caches warm) and at the end. "Flat"
means the RSS grew by less than ``--max-growth-mb`` (default 20 MB) from the 10% mark to the end.
Exit status 1 when any check fails, so the script can gate a release.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import envs  # noqa: F401  (registers hrc_sim/Packaging-v0)
from envs.packaging import PackagingEnv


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


def soak(env: PackagingEnv, episodes: int, seed: int, label: str) -> dict[str, Any]:
    """Play ``episodes`` random-policy episodes; the counts, the memory and the speed."""
    rng = np.random.default_rng(seed)
    n_actions = env.action_space.n
    bad: list[str] = []
    steps = 0
    rewards = np.empty(episodes)
    mem = {"start": memory_mb()}
    warm_at = max(1, episodes // 10)
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as py_warn, MujocoWarnings() as mj_warn:
        warnings.simplefilter("always")
        for k in range(episodes):
            obs, info = env.reset(seed=int(rng.integers(2**31)) if k == 0 else None)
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
            if k + 1 == warm_at:
                mem["warm"] = memory_mb()
            if (k + 1) % max(1, episodes // 10) == 0:
                print(f"  {label}: {k + 1}/{episodes} episodes, "
                      f"RSS {memory_mb()['VmRSS']:.0f} MiB", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    mem["end"] = memory_mb()
    return {"episodes": episodes, "steps": steps, "wall_s": round(wall, 2),
            "episodes_per_s": round(episodes / wall, 1),
            "mean_reward_s": float(rewards.mean()), "nonfinite": bad,
            "python_warnings": sorted({f"{w.category.__name__}: {w.message}" for w in py_warn}),
            "mujoco_warnings": sorted(set(mj_warn.messages))[:20],
            "memory_mib": mem,
            "rss_growth_after_warmup_mib": round(mem["end"]["VmRSS"] - mem["warm"]["VmRSS"], 1)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fast-episodes", type=int, default=100_000)
    parser.add_argument("--physics-episodes", type=int, default=1000)
    parser.add_argument("--sessions", type=int, default=200,
                        help="sessions of the default synthetic data set")
    parser.add_argument("--data", default=None, help="a folder of session_*.bvh/.json instead")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-growth-mb", type=float, default=20.0)
    parser.add_argument("--out", type=Path, default=None, help="write the results as JSON")
    args = parser.parse_args()
    kw = dict(reward="timing", split="train", data=args.data, sessions=args.sessions)
    results: dict[str, Any] = {"args": {k: str(v) for k, v in vars(args).items()}}
    ok = True
    if args.fast_episodes:
        env = PackagingEnv(mode="fast", **kw)
        results["fast"] = soak(env, args.fast_episodes, args.seed, "fast")
    if args.physics_episodes:
        try:
            import envs.physics  # noqa: F401
        except ImportError as exc:
            results["physics"] = {"skipped": f"envs.physics is not available ({exc})"}
        else:
            env = PackagingEnv(mode="physics", **kw)
            results["physics"] = soak(env, args.physics_episodes, args.seed + 1, "physics")
    for mode, r in results.items():
        if mode == "args":
            continue
        if "skipped" in r:
            print(f"{mode}: skipped: {r['skipped']}")
            continue
        fine = (not r["nonfinite"] and not r["python_warnings"] and not r["mujoco_warnings"]
                and r["rss_growth_after_warmup_mib"] < args.max_growth_mb)
        ok &= fine
        m = r["memory_mib"]
        print(f"{mode}: {'OK' if fine else 'FAILED'}: {r['episodes']} episodes, {r['steps']} "
              f"steps in {r['wall_s']:.1f} s ({r['episodes_per_s']:.0f} episodes/s); "
              f"non-finite {len(r['nonfinite'])}, Python warnings {len(r['python_warnings'])}, "
              f"MuJoCo warnings {len(r['mujoco_warnings'])}; RSS {m['start']['VmRSS']:.0f} -> "
              f"{m['warm']['VmRSS']:.0f} (10%) -> {m['end']['VmRSS']:.0f} MiB, peak "
              f"{m['start']['VmHWM']:.0f} -> {m['end']['VmHWM']:.0f} MiB")
        for line in r["nonfinite"] + r["python_warnings"] + r["mujoco_warnings"]:
            print(f"  {line}")
    if args.out is not None:
        from hrc_sim.atomic import write_json_atomic

        write_json_atomic(args.out, results)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""Env speed: fast-mode steps per second in one process (target >= 20,000), median of 5 runs.

    python benchmarks/speed/env_speed.py [--steps 200000] [--sessions 200] [--physics-episodes 10]
                                   [--out DIR] [--publish]

Physics mode (the closed-loop referee) is timed by ``--physics-episodes`` when it is available:
real-time factor = simulated seconds / wall seconds (target >= 10). Prints the figures and
writes them as ``env_speed.json`` into ``--out`` (``--publish``: ``benchmarks/results/``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

from hrc_sim import envs  # noqa: F401
from hrc_sim.app import bench_outputs as O


def fast_steps_per_second(env: gym.Env, steps: int, seed: int) -> float:
    """Random-policy steps per second, resets included."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    n_actions = env.action_space.n
    t0 = time.perf_counter()
    for _ in range(steps):
        # Mostly wait, as a learner does: episodes last several decisions.
        action = int(rng.integers(n_actions)) if rng.random() < 0.1 else 0
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - t0)


def real_time_factor(n_episodes: int, seed: int = 0) -> float:
    """Simulated / wall seconds of the referee over ``n_episodes`` test episodes, each with a
    random action at a random decision (reactive runs included; world builds included)."""
    from hrc_sim.envs.packaging import PackagingEnv
    from hrc_sim.envs.physics import PhysicsReferee
    from hrc_sim.work.task import ACTION_NAMES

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--sessions", type=int, default=200)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--physics-episodes", type=int, default=0)
    O.add_arguments(parser, "env_speed")
    args = parser.parse_args()
    dest = O.outputs(args)
    env = gym.make("hrc_sim/Packaging-v0", reward="fixed", sessions=args.sessions).unwrapped
    rates = [fast_steps_per_second(env, args.steps, seed) for seed in range(args.runs)]
    print(f"fast mode: median {statistics.median(rates):,.0f} steps/s over {args.runs} runs "
          f"(min {min(rates):,.0f}, max {max(rates):,.0f}); {len(env.episodes)} episodes")
    doc = {"steps": args.steps, "sessions": args.sessions, "episodes": len(env.episodes),
           "fast_steps_per_s": rates, "fast_steps_per_s_median": statistics.median(rates)}
    if args.physics_episodes:
        rtf = real_time_factor(args.physics_episodes)
        print(f"physics mode: real-time factor {rtf:.1f}x over {args.physics_episodes} episodes")
        doc.update(physics_episodes=args.physics_episodes, physics_real_time_factor=rtf)
    dest.write_json("env_speed.json", doc)
    print(dest.describe())


if __name__ == "__main__":
    main()

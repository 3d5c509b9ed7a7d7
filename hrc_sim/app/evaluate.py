"""Evaluate a policy on the packaging task: mean time saved per phase, with its 95% interval.

``python -m hrc_sim.evaluate --policy reactive|random|oracle --episodes E --split test
[--mode fast|physics] --out eval.json``, or ``--checkpoint runs/<name>`` for a trained learner.
Writes ``{"policy", "episodes", "mean_reward_s", "ci95_s", "by_phase": {...}}`` atomically; the
scores themselves are :mod:`envs.evaluation`'s.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from envs.evaluation import evaluate_episodes, pick_episodes
from hrc_sim.app.run import require_trained, run_folder
from hrc_sim.atomic import write_json_atomic
from hrc_sim.cli import run_cli
from hrc_sim.mocap.styles import DEFAULT_MOTION, MOTION_STYLES


def main(argv: list[str] | None = None) -> int:
    """Evaluate a reference policy or a trained checkpoint."""
    parser = argparse.ArgumentParser(prog="python -m hrc_sim.evaluate", description=main.__doc__)
    who = parser.add_mutually_exclusive_group(required=True)
    who.add_argument("--policy", choices=("reactive", "random", "oracle"))
    who.add_argument("--checkpoint", type=Path, help="a run folder runs/<name> (or its .pt)")
    parser.add_argument("--episodes", type=int, default=None, help="default: all of the split")
    parser.add_argument("--split", choices=("train", "test", "novel"), default="test",
                        help="novel: the novel partners p8..p11 (their own data set)")
    parser.add_argument("--mode", choices=("fast", "physics"), default="fast")
    parser.add_argument("--reward", choices=("timing", "fixed"), default="timing")
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder of .bvh/.json sessions or annotated recordings "
                        "(default: the synthetic set)")
    parser.add_argument("--motion", choices=tuple(MOTION_STYLES), default=DEFAULT_MOTION,
                        help="motion style of the synthetic set (hrc_sim.mocap.styles)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.episodes is not None and args.episodes < 1:
        parser.error("--episodes must be >= 1")
    return run_cli(lambda: _write(args, run_evaluation(args)))


def _write(args: argparse.Namespace, result: dict[str, Any]) -> int:
    write_json_atomic(args.out, result)
    print(f"{result['policy']}: mean {result['mean_reward_s']:+.3f} s "
          f"± {result['ci95_s']:.3f} over {result['episodes']} episodes -> {args.out}")
    return 0


def run_evaluation(args: argparse.Namespace) -> dict[str, Any]:
    """The evaluation behind :func:`main` (fast mode plays precomputed episodes)."""
    from envs.packaging import PackagingEnv
    from envs.policies import POLICIES

    if args.mode == "physics":  # a world per session, built and dropped: see hrc_sim.memory
        from hrc_sim.memory import pin_mmap_threshold

        pin_mmap_threshold()
    reward, run = args.reward, None
    if args.checkpoint is not None:
        if not args.checkpoint.exists():
            raise ValueError(f"{args.checkpoint}: no such run folder or checkpoint")
        run = require_trained(run_folder(args.checkpoint))
    env = PackagingEnv(reward=reward, split=args.split,
                       data=str(args.data) if args.data else None, mode="fast",
                       motion=args.motion)
    if run is not None:
        from hrc_sim.app.pipeline import LearnerPolicy

        policy, name = LearnerPolicy(run, env), f"learner:{run}"
    else:
        policy, name = POLICIES[args.policy], args.policy
    indices = pick_episodes(len(env.episodes), args.episodes, args.seed)
    if args.mode == "physics":
        from envs.evaluation import evaluate_physics

        out = evaluate_physics(env, policy, indices, seed=args.seed)
    else:
        out = evaluate_episodes(env, policy, indices, seed=args.seed)
    return {"policy": name, "split": args.split, "mode": args.mode, "reward": env.reward_model.name,
            **out}


if __name__ == "__main__":
    raise SystemExit(main())

"""Evaluate a policy on the packaging task: mean time saved per phase, with its 95% interval.

``python -m hrc_sim.evaluate --policy reactive|random|oracle --episodes E --split test
[--mode fast|physics] --out eval.json``, or ``--checkpoint runs/<name>`` for a trained learner.
Writes ``{"policy", "episodes", "mean_reward_s", "ci95_s", "by_phase": {...}}`` atomically.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.atomic import write_json_atomic
from hrc_sim.cli import run_cli


def summarize(rewards: Sequence[float], kinds: Sequence[str]) -> dict[str, Any]:
    """Mean, 95% confidence half-width (normal approximation) and the same per phase kind."""
    r = np.asarray(rewards, dtype=float)

    def stats(x: np.ndarray) -> dict[str, float]:
        ci = 1.96 * x.std(ddof=1) / np.sqrt(x.size) if x.size > 1 else 0.0
        return {"mean_reward_s": float(x.mean()) if x.size else 0.0, "ci95_s": float(ci),
                "episodes": int(x.size)}

    out = stats(r)
    k = np.asarray(kinds)
    out["by_phase"] = {kind: stats(r[k == kind]) for kind in ("box", "bubble", "wrap")
                       if np.any(k == kind)}
    return out


def pick_episodes(n_available: int, episodes: int | None, seed: int) -> np.ndarray:
    """Indices of the episodes to evaluate: all of them, or a seeded sample of ``episodes``."""
    if episodes is None or episodes == n_available:
        return np.arange(n_available)
    rng = np.random.default_rng(seed)
    return rng.choice(n_available, size=episodes, replace=episodes > n_available)


def evaluate_episodes(env: Any, policy: Callable, indices: np.ndarray,
                      seed: int = 0) -> dict[str, Any]:
    """Play ``policy(episode, decision, rng) -> action`` on the env's precomputed episodes."""
    from envs.policies import run_episode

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


def main(argv: list[str] | None = None) -> int:
    """Evaluate a reference policy or a trained checkpoint."""
    parser = argparse.ArgumentParser(prog="python -m hrc_sim.evaluate", description=main.__doc__)
    who = parser.add_mutually_exclusive_group(required=True)
    who.add_argument("--policy", choices=("reactive", "random", "oracle"))
    who.add_argument("--checkpoint", type=Path, help="a run folder runs/<name> (or its .pt)")
    parser.add_argument("--episodes", type=int, default=None, help="default: all of the split")
    parser.add_argument("--split", choices=("train", "test"), default="test")
    parser.add_argument("--mode", choices=("fast", "physics"), default="fast")
    parser.add_argument("--reward", choices=("timing", "fixed"), default="timing")
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder of session_*.bvh/.json (default: the synthetic set)")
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

    reward, run = args.reward, None
    if args.checkpoint is not None:
        if not args.checkpoint.exists():
            raise ValueError(f"{args.checkpoint}: no such run folder or checkpoint")
        run = args.checkpoint if args.checkpoint.is_dir() else args.checkpoint.parent
        if not (run / "checkpoint.pt").is_file() or not (run / "vae.pt").is_file():
            raise ValueError(f"{run}: not a training run (needs checkpoint.pt and vae.pt)")
    env = PackagingEnv(reward=reward, split=args.split,
                       data=str(args.data) if args.data else None, mode="fast")
    if run is not None:
        from hrc_sim.pipeline import LearnerPolicy

        policy, name = LearnerPolicy(run, env), f"learner:{run}"
    else:
        policy, name = POLICIES[args.policy], args.policy
    indices = pick_episodes(len(env.episodes), args.episodes, args.seed)
    if args.mode == "physics":
        try:
            from envs.physics import evaluate_physics
        except ImportError as exc:
            raise ValueError(f"--mode physics is not available in this installation ({exc})"
                             ) from None

        out = evaluate_physics(env, policy, indices, seed=args.seed)
    else:
        out = evaluate_episodes(env, policy, indices, seed=args.seed)
    return {"policy": name, "split": args.split, "mode": args.mode, "reward": env.reward_model.name,
            **out}


if __name__ == "__main__":
    raise SystemExit(main())

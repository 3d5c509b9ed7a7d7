"""Evaluate a policy on the packaging task: mean time saved per phase, with its 95% interval.

A reference policy (``--policy``), a trained run or its saved baseline (``--checkpoint``), or a
user's own policy (``--policy-module``) is played on the same episodes by the same code, in the
fast or physics mode; the result JSON (``mean_reward_s``, ``ci95_s``, ``by_phase``,
``protocol``) is written atomically. Scores: :mod:`envs.evaluation`; what the JSON holds:
docs/design.md §14, "Evaluate".
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from hrc_sim.app.protocol import protocol_record
from hrc_sim.app.run import CHECKPOINT, env_kwargs, load_run_config, require_finished, run_folder
from hrc_sim.envs.evaluation import evaluate_episodes, pick_episodes
from hrc_sim.envs.packaging import REWARDS
from hrc_sim.human.mocap.styles import DEFAULT_MOTION, MOTION_STYLES
from hrc_sim.robot.pfl import DEFAULT_SAFETY, SAFETY_MODES
from hrc_sim.util.atomic import check_writable, write_json_atomic
from hrc_sim.util.cli import HelpParser, run_cli

SYNTHETIC_DEFAULT = {"data": None, "sessions": 200, "seed": 0, "motion": DEFAULT_MOTION}
"""The data of a reference policy when no data flag is given: the default synthetic set."""


def main(argv: list[str] | None = None) -> int:
    """Evaluate a reference policy or a trained checkpoint."""
    parser = HelpParser(prog="python -m hrc_sim.evaluate", description=main.__doc__)
    who = parser.add_mutually_exclusive_group(required=True)
    who.add_argument("--policy", choices=("reactive", "random", "oracle", "best"),
                     help="a reference policy")
    who.add_argument("--checkpoint", type=Path, help="a run folder runs/<name> (or its "
                     "checkpoint.pt, or a supervised_<method>.pt of it)")
    who.add_argument("--policy-module", metavar="SPEC", help="your own policy: "
                     "PKG.MODULE:FACTORY or path/to/file.py:FACTORY, FACTORY(*policy-args) "
                     "returning an object with reset() and act(observation, info) -> action")
    parser.add_argument("--policy-arg", action="append", default=[], metavar="TEXT",
                        help="a string passed to --policy-module's factory (repeat for more)")
    parser.add_argument("--episodes", type=int, default=None, help="default: all of the split")
    parser.add_argument("--split", choices=("train", "test", "novel"), default="test",
                        help="novel: the novel partners p8..p11 (their own data set)")
    parser.add_argument("--mode", choices=("fast", "physics"), default="fast",
                        help="fast: the precomputed rewards; physics: every episode played in "
                        "MuJoCo (seconds each; a progress bar shows the time left)")
    parser.add_argument("--safety", choices=SAFETY_MODES, default=None,
                        help="with --mode physics: pfl (default), the safety layer's ISO/TS 15066 "
                        "power and force limiting and yielding; off, the robot as planned")
    parser.add_argument("--reward", choices=REWARDS, default=None,
                        help="default: a checkpoint's run's, else timing")
    parser.add_argument("--data", type=Path, default=None,
                        help="a folder of .bvh/.json sessions or annotated recordings "
                        "(default: a checkpoint's run's data, else the synthetic set)")
    parser.add_argument("--sessions", type=int, default=None,
                        help="size of the synthetic set (default: the run's, else 200)")
    parser.add_argument("--data-seed", type=int, default=None,
                        help="seed of the synthetic set (default: the run's, else 0)")
    parser.add_argument("--motion", choices=tuple(MOTION_STYLES), default=None,
                        help="motion style of the synthetic set (hrc_sim.human.mocap.styles; "
                        "default: "
                        f"the run's, else {DEFAULT_MOTION})")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of the episode sample and the random policy")
    parser.add_argument("--allow-unfinished", action="store_true",
                        help="score a run whose training did not finish (no metrics.json)")
    parser.add_argument("--out", type=Path, required=True, help="the JSON to write (checked "
                        "before the work)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    args = parser.parse_args(argv)
    if args.policy_arg and args.policy_module is None:
        parser.error("--policy-arg needs --policy-module")
    if args.episodes is not None and args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if args.sessions is not None and args.sessions < 1:
        parser.error("--sessions must be >= 1")
    if args.safety is not None and args.mode != "physics":
        parser.error("--safety needs --mode physics")
    if args.mode == "physics" and args.safety is None:
        args.safety = DEFAULT_SAFETY
    return run_cli(lambda: _write(args, run_evaluation(args)), progress=not args.no_progress)


def _write(args: argparse.Namespace, result: dict[str, Any]) -> int:
    write_json_atomic(args.out, result)
    print(f"{result['policy']}: mean {result['mean_reward_s']:+.3f} s "
          f"± {result['ci95_s']:.3f} over {result['episodes']} episodes -> {args.out}")
    return 0


def env_settings(args: argparse.Namespace, rc: dict[str, Any] | None) -> dict[str, Any]:
    """The :class:`envs.packaging.PackagingEnv` data and reward arguments: those of the run
    (``rc``, its config) or of the default synthetic set, replaced by the flags given.

    ``--data DIR`` names a folder; ``--sessions``, ``--data-seed`` or ``--motion`` a synthetic
    set, whose other parameters are the run's synthetic set's (or the default set's)."""
    base = env_kwargs(rc) if rc is not None else {**SYNTHETIC_DEFAULT, "reward": "timing",
                                                  "durations": None}
    kw = dict(base)
    if args.data is not None:
        kw["data"] = str(args.data)
    elif (args.sessions, args.data_seed, args.motion) != (None, None, None):
        synth = base if base["data"] is None else SYNTHETIC_DEFAULT
        kw.update(data=None,
                  sessions=synth["sessions"] if args.sessions is None else args.sessions,
                  seed=synth["seed"] if args.data_seed is None else args.data_seed,
                  motion=synth["motion"] if args.motion is None else args.motion)
    if args.reward is not None:
        kw["reward"] = args.reward
    return kw


def describe_data(kw: dict[str, Any]) -> str:
    """The data of env arguments ``kw`` in words."""
    if kw["data"] is not None:
        return f"the folder {kw['data']}"
    return (f"the synthetic set of {kw['sessions']} sessions, seed {kw['seed']}, motion "
            f"{kw['motion']}")


def _data_id(kw: dict[str, Any]) -> tuple:
    if kw["data"] is not None:
        return ("folder", str(Path(kw["data"]).resolve()))
    return ("synthetic", int(kw["sessions"]), int(kw["seed"]), kw["motion"])


def check_synthetic_size(kw: dict[str, Any], split: str) -> None:
    """Refuse, before generating it, a synthetic set too small to hold a session of ``split``
    (its partners take turns: the test split's first session is the 7th)."""
    if kw["data"] is not None or split not in ("train", "test"):
        return
    from hrc_sim.human.mocap import GeneratorConfig
    from hrc_sim.human.mocap.dataset import min_sessions

    need = min_sessions(split, GeneratorConfig(motion=kw["motion"]))
    if kw["sessions"] < need:
        raise ValueError(f"--sessions {kw['sessions']}: the synthetic set needs at least {need} "
                         f"for a session of the {split!r} split")


def data_record(kw: dict[str, Any], split: str) -> dict[str, Any]:
    """What the evaluation JSON says about its data: a folder or the synthetic set's
    parameters, the folder read, and its content fingerprint."""
    from hrc_sim.envs.data import data_folder
    from hrc_sim.human.mocap.dataset import manifest_fingerprint

    folder = data_folder(kw["data"], split, kw["sessions"], kw["seed"], kw["motion"])
    if kw["data"] is not None:
        source: dict[str, Any] = {"kind": "folder"}
    elif split == "novel":
        source = {"kind": "synthetic", "set": "novel partners", "motion": kw["motion"]}
    else:
        source = {"kind": "synthetic", "sessions": int(kw["sessions"]), "seed": int(kw["seed"]),
                  "motion": kw["motion"]}
    return {**source, "folder": str(folder.resolve()),
            "fingerprint": manifest_fingerprint(folder)}


def checked_checkpoint(path: Path, allow_unfinished: bool
                       ) -> tuple[Path, dict[str, Any] | None]:
    """The run of ``--checkpoint`` and, for a saved supervised baseline, its checkpoint dict
    (None: the run's RL learner). Any other file is refused in one line naming it."""
    from hrc_sim.agents import load_checkpoint
    from hrc_sim.app.supervised_run import SUPERVISED_KIND

    if not path.exists():
        raise ValueError(f"{path}: no such run folder or checkpoint")
    run = require_finished(run_folder(path), allow_unfinished)
    if path.is_dir() or path.resolve() == (run / CHECKPOINT).resolve():
        return run, None
    ck = load_checkpoint(path)
    if ck.get("kind") != SUPERVISED_KIND:
        raise ValueError(f"{path}: a {ck.get('kind')!r} checkpoint, not a policy to score; give "
                         f"the run folder (its {CHECKPOINT}) or a supervised_<method>.pt of it")
    return run, ck


def checkpoint_policy(path: Path, run: Path, ck: dict[str, Any] | None, env: Any,
                      rc: dict[str, Any]) -> tuple[Any, str, dict[str, Any]]:
    """(episode policy, its name, what the JSON adds) of a :func:`checked_checkpoint`."""
    if ck is None:
        from hrc_sim.app.pipeline import LearnerPolicy

        return LearnerPolicy(run, env), f"learner:{run}", {}
    from hrc_sim.app.baselines import BaselinePolicy
    from hrc_sim.app.pipeline import encode_episodes, episode_windows
    from hrc_sim.app.run import load_run_vae
    from hrc_sim.app.supervised_run import saved_baseline

    saved = saved_baseline(path, ck)
    latents = encode_episodes(load_run_vae(run), episode_windows(env))
    # the MC-dropout samples of python -m hrc_sim.baselines: seeded with the run's seed
    policy = BaselinePolicy(saved.net, saved.threshold, env, latents, saved.n_samples,
                            saved.measure, seed=int(rc["seed"]))
    return policy, f"supervised:{saved.method}:{run}", {"threshold": saved.threshold}


def run_evaluation(args: argparse.Namespace) -> dict[str, Any]:
    """The evaluation behind :func:`main` (fast mode plays precomputed episodes)."""
    from hrc_sim.envs.packaging import PackagingEnv
    from hrc_sim.envs.policies import POLICIES

    if args.mode == "physics":  # a world per session, built and dropped: see hrc_sim.util.memory
        from hrc_sim.util.memory import pin_mmap_threshold

        pin_mmap_threshold()
    check_writable(args.out)
    run, ck, rc = None, None, None
    if args.checkpoint is not None:
        run, ck = checked_checkpoint(args.checkpoint, args.allow_unfinished)
        rc = load_run_config(run)
    user = None
    if args.policy_module is not None:  # a bad spec is refused before the data are read
        from hrc_sim.app.policy_module import load_policy

        user = load_policy(args.policy_module, args.policy_arg)
    kw = env_settings(args, rc)
    check_synthetic_size(kw, args.split)
    data = data_record(kw, args.split)
    if rc is not None:
        data["run_data"] = _data_id(kw) == _data_id(env_kwargs(rc))
        if not data["run_data"]:
            print(f"note: scoring {run} on {describe_data(kw)}, not on the data it was trained "
                  f"on ({describe_data(env_kwargs(rc))})", file=sys.stderr, flush=True)
    env = PackagingEnv(split=args.split, mode="fast", **kw)
    extra: dict[str, Any] = {}
    if run is not None:
        policy, name, extra = checkpoint_policy(args.checkpoint, run, ck, env, rc)
    elif user is not None:
        from hrc_sim.envs.user_policy import EpisodePolicyAdapter

        policy, name = EpisodePolicyAdapter(user, env, args.policy_module), args.policy_module
        extra = {"policy_args": list(args.policy_arg)}
    else:
        policy, name = POLICIES[args.policy], args.policy
    indices = pick_episodes(len(env.episodes), args.episodes, args.seed)
    if args.mode == "physics":
        from hrc_sim.envs.evaluation import evaluate_physics

        out = evaluate_physics(env, policy, indices, seed=args.seed, safety=args.safety)
    else:
        out = evaluate_episodes(env, policy, indices, seed=args.seed)
    return {"policy": name, **extra, "split": args.split, "mode": args.mode,
            "reward": env.reward_model.name, **out,
            "protocol": protocol_record(
                data, args.split, len(indices), len(env.episodes), args.seed,
                env.reward_model.name, args.mode,
                safety=args.safety or "none")}

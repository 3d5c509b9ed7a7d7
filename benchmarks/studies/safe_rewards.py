"""What safety costs, and what the safe rewards buy: every policy judged in physics with the
safety layer on (and, faint in the figure, off), one row per policy.

    python benchmarks/studies/safe_rewards.py [--seeds 5] [--episodes 50] [--seed 0]
        [--safety pfl,off] [--work runs/safe_rewards] [--train-args "..."]
        [--baseline-args "..."] [--out DIR]
        [--publish] [--executor process|ray] [--workers N] [--address HOST:PORT]

Rows: ``reactive``; ``best``, the safe oracle (each episode's best action and decision under
the timing rewards, no contact forecast: :func:`envs.policies.best_choice`); the learner
trained on the timing rewards (``python -m hrc_sim.train --seed S``, the default) and on the
person-independent ones (``--reward nominal-timing``), ``--seeds`` seeds each; the supervised
baseline (``python -m hrc_sim.baselines RUN`` on each timing run) whose method has the best
mean over the seeds. Runs go to ``--work`` as ``timing_s{S}`` and ``nominal-timing_s{S}``; a
rerun trains only what is missing. Every policy plays the same ``--episodes`` test episodes (a
seeded sample) with one referee per ``--safety`` mode, as :mod:`benchmarks.studies.safety`
plays them (``--workers``: the trial pool). Per row: the time saved (mean over seeds, Student-t
95% interval over them), the episodes with a contact while the robot moves, the contacts over
their region's force limit, the peak force over its limit, the layer's hold seconds per episode
and H-IDLE. Writes ``safe_rewards.json``, ``safe_rewards.png`` and the ``safe_rewards`` block
of ``docs/results/safe_rewards.md`` into ``--out`` (``--publish``: the published ones).
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
from safety import play_policies

from hrc_sim.app import bench_outputs as O
from hrc_sim.app.run import stale_rewards
from hrc_sim.app.trial_pool import add_arguments as add_pool_arguments
from hrc_sim.app.trial_pool import check_arguments as check_pool_arguments
from hrc_sim.envs.evaluation import pick_episodes
from hrc_sim.envs.packaging import PackagingEnv
from hrc_sim.envs.policies import POLICIES
from hrc_sim.util.stats import ci95

REWARDS = ("timing", "nominal-timing")
"""The learners' reward models: the default (the layer's holds forecast) and the robot alone."""
METHODS = ("bootstrap", "dropout", "both")
TARGET_OF_BEST = 0.85
"""The timing learner's time saved over the safe oracle's, at least."""


def _run(cmd: list[str], what: str) -> None:
    print(f"$ {shlex.join(cmd)}   # {what}", flush=True)
    done = subprocess.run(cmd)
    if done.returncode != 0:
        raise SystemExit(f"error: {what} failed ({shlex.join(cmd)}, exit {done.returncode})")


def _trained(run: Path, flags: list[str]) -> Path:
    """``run`` trained by ``python -m hrc_sim.train flags`` unless finished (resumed if begun)."""
    if not (run / "metrics.json").is_file():
        resume = ["--resume"] if (run / "config.json").is_file() else []
        _run([sys.executable, "-m", "hrc_sim.train", *flags, "--out", str(run), "--no-progress",
              *resume], f"train {run.name}")
    elif (stale := stale_rewards(run)) is not None:
        raise SystemExit(f"error: {stale}")
    return run


def trained_runs(args: argparse.Namespace) -> dict[str, list[Path]]:
    """``reward -> runs`` of every seed, trained (and the timing runs' baselines) unless
    finished in ``--work``."""
    runs: dict[str, list[Path]] = {r: [] for r in REWARDS}
    for reward in REWARDS:
        for seed in range(args.seeds):
            run = _trained(args.work / f"{reward}_s{seed}", [
                "--reward", reward, "--seed", str(seed), *shlex.split(args.train_args)])
            if reward == "timing" and not (run / "baselines.json").is_file():
                _run([sys.executable, "-m", "hrc_sim.baselines", str(run), "--no-progress",
                      *shlex.split(args.baseline_args)], f"supervised baselines of {run.name}")
            runs[reward].append(run)
    return runs


def size_comparison(args: argparse.Namespace, default: list[Path]) -> dict[str, Any]:
    """The default learner on the timing rewards against ``--compare-size`` (trained as
    ``timing_l{L}h{H}_s{S}``), fast and held out as each run's metrics.json scored it."""
    latent, hidden = args.compare_size
    other = [_trained(args.work / f"timing_l{latent}h{hidden}_s{seed}", [
        *shlex.split(args.train_args), "--seed", str(seed), "--latent-dim", str(latent),
        "--lstm-hidden", str(hidden)]) for seed in range(args.seeds)]

    def fast(runs: list[Path]) -> dict[str, Any]:
        ms = [json.loads((r / "metrics.json").read_text()) for r in runs]
        x = [m["heldout_mean_reward_s"] for m in ms]
        rc = json.loads((runs[0] / "config.json").read_text())
        return {"latent_dim": rc["latent_dim"], "lstm_hidden": rc["lstm_hidden"],
                "heldout_s": x, "mean_s": float(np.mean(x)), "ci95_s": ci95(x),
                "best_s": ms[0]["best_mean_reward_s"], "wall_s": [m["wall_s"] for m in ms]}

    return {"default": fast(default), "other": fast(other)}


def size_table(sizes: dict[str, Any]) -> str:
    """The markdown table of :func:`size_comparison`."""
    lines = ["| latent x LSTM hidden | held-out, fast [s] | per seed [s] | of the safe oracle |",
             "| --- | --- | --- | --- |"]
    for key in ("default", "other"):
        s = sizes[key]
        seeds = ", ".join(f"{x:+.2f}" for x in s["heldout_s"])
        lines.append(f"| {s['latent_dim']} x {s['lstm_hidden']}"
                     f"{' (default)' if key == 'default' else ''} | {s['mean_s']:+.2f} ± "
                     f"{s['ci95_s']:.2f} | {seeds} | {100 * s['mean_s'] / s['best_s']:.0f}% |")
    return "\n".join(lines)


def best_method(runs: list[Path]) -> tuple[str, dict[str, float]]:
    """The supervised method whose best threshold saves most on average over ``runs`` (fast,
    held out, as ``python -m hrc_sim.baselines`` scored it), and every method's mean."""
    means = {}
    for m in METHODS:
        best = [max(t["mean_reward_s"] for t in json.loads(
            (run / "baselines.json").read_text())["methods"][m]["thresholds"]) for run in runs]
        means[m] = float(np.mean(best))
    return max(means, key=means.__getitem__), means


def policies_of(env: PackagingEnv, runs: dict[str, list[Path]], method: str
                ) -> tuple[dict[str, Any], dict[str, list[str]]]:
    """Every policy to play by name, and each row's policy names."""
    from hrc_sim.app.evaluate import checked_checkpoint, checkpoint_policy
    from hrc_sim.app.pipeline import LearnerPolicy
    from hrc_sim.app.run import load_run_config

    policies: dict[str, Any] = {"reactive": POLICIES["reactive"], "best": POLICIES["best"]}
    rows = {"reactive": ["reactive"], "safe oracle (best)": ["best"]}
    for reward in REWARDS:
        rows[f"learner, {reward} rewards"] = names = []
        for run in runs[reward]:
            policies[run.name] = LearnerPolicy(run, env)
            names.append(run.name)
    rows[f"supervised ({method}), timing rewards"] = names = []
    for run in runs["timing"]:
        path = run / f"supervised_{method}.pt"
        _, ck = checked_checkpoint(path, False)
        policies[f"{run.name}:{method}"] = checkpoint_policy(path, run, ck, env,
                                                             load_run_config(run))[0]
        names.append(f"{run.name}:{method}")
    return policies, rows


def row_figures(played: dict[str, dict[str, Any]], names: list[str]) -> dict[str, Any]:
    """One row's figures over its policies (seeds): means, sums and the worst peak."""
    rs = [played[n] for n in names]
    saved = [r["mean_reward_s"] for r in rs]
    episodes = len(rs[0]["episodes"])
    return {"policies": names, "time_saved_s": float(np.mean(saved)),
            "time_saved_ci95_s": ci95(saved, below_two=rs[0]["ci95_s"]),
            "time_saved_by_policy_s": saved, "plays": episodes * len(rs),
            "episodes_moving_contact": int(sum(r["episodes_moving_contact"] for r in rs)),
            "contacts_moving": int(sum(r["safety"]["contacts"] for r in rs)),
            "person_into_still_robot": int(sum(r["safety"]["person_into_still_robot"]
                                               for r in rs)),
            "contacts_over_force_limit": int(sum(r["safety"]["contacts_over_force_limit"]
                                                 for r in rs)),
            "peak_force_ratio": float(max(r["safety"]["peak_force_ratio"] for r in rs)),
            "hold_s_per_episode": float(np.mean([r["safety"]["hold_s"] for r in rs])) / episodes,
            "holds": int(sum(r["safety"]["holds"] for r in rs)),
            "h_idle": float(np.mean([r["h_idle"] for r in rs])),
            "over_force_limit": [{"policy": n, **{k: e[k] for k in ("episode", "session", "phase",
                                                                     "action")},
                                  "peak_force_ratio": e["policy"]["peak_force_ratio"]}
                                 for n, r in zip(names, rs, strict=True) for e in r["episodes"]
                                 if e["policy"]["contacts_over_force_limit"] > 0]}


HEADER = ("| policy | time saved [s] | episodes with a contact while moving | over force limit "
          "| peak F / limit | hold [s] per episode | H-IDLE |")


def table(rows: dict[str, dict[str, Any]]) -> str:
    """The markdown table of one safety mode's rows."""
    lines = [HEADER, "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['time_saved_s']:+.2f} ± {r['time_saved_ci95_s']:.2f} | "
                     f"{r['episodes_moving_contact']} of {r['plays']} | "
                     f"{r['contacts_over_force_limit']} | {r['peak_force_ratio']:.2f} | "
                     f"{r['hold_s_per_episode']:.2f} | {r['h_idle']:.3f} |")
    return "\n".join(lines)


def verdicts(rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The targets, with the layer on: the timing learner at >= 85% of the safe oracle with no
    contact over the force limit, and above the person-independent learner."""
    safe, nominal = rows["learner, timing rewards"], rows["learner, nominal-timing rewards"]
    best = rows["safe oracle (best)"]["time_saved_s"]
    share = safe["time_saved_s"] / best if best else 0.0
    return {"of_best": share, "of_best_met": share >= TARGET_OF_BEST
            and safe["contacts_over_force_limit"] == 0,
            "over_nominal_s": safe["time_saved_s"] - nominal["time_saved_s"],
            "over_nominal_met": safe["time_saved_s"] > nominal["time_saved_s"]}


def figure(result: dict[str, Any], dest: O.Outputs) -> str:
    """Time saved against the episodes with a contact while moving, a point per row: layer on
    solid, layer off faint."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for mode, alpha in (("off", 0.3), ("pfl", 1.0)):
        for k, (name, r) in enumerate(result["modes"].get(mode, {}).items()):
            share = 100 * r["episodes_moving_contact"] / r["plays"]
            ax.errorbar(share, r["time_saved_s"], yerr=r["time_saved_ci95_s"], fmt="o",
                        color=colors[k % len(colors)], alpha=alpha, capsize=3,
                        label=name if mode == "pfl" else None)
    ax.set_xlabel("episodes with a contact while the robot moves [%]")
    ax.set_ylabel("time saved per phase, physics [s]")
    ax.set_title("Layer on (solid) and off (faint), "
                 f"{result['episodes']} test episodes per policy", fontsize=10)
    ax.axhline(0.0, color="grey", lw=0.8, ls=":")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    dest.save_fig(fig, "safe_rewards.png")
    plt.close(fig)
    return dest.link("safe_rewards.png")


def _over_limit(rows: dict[str, dict[str, Any]]) -> str:
    """The plays with a contact over the force limit, one line each (empty: none)."""
    plays = [p for r in rows.values() for p in r["over_force_limit"]]
    return "".join(f"\nOver the force limit: `{p['policy']}`, test episode {p['episode']} "
                   f"({p['session']}, {p['phase']} phase, {p['action']}), "
                   f"{p['peak_force_ratio']:.2f} x the region's limit.\n" for p in plays)


def section(result: dict[str, Any], figure_link: str) -> str:
    """The page's block."""
    v = result["verdicts"]
    means = ", ".join(f"{m} {s:+.2f} s" for m, s in result["baseline_means_s"].items())
    blocks = [f"### Safety layer {'on' if mode == 'pfl' else 'off'} (`{mode}`)\n\n"
              f"{table(rows)}\n{_over_limit(rows)}" for mode, rows in result["modes"].items()]
    return f"""## Safety in the rewards (`benchmarks/studies/safe_rewards.py`)

`{result['command']}`: {result['episodes']} test episodes (a seeded sample) judged in physics
under every policy; the learners' rows are {result['seeds']} seeds (mean, Student-t 95% interval
over the seeds), the supervised baseline is the method with the best fast held-out mean over
those seeds ({means}). "Episodes with a contact while moving" and "over force limit" are counted
over every play of the row; "peak F / limit" is its largest moving contact's force over its
region's limit.

{chr(10).join(blocks)}

![Time saved against contacts]({figure_link})

### The learner's size

The default learner against another size on the timing rewards, fast mode on all
{result['heldout_episodes']} held-out episodes (each run's `metrics.json`; the safe oracle
saves {result['sizes']['default']['best_s']:+.2f} s there; mean, Student-t 95% interval over
the seeds):

{size_table(result['sizes'])}

With the layer on, the learner on the timing rewards saves {100 * v['of_best']:.0f}% of the
safe oracle's time (target at least {100 * TARGET_OF_BEST:.0f}% with no contact over the force
limit: {'met' if v['of_best_met'] else 'not met'}), {v['over_nominal_s']:+.2f} s against the
learner on the person-independent rewards ({'more' if v['over_nominal_met'] else 'not more'}).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0, help="seed of the episode sample")
    parser.add_argument("--safety", default="pfl,off",
                        help="the layer's modes (comma-separated; the table's targets need pfl)")
    parser.add_argument("--work", type=Path, default=Path("runs/safe_rewards"),
                        help="folder of the runs (reused when finished)")
    parser.add_argument("--train-args", default="",
                        help="more flags of python -m hrc_sim.train, e.g. '--iterations 5'")
    parser.add_argument("--compare-size", type=int, nargs=2, default=(16, 64),
                        metavar=("LATENT", "HIDDEN"),
                        help="the learner size compared with the default on the timing rewards "
                             "(fast, held out; default 16 64)")
    parser.add_argument("--baseline-args", default="",
                        help="more flags of python -m hrc_sim.baselines, e.g. '--updates 100'")
    O.add_arguments(parser, "safe_rewards", what="safe_rewards.json, .png and the page block")
    add_pool_arguments(parser)
    args = parser.parse_args()
    check_pool_arguments(parser, args)
    modes = args.safety.split(",")
    if "pfl" not in modes or any(m not in ("pfl", "off") for m in modes) or args.seeds < 1:
        parser.error(f"--safety {args.safety!r}: expected pfl or pfl,off; --seeds >= 1")
    dest = O.outputs(args)
    runs = trained_runs(args)
    sizes = size_comparison(args, runs["timing"])
    method, means = best_method(runs["timing"])
    from hrc_sim.app.run import env_kwargs, load_run_config

    env_kw = {**env_kwargs(load_run_config(runs["timing"][0])), "reward": "timing"}
    env = PackagingEnv(split="test", **env_kw)
    policies, rows = policies_of(env, runs, method)
    indices = pick_episodes(len(env.episodes), args.episodes, args.seed)
    layers, _ = play_policies(args, env, env_kw, policies, indices)
    result = {"command": _command(args), "episodes": len(indices), "seeds": args.seeds,
              "episode_indices": [int(i) for i in indices], "baseline_method": method,
              "baseline_means_s": means, "sizes": sizes,
              "heldout_episodes": len(env.episodes),
              "modes": {m: {row: row_figures(layers[m]["policies"], names)
                            for row, names in rows.items()} for m in ("pfl", "off")
                        if m in layers}}
    result["verdicts"] = verdicts(result["modes"]["pfl"])
    dest.write_json("safe_rewards.json", result)
    dest.write_section("safe_rewards", section(result, figure(result, dest)))
    print(table(result["modes"]["pfl"]))
    print(json.dumps(result["verdicts"]))
    print(dest.describe())


def _command(args: argparse.Namespace) -> str:
    return ("python benchmarks/studies/safe_rewards.py"
            + (f" --seeds {args.seeds}" if args.seeds != 5 else "")
            + (f" --episodes {args.episodes}" if args.episodes != 50 else "")
            + (f" --seed {args.seed}" if args.seed else "")
            + (f" --safety {args.safety}" if args.safety != "pfl,off" else "")
            + (" --compare-size {} {}".format(*args.compare_size)
               if tuple(args.compare_size) != (16, 64) else "")
            + (f" --train-args {shlex.quote(args.train_args)}" if args.train_args else "")
            + (f" --baseline-args {shlex.quote(args.baseline_args)}" if args.baseline_args
               else ""))


if __name__ == "__main__":
    main()

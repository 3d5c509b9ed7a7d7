"""Controlled experiments on the Q-learner: is the box phase the fault of the learner or the motion?

    python benchmarks/studies/learner_diagnosis.py --seeds 2            # 4 variants x 2 seeds
    python benchmarks/studies/learner_diagnosis.py --variants truth-taken truth-all --seeds 5

Each variant runs the trainer's own Q-learning loop (:func:`hrc_sim.app.train.q_learning`, the
default settings, 100 iterations) on one run's frozen VAE latents, changing one thing:

- ``latent-taken`` / ``latent-all``: the latents, only the taken action trained (the paper's
  DQN) or every action at every stored decision (``--all-actions``, the default now);
- ``truth-taken`` / ``truth-all``: the latents plus the true box type and position as a
  one-hot, in the box phase from t_b <= 6 s on (when the motion shows them, see the probe of
  ``benchmarks/studies/phase_diagnosis.py``). A learner that does not learn the box phase even so is
  at fault, whatever the features.

``--set KEY=VALUE`` overrides a Q-learning setting of every variant (a TrainConfig field, JSON
value, as the paper scripts' flag), e.g. ``--set iterations=20`` for a reduced check; the rows
and the section name the overrides.

Reports the held-out time saved per phase kind of the greedy policy and the box-type accuracy
of the item its best proactive action fetches at the decision nearest t_b = 4 s. Writes
``learner_diagnosis.json`` and the ``learner_diagnosis`` block of its page beside the
runs in ``--out`` (``--publish``: the published ones).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P

NAME = "learner_diagnosis"
VARIANTS = ("latent-taken", "latent-all", "truth-taken", "truth-all")
TRUTH_FROM_T_B = 6.0


def truth_features(eps, lat: list[np.ndarray]) -> list[np.ndarray]:
    """Latents with the box phase's true box type and position appended (one-hot, 4 columns)
    from t_b <= TRUTH_FROM_T_B on; zeros elsewhere and in the other phases."""
    out = []
    for e, la in zip(eps, lat, strict=True):
        f = np.zeros((len(la), 4), np.float32)
        if e.kind == "box":
            on = e.t_b <= TRUTH_FROM_T_B
            f[on, e.truth.box_type - 1] = 1.0
            f[on, 2 + ("L", "R").index(e.truth.position)] = 1.0
        out.append(np.concatenate([la, f], axis=1))
    return out


FIXED = ("out", "seed", "progress", "latent_dim", "all_actions")
"""TrainConfig fields the variants set themselves (not overridable by ``--set``)."""


def parse_overrides(items: list[str]) -> dict:
    """``--set KEY=VALUE`` items -> {field: value} (JSON values, else the text), checked
    against the TrainConfig fields."""
    from hrc_sim.app.config import TrainConfig

    names = {f.name for f in dataclasses.fields(TrainConfig)}
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        if key not in names or key in FIXED:
            raise ValueError(f"--set {item!r}: {key!r} is not a TrainConfig field the variants "
                             f"leave alone")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def run_variant(variant: str, seed: int, vae_run: Path, out: Path, envs,
                overrides: dict | None = None) -> dict:
    """One Q-learning run of ``variant``; held-out reward by phase and box-type accuracy."""
    import torch
    from phase_diagnosis import qnet_type_accuracy

    from hrc_sim.app.config import TrainConfig
    from hrc_sim.app.pipeline import (
        encode_episodes,
        episode_q_values,
        episode_windows,
        greedy_choice,
    )
    from hrc_sim.app.run import load_run_vae
    from hrc_sim.app.train import Latents, new_learner, q_learning
    from hrc_sim.envs.evaluation import summarize

    torch.set_num_threads(1)
    train_env, test_env = envs
    vae = load_run_vae(vae_run)
    lat_tr = encode_episodes(vae, episode_windows(train_env))
    lat_te = encode_episodes(vae, episode_windows(test_env))
    feat, targets = variant.split("-")
    if feat == "truth":
        lat_tr = truth_features(train_env.episodes, lat_tr)
        lat_te = truth_features(test_env.episodes, lat_te)
    cfg = dataclasses.replace(TrainConfig(), **(overrides or {}), out=out, seed=seed,
                              progress=False,
                              latent_dim=lat_tr[0].shape[1], all_actions=targets == "all")
    out.mkdir(parents=True, exist_ok=True)
    lat = Latents(lat_tr, lat_te, "given", 0.0)
    learner = new_learner(cfg)
    t0 = time.perf_counter()
    q_learning(cfg, learner, lat, train_env.episodes, test_env.episodes, 0.0)
    test_eps = test_env.episodes
    qs = episode_q_values(learner.agent.online, lat_te, [e.bt for e in test_eps])
    rewards = [float(e.rewards[i, a]) for e, q in zip(test_eps, qs, strict=True)
               for i, a in [greedy_choice(q)]]
    held = summarize(rewards, [e.kind for e in test_eps])
    box = [k for k, e in enumerate(test_eps) if e.kind == "box"]
    acc = qnet_type_accuracy(learner.agent.online, [lat_te[k] for k in box],
                             [test_eps[k] for k in box], 4.0)
    return {"variant": variant, "seed": seed, "heldout_s": held["mean_reward_s"],
            "by_phase_s": {k: v["mean_reward_s"] for k, v in held["by_phase"].items()},
            "box_type_accuracy_t_b_4": acc, "wall_s": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/studies/learner_diagnosis.py",
                                 description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vae-run", type=Path, default=Path("runs/paper/seed-0"),
                    help="a finished default run whose frozen VAE gives the latents")
    ap.add_argument("--allow-unfinished", action="store_true",
                    help="accept a run whose training did not finish (no metrics.json)")
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    ap.add_argument("--seeds", type=int, default=2, help="Q-learning seeds 0..N-1")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a Q-learning setting of every variant (TrainConfig field, JSON value), "
                         "e.g. --set iterations=20")
    O.add_arguments(ap, NAME, default=Path("runs/diagnosis"),
                    what="the variants' runs, and the JSON and page unless "
                         "--publish")
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    overrides = parse_overrides(args.set)
    from hrc_sim.app.run import load_run_config, require_finished, run_envs

    require_finished(args.vae_run, args.allow_unfinished)
    envs = run_envs(load_run_config(args.vae_run))
    rows = []
    for variant in args.variants:
        for seed in range(args.seeds):
            r = run_variant(variant, seed, args.vae_run, args.out / f"{variant}_seed-{seed}",
                            envs, overrides)
            rows.append(r)
            print(f"{variant} seed {seed}: held-out {r['heldout_s']:+.2f} s, by phase "
                  f"{ {k: round(v, 2) for k, v in r['by_phase_s'].items()} }, box type at "
                  f"t_b 4 s {100 * r['box_type_accuracy_t_b_4']:.0f}% "
                  f"[{r['wall_s']:.0f} s]", flush=True)
    P.save_json(dest, NAME, {"vae_run": str(args.vae_run), "overrides": overrides, "rows": rows})
    _section(dest, rows, args.vae_run, overrides)
    print(f"{NAME}: {dest.describe()}")
    return 0


def _section(dest: O.Outputs, rows: list[dict], vae_run: Path, overrides: dict) -> None:
    lines = "\n".join(
        f"| {r['variant']} | {r['seed']} | {r['heldout_s']:+.2f} | "
        f"{r['by_phase_s']['box']:+.2f} | {r['by_phase_s']['bubble']:+.2f} | "
        f"{r['by_phase_s']['wrap']:+.2f} | {100 * r['box_type_accuracy_t_b_4']:.0f}% |"
        for r in rows)
    settings = (f"default settings but {overrides} -- REDUCED" if overrides else
                "default settings otherwise, 100 iterations")
    dest.write_section(NAME, f"""
## Controlled experiments on the Q-learner (`benchmarks/studies/learner_diagnosis.py`)

The trainer's own Q-learning loop ({settings}) on the frozen
latents of `{vae_run}`; "taken" trains only the action the epsilon-greedy episode took (the
paper's DQN), "all" every action at every stored decision on its tabled outcome (the default
now); "truth" appends the true box type and position from t_b <= {TRUTH_FROM_T_B:g} s in the box
phase. Held-out time saved per phase [s]; box-type accuracy of the greedy item at the decision
nearest t_b = 4 s (test partners).

| variant | seed | held-out | box | bubble | wrap | box type at t_b 4 s |
| --- | --- | --- | --- | --- | --- | --- |
{lines}
""")


if __name__ == "__main__":
    P.exit_with(main)

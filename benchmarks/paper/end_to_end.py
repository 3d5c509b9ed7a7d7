"""Frozen encoder against end to end (``--end-to-end``): the default learner over 5 seeds, each
seed once with the VAE's encoder frozen after pretraining and once fine-tuned by the Q-loss.

    python benchmarks/paper/end_to_end.py --jobs 1 --frozen runs/paper     # the paper's protocol
    python benchmarks/paper/end_to_end.py --seeds 1 --iterations 4 --sessions 24 \\
        --out runs/e2e_check --frozen runs/frozen_check             # a reduced check

The end-to-end jobs are ``benchmarks/sweeps/learning.json``'s default exploration scheme with
``end_to_end=true`` (plus any ``--set``), in ``--out`` (default ``runs/e2e``); the frozen runs
are read from ``--frozen`` (default ``runs/paper``, the learning sweep's own folder: the same
seeds and settings but the encoder; they must be finished there). Writes
``end_to_end.{png,json}`` and the ``end_to_end`` block of its page into ``--out``
(``--publish``: the published ones): per seed the held-out time saved of both, by phase, the
paired difference, how far the encoder moved, and what the end-to-end parts cost.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.util.stats import ci95

NAME = "end_to_end"


def out_settings(costs: list[dict]) -> dict:
    """The end-to-end settings the runs report (the first run's; {} where none)."""
    return costs[0].get("settings") or {} if costs else {}


def _frozen(folder: Path, results: list) -> list[dict]:
    """The metrics of the frozen runs of the same seeds in ``folder`` (``seed-N``), checked to
    differ from the end-to-end jobs in the end-to-end settings only."""
    from hrc_sim.app.config import ADDED_LATER, RESUME_IGNORED, config_json
    from hrc_sim.app.run import METRICS, load_run_config

    out = []
    for job, _ in results:
        run = folder / f"seed-{job.overrides['seed']}"
        if not (run / METRICS).is_file():
            raise ValueError(f"{run}: no finished frozen run of seed {job.overrides['seed']} "
                             f"(python benchmarks/paper/learning.py --out {folder})")
        saved, mine = load_run_config(run), config_json(job.train_config(run))
        differ = [k for k in mine if k not in RESUME_IGNORED and k not in ADDED_LATER
                  and saved[k] != mine[k]]
        if differ or saved["end_to_end"]:
            raise ValueError(f"{run}: not the frozen twin of {job.name} "
                             f"({', '.join(differ) or 'end_to_end'} differ)")
        out.append(json.loads((run / METRICS).read_text()))
    return out


def _note(sweep) -> str:
    """The protocol sentence; ``end_to_end``, ``threads`` (1, as the frozen runs, so that the
    VAE cache gives the same pretrained VAE) and the default ``explore_act`` are not departures
    from the paper's protocol."""
    from dataclasses import replace

    jobs = [replace(j, overrides={k: v for k, v in j.overrides.items()
                                  if k not in ("end_to_end", "threads", "explore_act")
                                  or (k == "explore_act" and list(v) != [0.05, 0.05])})
            for j in sweep.jobs]
    _, note = P.reduced_note(replace(sweep, jobs=jobs))
    threads = sweep.jobs[0].overrides.get("threads")
    return note + (f", torch threads {threads}" if threads else "")


def _phase(m: dict, kind: str) -> float:
    return float(m["heldout_by_phase"][kind]["mean_reward_s"])


def main(argv: list[str] | None = None) -> int:
    ap = P.parser(NAME, __doc__, out=Path("runs/e2e"))
    ap.add_argument("--frozen", type=Path, default=Path("runs/paper"),
                    help="folder of the frozen-encoder runs of the same seeds")
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    if not any(s.startswith("end_to_end=") for s in args.set):
        args.set = [*args.set, "end_to_end=true"]
    # the default exploration scheme only (the learning sweep also has the uniform one)
    sweep = P.build_sweep("learning", args, {"explore_act": [[0.05, 0.05]]})
    results = P.run(sweep, args)
    note = _note(sweep)
    frozen = _frozen(args.frozen, results)
    e2e = [m for _, m in results]
    seeds = [j.overrides["seed"] for j, _ in results]
    fz = np.array([m["heldout_mean_reward_s"] for m in frozen])
    ee = np.array([m["heldout_mean_reward_s"] for m in e2e])
    diff = ee - fz
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    x = np.arange(1, P.curves(e2e).shape[1] + 1)
    P.band(ax, x, P.curves(frozen), "frozen encoder (held-out)")
    P.band(ax, x, P.curves(e2e), "end to end (held-out)")
    ax.axhline(np.mean([m["oracle_mean_reward_s"] for m in e2e]), ls="--", c="k", lw=1,
               label="oracle")
    P.finish_plot(dest, fig, ax, NAME, "iteration", "time saved per phase [s]",
                  f"Frozen vs end-to-end encoder, {note}")
    costs = [m.get("end_to_end", {}) for m in e2e]
    per_seed = [{"seed": s, "frozen_s": f["heldout_mean_reward_s"],
                 "e2e_s": m["heldout_mean_reward_s"], "e2e_ci95_s": m["heldout_ci95_s"],
                 "frozen_by_phase": {k: _phase(f, k) for k in ("box", "bubble", "wrap")},
                 "e2e_by_phase": {k: _phase(m, k) for k in ("box", "bubble", "wrap")},
                 "frozen_wall_s": f["wall_s"], "e2e_wall_s": m["wall_s"], "costs": c}
                for s, f, m, c in zip(seeds, frozen, e2e, costs, strict=True)]
    enc = [c.get("encoder_update_s", 0) / max(c.get("encoder_updates", 1), 1) for c in costs]
    ref = [c.get("refresh_s", 0) / max(c.get("refreshes", 1), 1) for c in costs]
    out = {"protocol": note, "settings": costs[0].get("settings"),
           "encoder_update_mean_s": float(np.mean(enc)), "encoding_mean_s": float(np.mean(ref)),
           "updates_per_run": int(round(np.mean([c.get("encoder_updates", 0) for c in costs])
                                        * (out_settings(costs).get("encoder_every", 1)))),
           "frozen_mean_s": float(fz.mean()), "frozen_std_s": float(fz.std()),
           "e2e_mean_s": float(ee.mean()), "e2e_std_s": float(ee.std()),
           "diff_mean_s": float(diff.mean()), "diff_ci95_s": ci95(diff),
           "per_seed": per_seed, "cost": P.cost_line(e2e)}
    P.save_json(dest, NAME, out)
    _section(dest, out, note)
    print(f"{NAME}: frozen {fz.mean():+.2f} ± {fz.std():.2f} s, end to end {ee.mean():+.2f} ± "
          f"{ee.std():.2f} s over {len(seeds)} seeds; {dest.describe()}")
    return 0


def _section(dest: O.Outputs, out: dict, note: str) -> None:
    rows = []
    for p in out["per_seed"]:
        c, fb, eb = p["costs"], p["frozen_by_phase"], p["e2e_by_phase"]
        rows.append(
            f"| {p['seed']} | {p['frozen_s']:+.2f} | {p['e2e_s']:+.2f} ± {p['e2e_ci95_s']:.2f} | "
            f"{fb['box']:+.2f} / {eb['box']:+.2f} | {fb['bubble']:+.2f} / {eb['bubble']:+.2f} | "
            f"{fb['wrap']:+.2f} / {eb['wrap']:+.2f} | {c.get('encoder_change', 0):.4f} | "
            f"{c.get('last_refresh_drift', 0):.2f} | "
            f"{p['frozen_wall_s']:.0f} / {p['e2e_wall_s']:.0f} | "
            f"{c.get('encoder_update_s', 0):.0f} ({c.get('encoder_updates', 0):.0f}) | "
            f"{c.get('refresh_s', 0) + c.get('final_encode_s', 0):.0f} |")
    s = out["settings"] or {}
    dest.write_section(NAME, f"""
## End to end: the Q-loss also trains the encoder (`benchmarks/paper/end_to_end.py`)

Run: {note}; timing rewards; held-out partners. Each seed twice: the VAE's encoder frozen after
pretraining (the default; the learning sweep's runs) and `--end-to-end` (same seed, same
pretrained VAE from the cache, then fine-tuned). Settings: encoder Adam at
{s.get('encoder_lr')} (the Q-network's is 1e-3; decayed with it), every
{s.get('encoder_every')}th minibatch update through the encoder, cached latents re-encoded every
{s.get('refresh_every')} iterations, VAE-loss weight {s.get('encoder_vae_weight')}.

| seed | frozen [s] | end to end [s] (95% CI) | box frozen / e2e | bubble | wrap \
| encoder change (rel. L2) | latent drift at the last refresh | wall frozen / e2e [s] \
| encoder updates [s] (count) | re-encoding [s] |
| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

Frozen **{out['frozen_mean_s']:+.2f} ± {out['frozen_std_s']:.2f} s**, end to end
**{out['e2e_mean_s']:+.2f} ± {out['e2e_std_s']:.2f} s**; paired difference (e2e - frozen)
{out['diff_mean_s']:+.2f} s (95% CI ± {out['diff_ci95_s']:.2f} over seeds). {out['cost']}.

Why this regulariser: a lower encoder learning rate, not the VAE loss (`--encoder-vae-weight`,
implemented, not measured at 5 seeds). Adam moves every weight by about its rate per step and
the encoder's last dense layer sums 4704 features, so the latents move fast: at 1e-4 with every
update through the encoder, 100 updates moved the training latents by 2.0 on average (latent
std 0.7-1.5 per dimension;
`python -m hrc_sim.train --end-to-end --iterations 4 --encoder-every 1 --refresh-every 2
--encoder-lr 1e-4`, its `last_refresh_drift`; that run's held-out score with the test split
re-encoded by its final encoder was -0.18 s, against +0.86 s on the test latents of two
iterations before); at 1e-5 the drift between two refreshes is the column above. "Latent
drift" = mean |latent change| of the training windows at the last re-encoding;
"encoder change" = relative L2 distance of the encoder's weights from the pretrained ones.
Cost: an update through the encoder took {out['encoder_update_mean_s']:.2f} s on average on
this shared machine, against ~5 ms on cached latents, so sending all {out['updates_per_run']}
updates of a run through it would add ~{out['encoder_update_mean_s'] * out['updates_per_run']
* 0.9 / 60:.0f} min per run; a re-encoding of both
splits (~50k windows) took {out['encoding_mean_s']:.0f} s (test split only, at the end: ~8 s).
The rest is the frozen run's work. The wall times of the two columns are not a controlled
comparison: the frozen runs and the end-to-end ones each ran beside other jobs on the same
2 cores.
""")


if __name__ == "__main__":
    P.exit_with(main)

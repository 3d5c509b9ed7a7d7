"""The beta of the beta-VAE (weight of eq. 1's KL term): 0.25, 1 and 4, 5 seeds, all else default.

    python benchmarks/paper/beta_sweep.py --jobs 2     # 10 new runs; beta = 1 are the default runs
    python benchmarks/paper/beta_sweep.py --seeds 2 --iterations 5 --sessions 24   # a reduced check

The sweep the default beta is chosen from. Every beta pretrains its own VAE (beta
is part of the VAE's settings, hence of its cache key); the Q-learning is the default's. The
beta = 1 jobs are the default runs ``runs/paper/seed-N`` (shared with ``learning.py``).
Per beta: final held-out time saved per phase, mean ± std over seeds, the 95% interval of the
mean (Student t over seeds), the per-phase means, and the difference to beta = 1 paired by seed
(same data, same seed) with its 95% interval: a beta counts as better only if that interval
lies above 0. Writes ``beta_sweep.{png,json}`` and the ``beta_sweep`` block of its page
into ``--out`` (``--publish``: the published ones).
"""

from __future__ import annotations

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.util.stats import ci95

NAME = "beta_sweep"
PHASES = ("box", "bubble", "wrap")


def _by_beta(by_beta: dict[float, dict[int, dict]], ref: float) -> tuple[dict, list, list]:
    """Per beta: the held-out figures over seeds and the paired difference to ``ref``; with
    the table's rows and the per-seed rows."""
    betas, out = sorted(by_beta), {}
    rows, seed_rows = [], []
    for beta in betas:
        runs = by_beta[beta]
        seeds = sorted(runs)
        final = np.array([runs[s]["heldout_mean_reward_s"] for s in seeds])
        phase = {ph: np.array([runs[s]["heldout_by_phase"][ph]["mean_reward_s"] for s in seeds])
                 for ph in PHASES}
        common = [s for s in seeds if s in by_beta[ref]]
        diff = np.array([runs[s]["heldout_mean_reward_s"]
                         - by_beta[ref][s]["heldout_mean_reward_s"] for s in common])
        o = out[str(beta)] = {
            "seeds": seeds, "heldout_s": final.tolist(), "mean_s": float(final.mean()),
            "std_s": float(final.std()), "ci95_s": ci95(final),
            "phase_mean_s": {ph: float(v.mean()) for ph, v in phase.items()},
            "phase_per_seed_s": {ph: v.tolist() for ph, v in phase.items()},
            "min_box_s": float(phase["box"].min()),
            "minus_reference_mean_s": float(diff.mean()) if diff.size else float("nan"),
            "minus_reference_ci95_s": ci95(diff),
            "wall_s": [runs[s]["wall_s"] for s in seeds],
            "vae": [runs[s].get("vae", "not recorded") for s in seeds]}
        d = ("(reference)" if beta == ref else
             f"{o['minus_reference_mean_s']:+.2f} ± {o['minus_reference_ci95_s']:.2f}")
        rows.append(f"| {beta:g} | {len(seeds)} | {o['mean_s']:+.2f} ± {o['std_s']:.2f} | "
                    f"± {o['ci95_s']:.2f} | " + " | ".join(
                        f"{o['phase_mean_s'][ph]:+.2f}" for ph in PHASES)
                    + f" | {o['min_box_s']:+.2f} | {d} |")
        seed_rows.append(f"| {beta:g} | " + " | ".join(
            f"{runs[s]['heldout_mean_reward_s']:+.2f} ({phase['box'][i]:+.2f})"
            for i, s in enumerate(seeds)) + " |")
    return out, rows, seed_rows


def _plot(dest: O.Outputs, out: dict, results: list, note: str) -> None:
    """Each beta's seeds and their mean with its 95% interval, against the oracle."""
    betas = [float(b) for b in out["betas"]]
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(5.6, 3.8))
    for i, beta in enumerate(betas):
        o = out["betas"][str(beta)]
        ax.plot(np.full(len(o["heldout_s"]), i) + np.linspace(-0.08, 0.08, len(o["heldout_s"])),
                o["heldout_s"], "o", c="C0", alpha=0.6, label="seeds" if i == 0 else None)
        ax.errorbar([i], [o["mean_s"]], yerr=[o["ci95_s"]], fmt="s", c="k", capsize=4,
                    label="mean, 95% CI" if i == 0 else None)
    ax.axhline(float(np.mean([m["oracle_mean_reward_s"] for _, m in results])), ls="--", c="k",
               lw=1, label="oracle")
    ax.set_xticks(range(len(betas)), [f"{b:g}" for b in betas])
    P.finish_plot(dest, fig, ax, NAME, "beta (KL weight of the VAE)",
                  "held-out time saved per phase [s]", f"beta sweep, {note}")


def _section(dest: O.Outputs, out: dict, rows: list, seed_rows: list, seeds: list,
             note: str) -> None:
    """The ``beta_sweep`` block: the table, the per-seed rows and the verdict."""
    ref, better = out["reference_beta"], out["better_than_reference_beyond_noise"]
    seeds_hdr = " | ".join(f"seed {s}" for s in seeds)
    verdict = (f"beta = {', '.join(f'{b:g}' for b in better)} is better than beta = {ref:g} "
               "beyond seed noise (paired 95% interval above 0)." if better else
               f"No beta is better than beta = {ref:g} beyond seed noise (every paired "
               "95% interval of the difference reaches 0 or below): the default stays "
               f"beta = {ref:g}.")
    dest.write_section(NAME, f"""
## beta sweep: the KL weight of the VAE (`benchmarks/paper/beta_sweep.py`)

Run: {note}; timing rewards, every other setting the default learner's; each beta pretrains its
own VAE (beta = 1: the default runs of `learning.py`). Final held-out time saved per phase
(greedy policy, test partners). 95% CI: Student t over seeds; "- beta {ref:g}": the difference
to beta = {ref:g}, paired by seed, with its 95% CI.

| beta | seeds | held-out [s] (mean ± std) | 95% CI of the mean | box | bubble | wrap \
| worst seed's box | - beta {ref:g} [s] |
| --- | --- | --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

Per seed, held-out (box phase):

| beta | {seeds_hdr} |
| --- | {' | '.join('---' for _ in seeds)} |
{chr(10).join(seed_rows)}

{verdict} {out['cost']}. ![beta sweep]({dest.link(NAME + '.png')})
""")


def main(argv: list[str] | None = None) -> int:
    args = P.parser(NAME, __doc__).parse_args(argv)
    dest = O.outputs(args)
    sweep = P.build_sweep(NAME, args)
    results = P.run(sweep, args)
    _, note = P.reduced_note(sweep)
    by_beta: dict[float, dict[int, dict]] = {}
    for job, m in results:
        by_beta.setdefault(float(job.overrides["beta"]), {})[job.overrides["seed"]] = m
    betas = sorted(by_beta)
    ref = 1.0 if 1.0 in by_beta else betas[0]
    out: dict = {"protocol": note, "reference_beta": ref, "betas": {}}
    out["betas"], rows, seed_rows = _by_beta(by_beta, ref)
    better = [b for b in betas if b != ref
              and out["betas"][str(b)]["minus_reference_mean_s"]
              - out["betas"][str(b)]["minus_reference_ci95_s"] > 0]
    out["better_than_reference_beyond_noise"] = better
    out["cost"] = P.cost_line([m for _, m in results])
    _plot(dest, out, results, note)
    P.save_json(dest, NAME, out)
    _section(dest, out, rows, seed_rows, sorted(by_beta[betas[0]]), note)
    print(f"{NAME}: " + ", ".join(f"beta {b:g}: {out['betas'][str(b)]['mean_s']:+.2f} ± "
                                  f"{out['betas'][str(b)]['std_s']:.2f}" for b in betas)
          + f"; {dest.describe()}")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

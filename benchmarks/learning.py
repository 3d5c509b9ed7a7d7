"""The default learner over 5 seeds: final held-out time saved against the oracle and random.

    python benchmarks/learning.py                # 5 seeds of `python -m hrc_sim.train`'s defaults
    python benchmarks/learning.py --seeds 2 --iterations 20 --sessions 24   # a reduced check

Targets (issue 6): held-out mean time saved per phase >= 70% of the oracle's and far above
random; the default run finishes in under 10 minutes on a 2-core machine. The jobs are the
default configuration and live in ``runs/paper`` beside the paper-figure runs (Fig. 4's latent
16 x hidden 64 and Fig. 5's unsupervised VAE are the same runs). Writes
``results/learning.{png,json}`` and the ``learning`` section of RESULTS.md.
"""

from __future__ import annotations

import _paper as P
import numpy as np

NAME = "learning"


def main(argv: list[str] | None = None) -> int:
    args = P.parser(NAME, __doc__).parse_args(argv)
    sweep = P.build_sweep("learning", args)
    results = P.run(sweep, args)
    _, note = P.reduced_note(sweep)
    ms = [m for _, m in results]
    final = np.array([m["heldout_mean_reward_s"] for m in ms])
    oracle = np.array([m["oracle_mean_reward_s"] for m in ms])
    rand = np.array([m["random_mean_reward_s"] for m in ms])
    frac = final / oracle
    walls = np.array([m["wall_s"] for m in ms])
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    ys = P.curves(ms)
    x = np.arange(1, ys.shape[1] + 1)
    P.band(ax, x, ys, "held-out partners")
    P.band(ax, x, P.curves(ms, "mean_reward_s"), "training partners")
    ax.axhline(oracle.mean(), ls="--", c="k", lw=1, label="oracle")
    ax.axhline(0, ls=":", c="grey", lw=1, label="reactive")
    P.finish_plot(fig, ax, NAME, "iteration", "time saved per phase [s]",
                  f"Learning curve (greedy policy), {note}")
    out = {"protocol": note, "seeds": len(ms), "heldout_mean_s": float(final.mean()),
           "heldout_std_s": float(final.std()), "fraction_of_oracle_mean": float(frac.mean()),
           "oracle_mean_s": float(oracle.mean()), "random_mean_s": float(rand.mean()),
           "per_seed": [{"seed": j.overrides["seed"], "heldout_s": m["heldout_mean_reward_s"],
                         "ci95_s": m["heldout_ci95_s"], "wall_s": m["wall_s"]}
                        for j, m in results],
           "cost": P.cost_line(ms)}
    P.save_json(NAME, out)
    rows = "\n".join(f"| {p['seed']} | {p['heldout_s']:+.2f} ± {p['ci95_s']:.2f} | "
                     f"{p['wall_s']:.0f} |" for p in out["per_seed"])
    if not args.no_results_md:
        P.write_section(NAME, f"""
## The default learner over seeds (`benchmarks/learning.py`)

Run: {note}; timing rewards. Held-out = the test partners (never trained on), greedy policy.

| seed | held-out time saved per phase [s] (95% CI) | wall [s] |
| --- | --- | --- |
{rows}

Mean ± std over seeds: **{final.mean():+.2f} ± {final.std():.2f} s**, i.e.
{100 * frac.mean():.0f}% of the oracle's {oracle.mean():.2f} s (target: 70%); random
{rand.mean():+.2f} s; reactive 0 by construction. The oracle knows the truth at the first
decision, which the motion does not reveal that early (`benchmarks/information.py`), so it is an
upper bound no policy reaching its decisions from the motion can attain. Paper: 3.4 s per phase
(its rewards are the fixed table's larger caps). {out['cost']}; mean {walls.mean():.0f} s per
run. ![learning](results/{NAME}.png)
""")
    print(f"{NAME}: {len(ms)} runs, held-out {final.mean():+.2f} ± {final.std():.2f} s "
          f"({100 * frac.mean():.0f}% of oracle)")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

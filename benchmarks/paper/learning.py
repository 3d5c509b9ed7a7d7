"""The default learner over 5 seeds: final held-out time saved against the oracle and random.

    python benchmarks/paper/learning.py            # 5 seeds of `python -m hrc_sim.train`'s defaults
    python benchmarks/paper/learning.py --seeds 2 --iterations 20 --sessions 24   # a reduced check
    python benchmarks/paper/learning.py --only-default   # without the uniform exploration runs

Targets: held-out mean time saved per phase >= 70% of the oracle's and far above
random; the default run finishes in under 10 minutes on a 2-core machine. The jobs are the
default configuration (the timing rewards, latent 32 x LSTM 128) and live in ``runs/paper``
beside the paper-figure runs; Fig. 6 shares them. Both exploration schemes run:
the default (an exploratory decision acts with probability 0.05,
``explore_act=(0.05, 0.05)``) and uniformly random exploratory actions
(``explore_act=(0.833, 0.833)``: 5 of the 6 actions act, textbook epsilon-greedy); the headline
and the per-seed table are the default's. Writes ``learning.{png,json}`` and the ``learning``
block of its page into ``--out`` (``--publish``: the published ones, the README's figure
among them).
"""

from __future__ import annotations

import _paper
import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.util.stats import ci95

NAME = "learning"
def _scheme_rows(all_results: list) -> tuple[list[dict], str]:
    """Per exploration scheme: mean, std, 95% CI over seeds, box phase; and the table rows."""
    out, rows = [], []
    for scheme in sorted({tuple(_paper.scheme(j)) for j, _ in all_results}):
        ms = [(j.overrides["seed"], m) for j, m in all_results if tuple(_paper.scheme(j)) == scheme]
        final = np.array([m["heldout_mean_reward_s"] for _, m in ms])
        box = np.array([m["heldout_by_phase"]["box"]["mean_reward_s"] for _, m in ms])
        name = ("default: act with p 0.05" if list(scheme) == _paper.DEFAULT_SCHEME else
                "uniform random actions" if list(scheme) == _paper.UNIFORM_SCHEME else "other")
        out.append({"explore_act": list(scheme), "name": name, "seeds": [s for s, _ in ms],
                    "heldout_s": final.tolist(), "box_s": box.tolist(),
                    "mean_s": float(final.mean()), "std_s": float(final.std()),
                    "ci95_s": ci95(final)})
        per_seed = ", ".join(f"{f:+.2f} ({b:+.2f})" for f, b in zip(final, box, strict=True))
        rows.append(f"| {name} | ({scheme[0]:g}, {scheme[1]:g}) | {len(ms)} | "
                    f"{final.mean():+.2f} ± {final.std():.2f} | ± {ci95(final):.2f} | "
                    f"{per_seed} |")
    return out, "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = P.parser(NAME, __doc__)
    ap.add_argument("--only-default", action="store_true",
                    help="only the default exploration scheme (no uniform-exploration runs)")
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    sweep = P.build_sweep("learning", args, {"explore_act": [_paper.DEFAULT_SCHEME]}
                          if args.only_default else None)
    all_results = P.run(sweep, args)
    _, note = P.reduced_note(sweep)
    results = [(j, m) for j, m in all_results if _paper.scheme(j) == _paper.DEFAULT_SCHEME]
    others = [(j, m) for j, m in all_results if _paper.scheme(j) != _paper.DEFAULT_SCHEME]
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
    if others:
        P.band(ax, x, P.curves([m for _, m in others]), "held-out, uniform random exploration")
    ax.axhline(oracle.mean(), ls="--", c="k", lw=1, label="oracle")
    ax.axhline(0, ls=":", c="grey", lw=1, label="reactive")
    P.finish_plot(dest, fig, ax, NAME, "iteration", "time saved per phase [s]",
                  f"Learning curve (greedy policy), {note}")
    out = {"protocol": note, "seeds": len(ms), "heldout_mean_s": float(final.mean()),
           "heldout_std_s": float(final.std()), "fraction_of_oracle_mean": float(frac.mean()),
           "oracle_mean_s": float(oracle.mean()), "random_mean_s": float(rand.mean()),
           "per_seed": [{"seed": j.overrides["seed"], "heldout_s": m["heldout_mean_reward_s"],
                         "ci95_s": m["heldout_ci95_s"], "wall_s": m["wall_s"]}
                        for j, m in results],
           "cost": P.cost_line(ms)}
    schemes, scheme_rows = _scheme_rows(all_results)
    out["exploration_schemes"] = schemes
    P.save_json(dest, NAME, out)
    rows = "\n".join(f"| {p['seed']} | {p['heldout_s']:+.2f} ± {p['ci95_s']:.2f} | "
                     f"{p['wall_s']:.0f} |" for p in out["per_seed"])
    dest.write_section(NAME, f"""
## The default learner over seeds (`benchmarks/paper/learning.py`)

Run: {note}; {_paper.setting(results[0][0])}.
Held-out = the test partners (never trained on), greedy policy.

| seed | held-out time saved per phase [s] (95% CI) | wall [s] |
| --- | --- | --- |
{rows}

Mean ± std over seeds: **{final.mean():+.2f} ± {final.std():.2f} s**, i.e.
{100 * frac.mean():.0f}% of the oracle's {oracle.mean():.2f} s (target: 70%); random
{rand.mean():+.2f} s; reactive 0 by construction. The oracle knows the truth at the first
decision, which the motion does not reveal that early (`benchmarks/studies/information.py`), so
it is an upper bound no policy reaching its decisions from the motion can attain. Paper: 3.4 s per
phase (its rewards are the fixed table's larger caps). {out['cost']}; mean {walls.mean():.0f} s per
run. ![learning]({dest.link(NAME + '.png')})

Exploration schemes, everything else default: an exploratory decision (probability
epsilon, 1 falling linearly to 0.05 over the first 30% of the iterations) acts with probability
`explore_act` and otherwise waits; the uniform scheme acts with 5/6, i.e. a uniformly random
one of the 6 actions (textbook epsilon-greedy). 95% CI of the mean: Student t over seeds.

| scheme | explore_act | seeds | held-out [s] (mean ± std) | 95% CI | per seed (box phase) |
| --- | --- | --- | --- | --- | --- |
{scheme_rows}
""")
    print(f"{NAME}: {len(ms)} runs, held-out {final.mean():+.2f} ± {final.std():.2f} s "
          f"({100 * frac.mean():.0f}% of oracle); {dest.describe()}")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

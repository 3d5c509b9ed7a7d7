"""Paper Fig. 5: Q-learning on the VAE with and without the supervised auxiliary loss.

    python benchmarks/paper/paper_fig5.py                    # 5 seeds, the default learner
    python benchmarks/paper/paper_fig5.py --seeds 2 --iterations 5 --sessions 24 \\
        --set vae_windows=1000

Without the auxiliary loss (``aux_weight`` 0) the run is the default configuration, shared with
``learning.py``'s and Fig. 6's runs in ``runs/paper``. With it (``--aux-weight``,
default 1.0) the VAE also classifies the annotated activity of each window
(:data:`hrc_sim.app.train.ACTIVITIES`) from its latent mean. Writes ``paper_fig5.{png,json}``
and the ``paper_fig5`` block of its page into ``--out`` (``--publish``: the published
ones).
"""

from __future__ import annotations

import _paper
import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P

NAME = "paper_fig5"


def main(argv: list[str] | None = None) -> int:
    ap = P.parser(NAME, __doc__)
    ap.add_argument("--aux-weight", type=float, default=1.0)
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    sweep = P.build_sweep(NAME, args, {"aux_weight": [0.0, args.aux_weight]})
    results = P.run(sweep, args)
    _, note = P.reduced_note(sweep)
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    out, rows = {"protocol": note, "variants": []}, []
    for w, label in ((0.0, "unsupervised VAE"), (args.aux_weight, "VAE + auxiliary loss")):
        ms = [m for j, m in results if float(j.overrides["aux_weight"]) == w]
        ys = P.curves(ms)
        P.band(ax, np.arange(1, ys.shape[1] + 1), ys, label)
        final = np.array([m["heldout_mean_reward_s"] for m in ms])
        out["variants"].append({"aux_weight": w, "seeds": len(ms),
                                "heldout_mean_s": float(final.mean()),
                                "heldout_std_s": float(final.std()),
                                "curve_mean": ys.mean(0).tolist(), "curve_std": ys.std(0).tolist()})
        rows.append(f"| {label} (aux weight {w:g}) | {len(ms)} | {final.mean():+.2f} ± "
                    f"{final.std():.2f} |")
    ax.axhline(_paper.PAPER_RL_S, ls="--", c="k", lw=1, label="paper: 3.4 s")
    ax.axhline(0, ls=":", c="grey", lw=1)
    P.finish_plot(dest, fig, ax, NAME, "iteration", "held-out time saved per phase [s]",
                  f"Fig. 5: {note}")
    out["cost"] = P.cost_line([m for _, m in results])
    P.save_json(dest, NAME, out)
    a, b = out["variants"]
    dest.write_section(NAME, f"""
## Fig. 5: with and without the supervised auxiliary loss (`benchmarks/paper/paper_fig5.py`)

Run: {note}. Final held-out mean time saved per phase, mean ± std over seeds.

| representation | seeds | held-out [s] |
| --- | --- | --- |
{chr(10).join(rows)}

Difference (auxiliary - unsupervised): {b['heldout_mean_s'] - a['heldout_mean_s']:+.2f} s.
Paper: the auxiliary loss does not improve Q-learning (the unsupervised representation is rich
enough). Our labels are the generator's annotations (6 activities: box type x position while
carrying, bubble, wrap). {out['cost']}. ![fig5]({dest.link(NAME + '.png')})
""")
    print(f"{NAME}: {len(results)} runs; {dest.describe()}")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

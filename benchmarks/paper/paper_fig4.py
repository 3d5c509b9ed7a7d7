"""Paper Fig. 4: learning curves for VAE latent sizes x LSTM hidden sizes, mean +- std over seeds.

    python benchmarks/paper/paper_fig4.py                       # the paper's protocol (45 runs)
    python benchmarks/paper/paper_fig4.py --seeds 2 --iterations 5 --sessions 24 \\
        --latent 8 16 --hidden 64 --set vae_windows=1000  # a reduced check

Grid and seeds: ``benchmarks/sweeps/paper_fig4.json`` (latent {8, 16, 32} x hidden {32, 64, 128}, 5
seeds); ``--latent``/``--hidden`` pick a sub-grid. Curves: the greedy policy's mean reward per
phase on the held-out partners after each iteration. Writes ``paper_fig4.{png,json}`` and the
``paper_fig4`` block of its page into ``--out`` (``--publish``: the published ones).
"""

from __future__ import annotations

import _paper
import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P

NAME = "paper_fig4"


def main(argv: list[str] | None = None) -> int:
    ap = P.parser(NAME, __doc__)
    ap.add_argument("--latent", type=int, nargs="+", default=[8, 16, 32])
    ap.add_argument("--hidden", type=int, nargs="+", default=[32, 64, 128])
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    sweep = P.build_sweep(NAME, args, {"latent_dim": args.latent, "lstm_hidden": args.hidden})
    results = P.run(sweep, args)
    full, note = P.reduced_note(sweep)
    full = full and args.latent == [8, 16, 32] and args.hidden == [32, 64, 128]
    plt = P.pyplot()
    fig, axes = plt.subplots(1, len(args.latent), figsize=(4.2 * len(args.latent), 3.6),
                             sharey=True, squeeze=False)
    table, out = [], {"protocol": note, "full_protocol": full, "configs": []}
    for ax, lat in zip(axes[0], args.latent, strict=True):
        for hid in args.hidden:
            ms = [m for j, m in results if j.overrides["latent_dim"] == lat
                  and j.overrides["lstm_hidden"] == hid]
            if not ms:
                continue
            ys = P.curves(ms)
            x = np.arange(1, ys.shape[1] + 1)
            P.band(ax, x, ys, f"LSTM {hid}")
            final = np.array([m["heldout_mean_reward_s"] for m in ms])
            oracle = float(np.mean([m["oracle_mean_reward_s"] for m in ms]))
            out["configs"].append({"latent_dim": lat, "lstm_hidden": hid, "seeds": len(ms),
                                   "heldout_mean_s": float(final.mean()),
                                   "heldout_std_s": float(final.std()),
                                   "oracle_s": oracle, "curve_mean": ys.mean(0).tolist(),
                                   "curve_std": ys.std(0).tolist(),
                                   "wall_s": [m["wall_s"] for m in ms]})
            table.append(f"| {lat} | {hid} | {len(ms)} | {final.mean():+.2f} ± {final.std():.2f}"
                         f" | {oracle:.2f} |")
        ax.axhline(_paper.PAPER_RL_S, ls="--", c="k", lw=1, label="paper: 3.4 s")
        ax.axhline(0, ls=":", c="grey", lw=1)
        ax.set_title(f"VAE latent {lat}")
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("held-out time saved per phase [s]")
    axes[0][-1].legend(fontsize=8, loc="lower right")
    fig.suptitle(P.wrap(f"Fig. 4 ({'full' if full else 'reduced'}): {note}", 160), fontsize=8)
    fig.tight_layout()
    P.save_fig(dest, fig, NAME)
    all_m = [m for _, m in results]
    out["cost"] = P.cost_line(all_m)
    out["reward_model"] = all_m[0]["reward_model"]
    P.save_json(dest, NAME, out)
    dest.write_section(NAME, f"""
## Fig. 4: latent size x LSTM hidden size (`benchmarks/paper/paper_fig4.py`)

Run: {note}. Reward model: {out['reward_model']}. Final held-out mean time saved per phase
(greedy policy, test partners), mean ± std over seeds; the oracle acts rightly at the first
decision.

| latent | LSTM hidden | seeds | held-out [s] | oracle [s] |
| --- | --- | --- | --- | --- |
{chr(10).join(table)}

Paper: about 3.4 s saved per phase, little effect of the hidden size, a slight one of the latent
size. {out['cost']}. ![fig4]({dest.link(NAME + '.png')})
""")
    print(f"{NAME}: {len(results)} runs; {dest.describe()}")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

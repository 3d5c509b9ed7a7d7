"""The table, figure and page of ``adaptation.py`` from its rows.

    python benchmarks/adaptation/adaptation_report.py [--out DIR] [--publish]

rewrites them from the rows (``adaptation.json``) in ``--out``, as ``python
benchmarks/adaptation/adaptation.py --summary`` does; ``adaptation.py`` calls :func:`report`
itself. The text of the block is ``adaptation_page.py``'s.
"""

from __future__ import annotations

import json

import _adaptation as A
import adaptation_page as G
import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.util.stats import ci95


def _mci(x) -> list:
    """[mean, 95% CI half-width, n] of ``x``."""
    x = np.asarray(x, dtype=float)
    return [float(x.mean()), ci95(x), int(x.size)]


def _ratio(rs: list[dict], n: int = 8) -> float:
    """(mean RL score after n - mean zero-shot) / (mean specialist - mean zero-shot)."""
    zero = np.mean([A.at(r["rl"], 0) for r in rs])
    spec = np.mean([r["specialist"]["mean_reward_s"] for r in rs])
    if spec - zero <= 0.05:
        return float("nan")  # no gap to recover
    return float((np.mean([A.at(r["rl"], n) for r in rs]) - zero) / (spec - zero))


def _bootstrap_ratio(rs: list[dict], n: int = 8, reps: int = 2000) -> list[float]:
    """95% percentile interval of :func:`_ratio`, resampling whole runs (their partners kept
    together), 2000 resamples, seed 0."""
    runs = sorted({r["run"] for r in rs})
    if len(runs) < 2:
        return [float("nan"), float("nan")]
    by_run = {u: [r for r in rs if r["run"] == u] for u in runs}
    rng = np.random.default_rng(0)
    vals = []
    for _ in range(reps):
        pick = [r for u in rng.choice(runs, size=len(runs)) for r in by_run[u]]
        vals.append(_ratio(pick, n))
    lo, hi = np.nanpercentile(vals, [2.5, 97.5])
    return [float(lo), float(hi)]


def headline(rows: list[dict], novel: tuple[str, ...]) -> dict:
    """The numbers the issue's targets name, over the novel partners' (run, partner) rows."""
    nv = [r for r in rows if r["partner"] in novel and "rl" in r]
    every = [r for r in rows if "rl" in r]
    out: dict = {"novel_rows": len(nv), "rows": len(every)}
    if not nv:
        return out
    train0 = np.array([A.at(r["rl"], 0, "training_partners") for r in nv])
    zero = np.array([A.at(r["rl"], 0) for r in nv])
    out["zero_shot_gap_s"] = float(np.mean(train0 - zero))
    out["zero_shot_gap_ci95_s"] = ci95(train0 - zero)
    out["zero_shot_gap_by_partner_s"] = {
        p: _mci([A.at(r["rl"], 0, "training_partners") - A.at(r["rl"], 0) for r in nv
                 if r["partner"] == p]) for p in novel if any(r["partner"] == p for r in nv)}
    rec = np.array([A.recovery(r) for r in nv])
    out["recovery_at_8_mean"] = float(np.nanmean(rec)) if np.isfinite(rec).any() else None
    out["recovery_at_8_of_means"] = _ratio(nv, 8)
    out["recovery_at_8_of_means_ci95"] = _bootstrap_ratio(nv, 8)
    out["recovery_at_16_of_means"] = _ratio(nv, 16)
    per_run = [_ratio([r for r in nv if r["run"] == u], 8) for u in sorted({r["run"] for r in nv})]
    out["recovery_at_8_by_run"] = per_run
    out["recovery_at_8_over_runs"] = _mci(per_run)
    orc = [(A.at(r["rl"], 8) - A.at(r["rl"], 0), A.at(r["rl"], 16) - A.at(r["rl"], 0),
            r["oracle_s"] - A.at(r["rl"], 0)) for r in nv if "oracle_s" in r]
    if orc:
        g8, g16, room = (np.array(x) for x in zip(*orc, strict=True))
        out["oracle_gap_closed_at_8"] = float(g8.mean() / room.mean())
        out["oracle_gap_closed_at_16"] = float(g16.mean() / room.mean())
        out["oracle_rows"] = len(orc)
    both = [r for r in nv if "supervised" in r]
    if both:
        d8 = [(A.at(r["rl"], 8) - A.at(r["rl"], 0)) - (A.at(r["supervised"], 8)
                                                   - A.at(r["supervised"], 0)) for r in both]
        s8 = [A.at(r["rl"], 8) - A.at(r["supervised"], 8) for r in both]
        out["rl_minus_supervised_gain_at_8_s"] = [float(np.mean(d8)), ci95(d8), len(d8)]
        out["rl_minus_supervised_score_at_8_s"] = [float(np.mean(s8)), ci95(s8), len(s8)]
        out["rl_minus_supervised_gain_s"] = {
            n: _mci([(A.at(r["rl"], n) - A.at(r["rl"], 0))
                     - (A.at(r["supervised"], n) - A.at(r["supervised"], 0)) for r in both])
            for n in (1, 2, 4, 8, 16)}
        out["supervised_gain_s"] = {n: _mci([A.at(r["supervised"], n) - A.at(r["supervised"], 0)
                                             for r in both]) for n in (1, 2, 4, 8, 16)}
        out["rl_gain_s"] = {n: _mci([A.at(r["rl"], n) - A.at(r["rl"], 0) for r in both])
                            for n in (1, 2, 4, 8, 16)}
        out["supervised_forgetting_s"] = _mci([r["supervised"]["forgetting_s"]["mean_s"]
                                               for r in rows if "supervised" in r])
    fg = np.array([r["rl"]["forgetting_s"]["mean_s"] for r in every])
    out["forgetting_mean_s"], out["forgetting_max_s"] = float(fg.mean()), float(fg.max())
    out["forgetting_s"] = _mci(fg)
    out["forgetting_novel_s"] = _mci([r["rl"]["forgetting_s"]["mean_s"] for r in nv])
    out["forgetting_by_partner_s"] = {
        p: _mci([r["rl"]["forgetting_s"]["mean_s"] for r in every if r["partner"] == p])
        for p in sorted({r["partner"] for r in every}, key=lambda p: int(p[1:]))}
    out["forgetting_rows_within_0.2"] = int((fg <= 0.2).sum())
    along = [max(A.at(r["rl"], 0, "training_partners") - c["training_partners"]["mean_reward_s"]
                 for c in r["rl"]["curve"]) for r in every]
    out["forgetting_worst_along_the_way_s"] = float(max(along))
    wall = np.array([r["rl"]["wall_s"] + r["prepare_s"] + r["prepare_old_s"] for r in every])
    out["rl_wall_s_mean"], out["rl_wall_s_max"] = float(wall.mean()), float(wall.max())
    cpu = [r["rl"]["cpu_s"] + r["prepare_cpu_s"] + r["prepare_old_cpu_s"] for r in every
           if "cpu_s" in r["rl"] and "prepare_cpu_s" in r]
    out["rl_cpu_s_mean"] = float(np.mean(cpu)) if cpu else None
    out["rl_cpu_s_max"] = float(np.max(cpu)) if cpu else None
    upd = [r["rl"]["cpu_s"] for r in every if "cpu_s" in r["rl"]]
    out["rl_update_cpu_s_mean"] = float(np.mean(upd)) if upd else None
    return out


def _mean_ci(rs: list[dict], method: str, key: str, xs: list[int]) -> tuple[list, list]:
    """Mean over runs at each point; the 95% CI over runs, or the episodes' CI for one run."""
    ys = np.array([[A.at(r[method], n, key) for n in xs] for r in rs])
    if len(rs) > 1:
        return list(ys.mean(axis=0)), [ci95(ys[:, k]) for k in range(len(xs))]
    ci = [next(c[key]["ci95_s"] for c in rs[0][method]["curve"] if c["sessions"] == n)
          for n in xs]
    return list(ys[0]), ci


def plot(dest: O.Outputs, rows: list[dict], novel: tuple[str, ...]) -> None:
    """Left: each partner's score as its sessions come (RL solid, supervised dotted, the
    specialist a cross at 16). Right: the training partners' score meanwhile (forgetting)."""
    plt = P.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.6), dpi=110, sharey=True)
    xs = [0, 1, 2, 4, 8, 16]
    partners = sorted({r["partner"] for r in rows if "rl" in r}, key=lambda p: int(p[1:]))
    for k, p in enumerate(partners):
        rs = [r for r in rows if r["partner"] == p and "rl" in r]
        color = f"C{k}"
        m, c = _mean_ci(rs, "rl", "partner", xs)
        axes[0].errorbar(xs, m, yerr=c, marker="o", capsize=3, color=color,
                         label=f"{p} RL ({len(rs)} run)")
        sup = [r for r in rs if "supervised" in r]
        if sup:
            m, c = _mean_ci(sup, "supervised", "partner", xs)
            axes[0].errorbar(xs, m, yerr=c, marker="s", capsize=3, color=color, ls=":",
                             label=f"{p} supervised")
        axes[0].plot([16], [np.mean([r["specialist"]["mean_reward_s"] for r in rs])], "x",
                     ms=10, mew=2, color=color)
        m, c = _mean_ci(rs, "rl", "training_partners", xs)
        axes[1].errorbar(xs, m, yerr=c, marker="o", capsize=3, color=color,
                         label=f"while adapting to {p}")
    axes[0].plot([], [], "kx", ms=10, mew=2, label="specialist (16 sessions, from scratch)")
    for ax, title in ((axes[0], "the new partner (held-out sessions)"),
                      (axes[1], "the training partners (forgetting)")):
        ax.set_xscale("symlog", base=2, linthresh=1)
        ax.set_xticks(xs, [str(x) for x in xs])
        ax.axhline(0.0, c="grey", ls=":", lw=1)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("sessions of the new partner seen")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3)
    axes[0].set_ylabel("mean time saved per phase [s], 95% CI")
    fig.tight_layout()
    P.save_fig(dest, fig, "adaptation")


def report(dest: O.Outputs, saved: dict, novel: tuple[str, ...]) -> None:
    """Figure, headline numbers (into the JSON) and the page's block, into ``dest``; the
    tuning rows it quotes are the published ones (``adaptation_tune.py --publish``)."""
    rows = saved.get("rows", [])
    if not rows:
        print("no rows yet")
        return
    plot(dest, rows, novel)
    h = headline(rows, novel)
    partners = sorted({r["partner"] for r in rows}, key=lambda p: int(p[1:]))
    runs = sorted({r["run"] for r in rows})
    table = G.partner_table(rows, partners)
    print(table)
    print(h)
    P.save_json(dest, "adaptation", {**{k: v for k, v in saved.items() if k != "generated"},
                                     "headline": h})
    tune_path = P.RESULTS_DIR / "adaptation_tune.json"
    tune = json.loads(tune_path.read_text()) if tune_path.is_file() else None
    distill = [json.loads(f.read_text()) for f in sorted(P.RESULTS_DIR.glob(f"{DISTILL}_s*.json"))]
    bench, none = P.RESULTS_DIR / f"{DISTILL}.json", P.RESULTS_DIR / f"{DISTILL}_none.json"
    versus = (G.distill_versus(json.loads(none.read_text())["rows"],
                               json.loads(bench.read_text())["rows"], partners)
              if bench.is_file() and none.is_file() else "(the 5-run comparison was not made)")
    dest.write_section("adaptation", G.section(h, table, runs, partners, saved.get("settings", {}),
                                             saved.get("cli"),
                                             sum("supervised" in r for r in rows), tune,
                                             versus + "\n\n" + G.distill_table(distill),
                                             dest.link("adaptation.png")))


DISTILL = "adaptation_distill"
"""The 5-run comparison: ``results/adaptation_distill.json`` (the weight at 1) against
``results/adaptation_distill_none.json`` (the same runs without it); the distillation weight's
tuning rows: ``results/adaptation_distill_sN.json``, one file per
tuning run (``adaptation_tune.py --results adaptation_distill_sN``)."""


def main(argv: list[str] | None = None) -> int:
    """Write the table, figure and section from the rows already measured."""
    from hrc_sim.util.cli import HelpParser

    ap = HelpParser(prog="python benchmarks/adaptation/adaptation_report.py",
                    description=__doc__.split("\n")[0] + " Reads the rows in --out (written by "
                    "python benchmarks/adaptation/adaptation.py) and measures nothing.")
    O.add_arguments(ap, A.NAME, what="the rows (adaptation.json) to read, and the "
                    "figure and page to write")
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    rows = dest.folder / f"{A.NAME}.json"
    if not rows.is_file():
        out = "" if args.publish else f" --out {args.out}"
        raise ValueError(f"{rows}: no rows to report; measure them with python "
                         f"benchmarks/adaptation/adaptation.py{out}")
    report(dest, A.load(dest), A.NOVEL)
    print(f"{A.NAME}: {dest.describe()}")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

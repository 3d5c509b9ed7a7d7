"""The table, figure and page of ``adaptation.py`` from its rows.

    python benchmarks/adaptation/adaptation_report.py [--out DIR] [--publish]

rewrites them from the rows (``adaptation.json``) in ``--out``, as ``python
benchmarks/adaptation/adaptation.py --summary`` does; ``adaptation.py`` calls :func:`report` itself.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.util.stats import ci95


def at(method: dict, n: int, key: str = "partner") -> float:
    for r in method["curve"]:
        if r["sessions"] == n:
            return float(r[key]["mean_reward_s"])
    return float("nan")


def _fmt(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{x:+.2f}"


def recovery(row: dict, n: int = 8, method: str = "rl") -> float:
    """(score after n - zero-shot) / (specialist - zero-shot) of one (run, partner)."""
    m = row[method]
    gap = row["specialist"]["mean_reward_s"] - at(m, 0)
    return (at(m, n) - at(m, 0)) / gap if gap > 0.05 else float("nan")


def partner_table(rows: list[dict], partners: list[str]) -> str:
    from hrc_sim.human.mocap.partners import NOVEL_DESCRIPTIONS

    head = ("| partner | runs | RL after 0 / 1 / 2 / 4 / 8 / 16 sessions | supervised 0 / 8 / 16 "
            "| specialist | RL recovery at 8 | RL forgetting |\n| --- | --- | --- | --- | --- | "
            "--- | --- |")
    lines = [head]
    for p in partners:
        rs = [r for r in rows if r["partner"] == p and "rl" in r]
        if not rs:
            continue
        rl = " / ".join(_fmt(np.mean([at(r["rl"], n) for r in rs])) for n in (0, 1, 2, 4, 8, 16))
        sup_rows = [r for r in rs if "supervised" in r]
        sup = (" / ".join(_fmt(np.mean([at(r["supervised"], n) for r in sup_rows]))
                          for n in (0, 8, 16)) if sup_rows else "not run")
        spec = np.mean([r["specialist"]["mean_reward_s"] for r in rs])
        rec = np.nanmean([recovery(r) for r in rs]) if any(
            np.isfinite(recovery(r)) for r in rs) else float("nan")
        forget = np.mean([r["rl"]["forgetting_s"]["mean_s"] for r in rs])
        desc = NOVEL_DESCRIPTIONS.get(p, "test partner").split(":")[0]
        rec_s = "–" if not np.isfinite(rec) else f"{100 * rec:.0f}%"
        lines.append(f"| {p} ({desc}) | {len(rs)} | {rl} | {sup} | {_fmt(spec)} | {rec_s} | "
                     f"{forget:+.2f} |")
    return "\n".join(lines)


def _mci(x) -> list:
    """[mean, 95% CI half-width, n] of ``x``."""
    x = np.asarray(x, dtype=float)
    return [float(x.mean()), ci95(x), int(x.size)]


def _ratio(rs: list[dict], n: int = 8) -> float:
    """(mean RL score after n - mean zero-shot) / (mean specialist - mean zero-shot)."""
    zero = np.mean([at(r["rl"], 0) for r in rs])
    spec = np.mean([r["specialist"]["mean_reward_s"] for r in rs])
    if spec - zero <= 0.05:
        return float("nan")  # no gap to recover
    return float((np.mean([at(r["rl"], n) for r in rs]) - zero) / (spec - zero))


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
    train0 = np.array([at(r["rl"], 0, "training_partners") for r in nv])
    zero = np.array([at(r["rl"], 0) for r in nv])
    out["zero_shot_gap_s"] = float(np.mean(train0 - zero))
    out["zero_shot_gap_ci95_s"] = ci95(train0 - zero)
    out["zero_shot_gap_by_partner_s"] = {
        p: _mci([at(r["rl"], 0, "training_partners") - at(r["rl"], 0) for r in nv
                 if r["partner"] == p]) for p in novel if any(r["partner"] == p for r in nv)}
    rec = np.array([recovery(r) for r in nv])
    out["recovery_at_8_mean"] = float(np.nanmean(rec)) if np.isfinite(rec).any() else None
    out["recovery_at_8_of_means"] = _ratio(nv, 8)
    out["recovery_at_8_of_means_ci95"] = _bootstrap_ratio(nv, 8)
    out["recovery_at_16_of_means"] = _ratio(nv, 16)
    per_run = [_ratio([r for r in nv if r["run"] == u], 8) for u in sorted({r["run"] for r in nv})]
    out["recovery_at_8_by_run"] = per_run
    out["recovery_at_8_over_runs"] = _mci(per_run)
    orc = [(at(r["rl"], 8) - at(r["rl"], 0), at(r["rl"], 16) - at(r["rl"], 0),
            r["oracle_s"] - at(r["rl"], 0)) for r in nv if "oracle_s" in r]
    if orc:
        g8, g16, room = (np.array(x) for x in zip(*orc, strict=True))
        out["oracle_gap_closed_at_8"] = float(g8.mean() / room.mean())
        out["oracle_gap_closed_at_16"] = float(g16.mean() / room.mean())
        out["oracle_rows"] = len(orc)
    both = [r for r in nv if "supervised" in r]
    if both:
        d8 = [(at(r["rl"], 8) - at(r["rl"], 0)) - (at(r["supervised"], 8)
                                                   - at(r["supervised"], 0)) for r in both]
        s8 = [at(r["rl"], 8) - at(r["supervised"], 8) for r in both]
        out["rl_minus_supervised_gain_at_8_s"] = [float(np.mean(d8)), ci95(d8), len(d8)]
        out["rl_minus_supervised_score_at_8_s"] = [float(np.mean(s8)), ci95(s8), len(s8)]
        out["rl_minus_supervised_gain_s"] = {
            n: _mci([(at(r["rl"], n) - at(r["rl"], 0))
                     - (at(r["supervised"], n) - at(r["supervised"], 0)) for r in both])
            for n in (1, 2, 4, 8, 16)}
        out["supervised_gain_s"] = {n: _mci([at(r["supervised"], n) - at(r["supervised"], 0)
                                             for r in both]) for n in (1, 2, 4, 8, 16)}
        out["rl_gain_s"] = {n: _mci([at(r["rl"], n) - at(r["rl"], 0) for r in both])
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
    along = [max(at(r["rl"], 0, "training_partners") - c["training_partners"]["mean_reward_s"]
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
    ys = np.array([[at(r[method], n, key) for n in xs] for r in rs])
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
    table = partner_table(rows, partners)
    print(table)
    print(h)
    P.save_json(dest, "adaptation", {**{k: v for k, v in saved.items() if k != "generated"},
                                     "headline": h})
    tune_path = P.RESULTS_DIR / "adaptation_tune.json"
    tune = json.loads(tune_path.read_text()) if tune_path.is_file() else None
    distill = [json.loads(f.read_text()) for f in sorted(P.RESULTS_DIR.glob(f"{DISTILL}_s*.json"))]
    bench = P.RESULTS_DIR / f"{DISTILL}.json"
    versus = (distill_versus(rows, json.loads(bench.read_text())["rows"], partners)
              if bench.is_file() else "(the 5-run comparison was not made)")
    dest.write_section("adaptation", section(h, table, runs, partners, saved.get("settings", {}),
                                             saved.get("cli"),
                                             sum("supervised" in r for r in rows), tune,
                                             versus + "\n\n" + distill_table(distill),
                                             dest.link("adaptation.png")))


DISTILL = "adaptation_distill"
"""The distillation weight's tuning rows: ``results/adaptation_distill_sN.json``, one file per
tuning run (``adaptation_tune.py --results adaptation_distill_sN``)."""


def distill_versus(rows: list[dict], other: list[dict], partners: list[str]) -> str:
    """The benchmark's rows against the same benchmark with the distillation on
    (``results/adaptation_distill.json``): per partner RL's score after 8 and 16 sessions and
    its forgetting, mean over the runs both have, and the paired difference of the
    forgetting (distillation minus none, ± 95% over runs)."""
    mine = {(r["run"], r["partner"]): r["rl"] for r in rows if "rl" in r}
    theirs = {(r["run"], r["partner"]): r["rl"] for r in other if "rl" in r}
    lines = ["| partner | runs | RL after 8 / 16, none | with distillation | forgetting, none | "
             "with distillation | paired difference | CPU s of RL's updates and scoring, none / "
             "with |", "|" + " --- |" * 8]
    for p in partners:
        keys = sorted(k for k in mine if k[1] == p and k in theirs)
        if not keys:
            continue
        a, b = [mine[k] for k in keys], [theirs[k] for k in keys]
        fa = np.array([m["forgetting_s"]["mean_s"] for m in a])
        fb = np.array([m["forgetting_s"]["mean_s"] for m in b])
        d = fb - fa
        lines.append(
            f"| {p} | {len(keys)} | {np.mean([at(m, 8) for m in a]):+.2f} / "
            f"{np.mean([at(m, 16) for m in a]):+.2f} | {np.mean([at(m, 8) for m in b]):+.2f} / "
            f"{np.mean([at(m, 16) for m in b]):+.2f} | {fa.mean():+.2f} | {fb.mean():+.2f} | "
            f"{d.mean():+.2f} ± {ci95(d):.2f} | {np.mean([m['cpu_s'] for m in a]):.0f} / "
            f"{np.mean([m['cpu_s'] for m in b]):.0f} |")
    return "\n".join(lines)


def distill_table(saved: list[dict]) -> str:
    """p10 on the tuning runs by distillation weight: the score after 8 and 16 sessions and the
    forgetting (± its 95% interval)."""
    rows = [r for f in saved for r in f.get("rows", []) if r["partner"] == "p10"]
    if not rows:
        return "(no distillation rows)"
    runs = sorted({r["run"] for r in rows})
    weights = sorted({r["effective"].get("distill", 0.0) for r in rows})
    lines = ["| distillation weight | " + " | ".join(
        f"{Path(u).name} p10: after 8 / 16, forgetting" for u in runs) + " |",
        "|" + " --- |" * (len(runs) + 1)]
    for w in weights:
        cells = []
        for u in runs:
            pr = [r for r in rows if r["run"] == u and r["effective"].get("distill", 0.0) == w]
            ci = pr[-1].get("forgetting_ci95_s") if pr else None
            cells.append("–" if not pr else f"{pr[-1]['partner_s']['8']:+.2f} / "
                         f"{pr[-1]['partner_s']['16']:+.2f}, {pr[-1]['forgetting_s']:+.2f}"
                         + (f" ± {ci:.2f}" if ci is not None else ""))
        lines.append(f"| {w:g}{' (off)' if w == 0 else ''} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _oracle(h: dict) -> str:
    if not h.get("oracle_rows"):
        return ""
    return (f" Against the oracle on the same held-out sessions, RL closes "
            f"{_pct(h.get('oracle_gap_closed_at_8'))} of its zero-shot gap after 8 sessions and "
            f"{_pct(h.get('oracle_gap_closed_at_16'))} after 16 ({h['oracle_rows']} run x novel "
            "partner).")


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.0f}%"


def _cpu(x: float | None) -> str:
    return "not recorded for these rows" if x is None else f"{x:.0f} s per adaptation"


def _missing(runs: list[str], partners: list[str], sup_rows: int) -> str:
    from adaptation import PARTNERS, RUNS

    lost_runs = [r for r in RUNS if r not in runs]
    lost_partners = [p for p in PARTNERS if p not in partners]
    if not lost_runs and not lost_partners and sup_rows:
        return ""
    return (f"\n\n**Not the full protocol** (5 runs x p6..p11 x RL and supervised): not run "
            f"here: runs {', '.join(lost_runs) or 'none'}; partners "
            f"{', '.join(lost_partners) or 'none'}; the supervised baseline in "
            f"{'no row' if not sup_rows else f'only {sup_rows} rows'}.")


def _cli(cli: dict | None) -> str:
    if not cli:
        return ""
    c0, ck = cli["curve"][0]["partner"], cli["curve"][-1]["partner"]
    w, cst = cli["wall_s"], cli.get("settings", {})
    return (f"\n- One command, `{cli['command']}`: {c0['mean_reward_s']:+.2f} -> "
            f"{ck['mean_reward_s']:+.2f} ± {ck['ci95_s']:.2f} s on the partner after "
            f"{cli['curve'][-1]['sessions']} sessions, training partners "
            f"{cli['forgetting_s']['mean_s']:+.2f} s lower; {w['cpu']:.0f} s of CPU time in "
            f"{w['total']:.0f} s of wall time ({w['prepare']:.0f} s of it preparing the data); "
            f"settings: {cst.get('updates')} updates per session, partner share "
            f"{cst.get('partner_share')} (ramp {cst.get('share_ramp', 0)}), "
            f"{cst.get('old_episodes')} replayed.")


def tune_table(tune: dict | None, partners: tuple[str, ...] = ("p8", "p9", "p10", "p11")) -> str:
    """The variants measured by ``adaptation_tune.py``: on seed 0 per partner RL's score
    after 8 and 16 sessions and the forgetting, then seed 1's p10; the worst
    first-session dip; the recovery at 8 over seed 0's p8 and p10 (every variant has them)."""
    if not tune or not tune.get("rows"):
        return "(no tuning rows)"
    rows = tune["rows"]
    names = list(dict.fromkeys(r["variant"] for r in rows))
    runs = sorted({r["run"] for r in rows})
    cols = [(runs[0], p) for p in partners if any(r["partner"] == p for r in rows)]
    cols += [(u, "p10") for u in runs[1:]]
    head = ("| variant | updates / partner share / replayed / lr | " + " | ".join(
        f"{Path(u).name} {p}: after 8 / 16, forgetting" for u, p in cols)
        + " | worst dip after 1 | recovery at 8, seed-0 p8 + p10 |\n|" + " --- |" * (len(cols) + 4))
    lines = [head]
    for name in names:
        rs = [r for r in rows if r["variant"] == name]
        cells = []
        for u, p in cols:
            pr = [r for r in rs if (r["run"], r["partner"]) == (u, p)]
            cells.append("–" if not pr else f"{pr[0]['partner_s']['8']:+.2f} / "
                         f"{pr[0]['partner_s']['16']:+.2f}, {pr[0]['forgetting_s']:+.2f}")
        common = [r for r in rs if r["run"] == runs[0] and r["partner"] in ("p8", "p10")]
        zero = np.mean([r["partner_s"]["0"] for r in common])
        spec = np.mean([r["specialist_s"] for r in common])
        rec = (np.mean([r["partner_s"]["8"] for r in common]) - zero) / (spec - zero)
        e = rs[0]["effective"]
        ramp = f" (ramp {e['share_ramp']})" if e["share_ramp"] else ""
        settings = (f"{e['updates']} / {e['partner_share']}{ramp} / {e['old_episodes']} / "
                    f"{e['lr']:g}"
                    + (f", anchor {e['anchor']:g}" if e["anchor"] else "")
                    + (f", guard {e['guard']:g}" if e["guard"] else ""))
        lines.append(f"| {name} | {settings} | " + " | ".join(cells)
                     + f" | {max(r['first_session_dip_s'] for r in rs):+.2f} | {100 * rec:.0f}% |")
    return "\n".join(lines)


def _ci(v: list | None) -> str:
    return "–" if not v else f"{v[0]:+.2f} ± {v[1]:.2f} (n = {v[2]})"


def _faster(diff: dict) -> str:
    """Whether RL adapts faster: the session counts where the gain difference's 95% interval
    lies above zero, below it, or spans it."""
    above = [str(n) for n, v in diff.items() if v[0] - v[1] > 0]
    below = [str(n) for n, v in diff.items() if v[0] + v[1] < 0]
    span = [str(n) for n, v in diff.items() if str(n) not in above + below]
    return (f"**RL adapts faster** where the interval of the gain difference lies above 0: after "
            f"{', '.join(above) or 'no count'} sessions; it spans 0 after "
            f"{', '.join(span) or 'no count'}"
            + (f"; below 0 after {', '.join(below)}" if below else "") + ".")


def _met(ok: bool) -> str:
    return "**met**" if ok else "**not met**"


def section(h: dict, table: str, runs: list[str], partners: list[str], st: dict,
            cli: dict | None = None, sup_rows: int = 0, tune: dict | None = None,
            distill: str = "(no distillation rows)", figure: str = "results/adaptation.png"
            ) -> str:
    rec, rec_ci = h.get("recovery_at_8_of_means", float("nan")), h.get(
        "recovery_at_8_of_means_ci95", [float("nan")] * 2)
    by_run = h.get("recovery_at_8_over_runs")
    fg, fgn = h.get("forgetting_s"), h.get("forgetting_novel_s")
    by_p = h.get("forgetting_by_partner_s", {})
    fg_parts = "; ".join(f"{p} {_ci(v)}" for p, v in by_p.items())
    gap_parts = "; ".join(f"{p} {_ci(v)}" for p, v in h.get("zero_shot_gap_by_partner_s",
                                                             {}).items())
    sup = h.get("rl_minus_supervised_gain_s")
    if sup:
        sup_line = (
            "RL's gain minus the supervised baseline's gain (each from its own zero-shot score, "
            "paired by run x novel partner, mean ± 95% CI): " + "; ".join(
                f"after {n}: {_ci(v)}" for n, v in sup.items())
            + f". RL's score minus the baseline's after 8 sessions: "
            f"{_ci(h['rl_minus_supervised_score_at_8_s'])} s. Supervised gain after 1 / 8 / 16: "
            + " / ".join(f"{h['supervised_gain_s'][n][0]:+.2f}" for n in (1, 8, 16))
            + " s (RL: " + " / ".join(f"{h['rl_gain_s'][n][0]:+.2f}" for n in (1, 8, 16))
            + f" s); the baseline's forgetting {_ci(h.get('supervised_forgetting_s'))} s. "
            + _faster(sup))
    else:
        sup_line = "The supervised baseline was not adapted in this run of the script."
    cpu = h.get("rl_cpu_s_mean")
    return f"""## Online adaptation to a new partner (issue 18)

`python benchmarks/adaptation/adaptation.py` (what ran: runs {', '.join(runs)}; partners
{', '.join(partners)}; {st.get('sessions')} adaptation sessions; after each, {st.get('updates')}
updates of {st.get('batch_size')} steps at lr {st.get('lr')}; the partner's share of the replay
grows from {st.get('partner_share', 0) / max(st.get('share_ramp') or 1, 1):.3g} after the first
session to {st.get('partner_share')} after {st.get('share_ramp')}; {st.get('old_episodes')}
training partners' episodes replayed, {st.get('old_eval_episodes')} others scored for
forgetting; {_distill(st)}each partner scored on its last {st.get('eval_sessions')} sessions,
never trained on). The scheme: `hrc_sim/app/adaptation.py`. Scores are the mean time saved per
phase (s), averaged over runs.{_missing(runs, partners, sup_rows)}

{table}

Targets (novel partners p8..p11; intervals 95%, over run x partner rows unless said). In
short: the gap is shown; recovery {'met' if rec >= 0.5 else 'not met'}
({100 * rec:.0f}%); forgetting {'met' if fg and fg[0] <= 0.2 else 'not met'} on average
({fg[0] if fg else float('nan'):+.2f} s) but {'not ' if by_p and max(v[0] for v in
by_p.values()) > 0.2 else ''}for every partner (worst: {max(by_p, key=lambda p: by_p[p][0])
if by_p else '–'}, {max(v[0] for v in by_p.values()) if by_p else float('nan'):+.2f} s); under
2 minutes {'met' if cpu is not None and cpu < 120 else 'not met'} ({_cpu(cpu)} of CPU).
- Zero-shot gap (training partners' score minus the novel partner's, same run, before
  adapting): **{h.get('zero_shot_gap_s', float('nan')):+.2f} ± {h.get('zero_shot_gap_ci95_s',
  float('nan')):.2f} s** over {h.get('novel_rows')} rows; by partner: {gap_parts}. Shown:
  **met**.
- Recovery after 8 sessions of the gap between RL's zero-shot score and the specialist's
  (target >= 50%, averaged over novel partners and seeds): ratio of the means over run x
  partner **{100 * rec:.0f}%** (bootstrap over runs: {100 * rec_ci[0]:.0f}% to
  {100 * rec_ci[1]:.0f}%); per run (ratio of its partners' means) {_pct(by_run[0]) if by_run
  else '–'} ± {_pct(by_run[1]) if by_run else '–'}. {_met(rec >= 0.5)} on the point estimate;
  the interval's lower end is {'above' if rec_ci[0] >= 0.5 else 'below'} 50%. After 16
  sessions: {_pct(h.get('recovery_at_16_of_means'))}. The per-row ratios mean little where the
  specialist (a fresh DRQN on 16 sessions alone) is barely above or below zero-shot
  (p9, p11): "–" in the table.{_oracle(h)}
- RL against the supervised baseline (MC dropout, adapted the same way on the same sessions
  with their labels): {sup_line}
- Forgetting (training partners' score before minus after 16 sessions; target <= 0.2 s): all
  rows {_ci(fg)} s, novel partners {_ci(fgn)} s; {h.get('forgetting_rows_within_0.2')} of
  {h.get('rows')} rows within 0.2 s; by partner: {fg_parts}. {_met(bool(fg) and fg[0] <= 0.2)}
  on the mean over rows{'' if not by_p else ('; not for every partner' if max(v[0] for v in
  by_p.values()) > 0.2 else '; met for every partner')}. Worst drop at any point of a curve:
  {h.get('forgetting_worst_along_the_way_s', float('nan')):+.2f} s.
- Time for one RL adaptation over 16 sessions (data preparation included; target < 2 min on
  2 cores): CPU time {_cpu(cpu)} (max {h.get('rl_cpu_s_max') or float('nan'):.0f} s; the
  updates and scoring alone {h.get('rl_update_cpu_s_mean') or float('nan'):.0f} s), one torch
  thread; wall mean {h.get('rl_wall_s_mean', float('nan')):.0f} s, max
  {h.get('rl_wall_s_max', float('nan')):.0f} s on the shared 2-core machine (other helpers'
  jobs running, so wall exceeds CPU). {_met(cpu is not None and cpu < 120)} on CPU
  time.{_cli(cli)}

![Adaptation curves]({figure})

### How the scheme was chosen (`benchmarks/adaptation/adaptation_tune.py`, seeds 0 and 1)

{CHOICE}

{tune_table(tune)}

{DISTILL_CHOICE}

{distill}
"""


def _distill(st: dict) -> str:
    w = st.get("distill") or 0
    return (f"RL's updates also distil the training partners' replayed steps to the unadapted "
            f"network's Q-values (weight {w:g}); " if w else "")



CHOICE = """\
(a) to (c) were measured in session 5 on the first motion style's (v1) default runs, then in
the same folders; the distillation below on the v2 runs.

Chosen (the defaults of `AdaptSettings` now, variant B below): after each session **300
updates** (was 50), the partner's share of the replay **growing from 0.0375 after the first
session to 0.3 after 8** (`--share-ramp 8 --partner-share 0.3`; was 0.5 from the first
session), and **700 of the training partners' episodes replayed** (was 200; the train split
has 926, 200 of which are kept aside to score forgetting). lr stays 3e-4. Measured on seed 0's
four novel partners, then on seed 1's mirrored partner p10 (the hard one), against the previous
scheme and these alternatives (the table; commands below):

- (a) The dip after the first session. Under the previous scheme one session's 2 to 12
  episodes were repeated ~25 times to fill half the replay: after session 1 the partner's or
  the training partners' score fell by up to 1.84 s (p10) and 0.26-0.39 s elsewhere. Ramping
  the share (ramp 4 / 8 / 16) cuts the worst dip to 0.55 / 0.26 / 0.25 s; with 300 updates
  and share 0.3 (B) the worst dip over seed 0's four partners and seed 1's p10 is 0.19 s.
  Fewer updates early (a lower lr, 1e-4) did not help: dip 2.11 s.
- (b) Forgetting on p10 (previous 1.14 s on seed 0, 1.18 s on seed 1 with this forgetting
  sample). An L2 anchor to the zero-shot weights made it worse, not better (anchor 3: 1.46 s,
  and p10 barely adapts: -1.22 s after 16; on the first forgetting sample anchor 0.3: 1.36 s,
  ramp + anchor 3: 1.64 s): the anchor keeps the weights near the run's but not its
  decisions. A lower lr (1e-4) learned less and forgot as much (0.99 s). Early stopping by a
  guard on the replayed training episodes (`--guard 0.2`, first sample) undid every one of
  p10's 16 sessions: no forgetting and no adaptation (-3.35 s throughout). What helped was
  more old replay (700 episodes) with a lower partner share: 0.23 s (A, 150 updates) and
  0.38 s (B) on seed 0, 0.67 s and 0.41 s on seed 1. No variant brings p10 within 0.2 s on
  both seeds.
- (c) Recovery at 8 sessions: more updates per session help most (u150: 94% on seed 0's
  p8 + p10); B trades some of it (69%) for the smallest dips and the best score after 16
  sessions (p10 +2.30 and +2.20 s, the specialist +2.48 and +2.85 s).

Between A and B the choice was made on the two seeds' p10 (B: -0.13 / -0.29 s after 8 and
+2.30 / +2.20 s after 16, forgetting 0.38 / 0.41 s; A: +0.78 / -1.30 s, +1.34 / +1.34 s,
0.23 / 0.67 s): B is steadier. The table is one seed (or two for p10), single runs, with the
episode-level noise of ~45 held-out episodes per partner: differences under ~0.3 s between
variants are not resolved. Commands: `python benchmarks/adaptation/adaptation_tune.py --run
runs/paper/seed-0 --partners p10 p8 --variants NAME:FIELD=VALUE,...` (then `--partners p9
p11` and `--run runs/paper/seed-1 --partners p10`), each variant spelled out from the previous
defaults `updates=50,partner_share=0.5,share_ramp=0,old_episodes=200`; rows in
`results/adaptation_tune.json` (the first forgetting sample's, drawn before the sample became
a fixed order, in `results/adaptation_tune_first_sample.json`). Per cell: score after 8 / 16
sessions, forgetting after 16 (s)."""


DISTILL_CHOICE = """\
**Distillation against forgetting (session 7, the v2 runs; measured, not the default).** No
variant above kept p10 from costing the training partners. `--distill W` adds to each
minibatch's eq. 2 loss W times the mean squared difference between the online network's
Q-values and a frozen copy of the unadapted network's, over every action of the minibatch's
training-partner steps: learning without forgetting in function space, where the anchor (b)
held the weights, which does not hold the decisions; the partner's own steps are free to move.
Tuned on the two tuning runs' p10 (the second table;
`python benchmarks/adaptation/adaptation_tune.py --results adaptation_distill_sN --run
runs/paper/seed-N --partners p10 --variants base: d0.5:distill=0.5 d1:distill=1 d2:distill=2
d3:distill=3 d10:distill=10 d100:distill=100`): weights 1 to 3 cut p10's forgetting from
0.28-0.35 s to 0.10-0.21 s and keep its score after 16 sessions; 10 and more hold the training
partners but p10 stops adapting. Weight 1 was then run over the whole benchmark (`--distill`
default set to 1 for one `python benchmarks/adaptation/adaptation.py --jobs 2`, 24 min wall;
rows in `results/adaptation_distill.json`), the first table against the benchmark above: on the
three runs it was not tuned on, p10's forgetting went 0.56 -> 0.22,
0.41 -> 0.59 and 0.24 -> 0.25 s, so over 5 runs it is not resolved (paired difference in the
table), while the other partners lose ~0.05-0.15 s of their adapted score and forget a little
more, and the updates cost ~1.7x the CPU as measured (then the online net ran its forward pass
twice; it now shares the eq. 2 loss's, leaving the frozen net's). Not worth a default: the
option stays, off. p10's forgetting remains the one target this scheme does not meet."""


def main(argv: list[str] | None = None) -> int:
    """Write the table, figure and section from the rows already measured."""
    from hrc_sim.util.cli import HelpParser

    ap = HelpParser(prog="python benchmarks/adaptation/adaptation_report.py",
                    description=__doc__.split("\n")[0] + " Reads the rows in --out (written by "
                    "python benchmarks/adaptation/adaptation.py) and measures nothing.")
    O.add_arguments(ap, "adaptation", what="the rows (adaptation.json) to read, and the "
                    "figure and page to write")
    args = ap.parse_args(argv)
    rows = O.outputs(args).folder / "adaptation.json"
    if not rows.is_file():
        out = "" if args.publish else f" --out {args.out}"
        raise ValueError(f"{rows}: no rows to report; measure them with python "
                         f"benchmarks/adaptation/adaptation.py{out}")
    from adaptation import main as adaptation

    return adaptation(["--summary", *(["--publish"] if args.publish else
                                      ["--out", str(args.out)])])


if __name__ == "__main__":
    P.exit_with(main)

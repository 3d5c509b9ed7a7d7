"""The adaptation benchmark's page block: its tables and the text around them.

:func:`section` is the ``adaptation`` block of ``docs/results/adaptation.md``, written by
``adaptation_report.py`` from the rows and the headline numbers.
"""

from __future__ import annotations

from pathlib import Path

import _adaptation as A
import numpy as np

from hrc_sim.util.stats import ci95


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
        rl = " / ".join(A.fmt(np.mean([A.at(r["rl"], n) for r in rs])) for n in (0, 1, 2, 4, 8, 16))
        sup_rows = [r for r in rs if "supervised" in r]
        sup = (" / ".join(A.fmt(np.mean([A.at(r["supervised"], n) for r in sup_rows]))
                          for n in (0, 8, 16)) if sup_rows else "not run")
        spec = np.mean([r["specialist"]["mean_reward_s"] for r in rs])
        rec = np.nanmean([A.recovery(r) for r in rs]) if any(
            np.isfinite(A.recovery(r)) for r in rs) else float("nan")
        forget = np.mean([r["rl"]["forgetting_s"]["mean_s"] for r in rs])
        desc = NOVEL_DESCRIPTIONS.get(p, "test partner").split(":")[0]
        rec_s = "–" if not np.isfinite(rec) else f"{100 * rec:.0f}%"
        lines.append(f"| {p} ({desc}) | {len(rs)} | {rl} | {sup} | {A.fmt(spec)} | {rec_s} | "
                     f"{forget:+.2f} |")
    return "\n".join(lines)


def distill_versus(rows: list[dict], other: list[dict], partners: list[str]) -> str:
    """The benchmark's rows without the distillation against the same benchmark with it
    (``benchmarks/results/adaptation_distill_none.json`` and ``adaptation_distill.json``): per
    partner RL's score after 8 and 16 sessions and its forgetting, mean over the runs both have
    (the same run: its folder and its ``run_digest``), and the paired difference of the
    forgetting (distillation minus none, ± 95% over runs)."""
    def keyed(rs: list[dict]) -> dict:
        return {(r["run"], r.get("run_digest"), r["partner"]): r["rl"] for r in rs if "rl" in r}

    mine, theirs = keyed(rows), keyed(other)
    lines = ["| partner | runs | RL after 8 / 16, none | with distillation | forgetting, none | "
             "with distillation | paired difference | CPU s of RL's updates and scoring, none / "
             "with |", "|" + " --- |" * 8]
    for p in partners:
        keys = sorted((k for k in mine if k[2] == p and k in theirs), key=str)
        if not keys:
            continue
        a, b = [mine[k] for k in keys], [theirs[k] for k in keys]
        fa = np.array([m["forgetting_s"]["mean_s"] for m in a])
        fb = np.array([m["forgetting_s"]["mean_s"] for m in b])
        d = fb - fa
        lines.append(
            f"| {p} | {len(keys)} | {np.mean([A.at(m, 8) for m in a]):+.2f} / "
            f"{np.mean([A.at(m, 16) for m in a]):+.2f} | {np.mean([A.at(m, 8) for m in b]):+.2f} / "
            f"{np.mean([A.at(m, 16) for m in b]):+.2f} | {fa.mean():+.2f} | {fb.mean():+.2f} | "
            f"{d.mean():+.2f} ± {ci95(d):.2f} | {np.mean([m['cpu_s'] for m in a]):.0f} / "
            f"{np.mean([m['cpu_s'] for m in b]):.0f} |")
    return "\n".join(lines)


def distill_table(saved: list[dict]) -> str:
    """p10 on the tuning runs by distillation weight: the score after 8 and 16 sessions and the
    forgetting (± its 95% interval)."""
    rows = [r for f in saved for r in f.get("rows", []) if r["partner"] == A.MIRRORED]
    if not rows:
        return "(no distillation rows)"
    runs = sorted({r["run"] for r in rows})
    weights = sorted({r["effective"].get("distill", 0.0) for r in rows})
    lines = ["| distillation weight | " + " | ".join(
        f"{Path(u).name} {A.MIRRORED}: after 8 / 16, forgetting" for u in runs) + " |",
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
    lost_runs = [r for r in A.RUNS if r not in runs]
    lost_partners = [p for p in A.PARTNERS if p not in partners]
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


def tune_table(tune: dict | None, partners: tuple[str, ...] = A.NOVEL) -> str:
    """The variants measured by ``adaptation_tune.py``: on seed 0 per partner RL's score
    after 8 and 16 sessions and the forgetting, then seed 1's p10; the worst
    first-session dip; the recovery at 8 over seed 0's p8 and p10 (every variant has them)."""
    if not tune or not tune.get("rows"):
        return "(no tuning rows)"
    rows = tune["rows"]
    names = list(dict.fromkeys(r["variant"] for r in rows))
    runs = sorted({r["run"] for r in rows})
    cols = [(runs[0], p) for p in partners if any(r["partner"] == p for r in rows)]
    cols += [(u, A.MIRRORED) for u in runs[1:]]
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
        common = [r for r in rs if r["run"] == runs[0] and r["partner"] in A.TUNING_PARTNERS]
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


def _supervised(h: dict) -> str:
    """RL against the adapted supervised baseline: the gain difference after each count."""
    sup = h.get("rl_minus_supervised_gain_s")
    if not sup:
        return "The supervised baseline was not adapted in this run of the script."
    return (
        "RL's gain minus the supervised baseline's gain (each from its own zero-shot score, "
        "paired by run x novel partner, mean ± 95% CI): " + "; ".join(
            f"after {n}: {_ci(v)}" for n, v in sup.items())
        + f". RL's score minus the baseline's after 8 sessions: "
        f"{_ci(h['rl_minus_supervised_score_at_8_s'])} s. Supervised gain after 1 / 8 / 16: "
        + " / ".join(f"{h['supervised_gain_s'][n][0]:+.2f}" for n in (1, 8, 16))
        + " s (RL: " + " / ".join(f"{h['rl_gain_s'][n][0]:+.2f}" for n in (1, 8, 16))
        + f" s); the baseline's forgetting {_ci(h.get('supervised_forgetting_s'))} s. "
        + _faster(sup))


def _protocol(runs: list[str], partners: list[str], st: dict, sup_rows: int) -> str:
    """What ran: the runs, the partners and the adaptation settings."""
    first = st.get("partner_share", 0) / max(st.get("share_ramp") or 1, 1)
    return (
        f"`python benchmarks/adaptation/adaptation.py` (what ran: runs {', '.join(runs)}; "
        f"partners {', '.join(partners)}; {st.get('sessions')} adaptation sessions; after each, "
        f"{st.get('updates')} updates of {st.get('batch_size')} steps at lr {st.get('lr')}; "
        f"the partner's share of the replay grows from {first:.3g} after the first session to "
        f"{st.get('partner_share')} after {st.get('share_ramp')}; {st.get('old_episodes')} "
        f"training partners' episodes replayed, {st.get('old_eval_episodes')} others scored "
        f"for forgetting; {_distill(st)}each partner scored on its last "
        f"{st.get('eval_sessions')} sessions, never trained on). The scheme: "
        "`hrc_sim/app/adaptation.py`. Scores are the mean time saved per phase (s), averaged "
        f"over runs.{_missing(runs, partners, sup_rows)}")

def _targets(h: dict, cli: dict | None) -> str:
    """Each target of the benchmark against its measured figure, with its interval."""
    rec, rec_ci = h.get("recovery_at_8_of_means", float("nan")), h.get(
        "recovery_at_8_of_means_ci95", [float("nan")] * 2)
    by_run = h.get("recovery_at_8_over_runs")
    fg, fgn = h.get("forgetting_s"), h.get("forgetting_novel_s")
    by_p = h.get("forgetting_by_partner_s", {})
    fg_parts = "; ".join(f"{p} {_ci(v)}" for p, v in by_p.items())
    gap_parts = "; ".join(f"{p} {_ci(v)}" for p, v in h.get("zero_shot_gap_by_partner_s",
                                                             {}).items())
    sup_line = _supervised(h)
    cpu = h.get("rl_cpu_s_mean")
    return f"""Targets (novel partners {A.NOVEL[0]}..{A.NOVEL[-1]}; intervals 95%, over run x
partner rows unless said). In short: the gap is shown; recovery {'met' if rec >= 0.5 else 'not met'}
({100 * rec:.0f}%); forgetting {'met' if fg and fg[0] <= 0.2 else 'not met'} on average
({fg[0] if fg else float('nan'):+.2f} s) {'but not' if by_p and max(v[0] for v in
by_p.values()) > 0.2 else 'and'} for every partner (worst: {max(by_p, key=lambda p: by_p[p][0])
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
  {h.get('rl_wall_s_max', float('nan')):.0f} s on the shared 2-core machine (other
  jobs running, so wall exceeds CPU). {_met(cpu is not None and cpu < 120)} on CPU
  time.{_cli(cli)}"""


TUNE_HEADING = ("### How the scheme was chosen (`benchmarks/adaptation/adaptation_tune.py`, "
                "runs/paper/seed-0 and seed-1)")


def section(h: dict, table: str, runs: list[str], partners: list[str], st: dict,
            cli: dict | None = None, sup_rows: int = 0, tune: dict | None = None,
            distill: str = "(no distillation rows)", figure: str = "results/adaptation.png"
            ) -> str:
    """The ``adaptation`` block: what ran, the table, the targets, the figure, the tuning."""
    return f"""## Online adaptation to a new partner (`benchmarks/adaptation/adaptation.py`)

{_protocol(runs, partners, st, sup_rows)}

{table}

{_targets(h, cli)}

![Adaptation curves]({figure})

{TUNE_HEADING}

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
(a) to (c) were measured on the first motion style's (v1) default runs; the distillation
below on the v2 runs.

Chosen (the defaults of `AdaptSettings` now, variant B below): after each session **300
updates** (was 50), the partner's share of the replay **growing from 0.0375 after the first
session to 0.3 after 8** (`--share-ramp 8 --partner-share 0.3`; was 0.5 from the first
session), and **700 of the training partners' episodes replayed** (was 200; the train split
has 926, 200 of which are kept aside to score forgetting). lr stays 3e-4. Measured on seed 0's
four novel partners, then on seed 1's mirrored partner p10 (the hard one), against the previous
scheme and these alternatives (the table; commands below):

- (a) The dip after the first session. Under the previous scheme one session's 2 to 12
  episodes were repeated ~25 times to fill half the replay: after the first session the partner's or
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
`benchmarks/results/adaptation_tune.json` (the first forgetting sample's, drawn before the
sample became a fixed order, in `benchmarks/results/adaptation_tune_first_sample.json`). Per
cell: score after 8 / 16 sessions, forgetting after 16 (s)."""


DISTILL_CHOICE = """\
**Distillation against forgetting (the runs of the previous default learner, latent 16 x LSTM 64
on the person-independent rewards; measured, not the default).** On those runs no variant above
kept p10 from costing the training partners. `--distill W` adds to each minibatch's eq. 2 loss W
times the mean squared difference between the online network's Q-values and a frozen copy of the
unadapted network's, over every action of the minibatch's training-partner steps: learning
without forgetting in function space, where the anchor (b) held the weights, which does not hold
the decisions; the partner's own steps are free to move. Tuned on the two tuning runs' p10 (the
second table; `python benchmarks/adaptation/adaptation_tune.py --results adaptation_distill_sN
--run runs/paper/seed-N --partners p10 --variants base: d0.5:distill=0.5 d1:distill=1
d2:distill=2 d3:distill=3 d10:distill=10 d100:distill=100`): weights 1 to 3 cut p10's forgetting
from 0.28-0.35 s to 0.10-0.21 s and keep its score after 16 sessions; 10 and more hold the
training partners but p10 stops adapting. Weight 1 was then run over the whole benchmark
(`--distill` default set to 1 for one `python benchmarks/adaptation/adaptation.py --jobs 2`, 24
min wall; rows in `benchmarks/results/adaptation_distill.json`), the first table against the
same runs without it (`benchmarks/results/adaptation_distill_none.json`): on the three runs it
was not tuned on, p10's forgetting went 0.56 -> 0.22, 0.41 -> 0.59 and 0.24 -> 0.25 s, so over 5
runs it is not resolved (paired difference in the table), while the other partners lose
~0.05-0.15 s of their adapted score and forget a little more, and the updates cost ~1.7x the CPU
as measured (then the online net ran its forward pass twice; it now shares the eq. 2 loss's,
leaving the frozen net's). Not worth a default: the option stays, off. On the default learner's
runs (the benchmark above) p10 forgets within the target without it."""

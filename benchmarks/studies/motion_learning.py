"""Does the default learner still learn on the v2 motion? v2 against v1, paired by seed.

    python benchmarks/studies/motion_learning.py --jobs 1  # 5 v2 runs; v1: runs/paper/seed-N
    python benchmarks/studies/motion_learning.py --seeds 1 --iterations 5 --sessions 24  # reduced

The v2 motion style (``hrc_sim/human/mocap/styles.py``) moves the body like real mocap with
the same plans, phases and event times as v1, so a v2 session is its v1 twin's with other motion.
Whether v2 can become the default is a learning question: does the default learner still save
as much time, the box phase (whose answer the motion tells) included? The jobs are
``benchmarks/sweeps/motion_learning.json``: the default learner, timing rewards, ``motion`` v1
and v2, seeds 0-4 (the paper's 5), everything else default. The v1 jobs are the default runs
``runs/paper/seed-N`` (shared with ``learning.py``, not retrained when finished); the v2 jobs are
``runs/paper/motion-v2_seed-N``, and each pretrains its own VAE on the v2 windows (the first
v2 run also generates and caches the v2 data set). A job's name holds the settings that differ
from the defaults, so once ``DEFAULT_MOTION`` is v2 the same sweep names v2's runs
``seed-N`` and v1's ``motion-v1_seed-N``: rename the folders to keep them.

``threads`` is not in a job's name, so a run made by ``python -m hrc_sim.train --motion v2
--seed N --threads 1 --out runs/paper/motion-v2_seed-N`` counts as the job's (the v1 default
runs trained with one torch thread each; ``--jobs 1`` on 2 CPUs would give the VAE two).

Per style: final held-out time saved per phase (greedy policy, test partners), mean ± std and
the Student-t 95% interval over seeds, per phase kind (box, bubble, wrap: ``heldout_by_phase``
of each run's metrics, as ``phase_diagnosis.py`` reads them) and per seed; v2 - v1 paired by
seed (same seed, same plans and events) with its 95% interval, overall and per phase; issue
13's targets under each style. Writes ``motion_learning.{png,json}`` and the
``motion_learning`` block of its page into ``--out`` (``--publish``: the published ones).
"""

from __future__ import annotations

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.human.mocap.styles import DEFAULT_MOTION
from hrc_sim.util.stats import ci95

NAME = "motion_learning"
PHASES = ("box", "bubble", "wrap")
REFERENCE = "v1"
TARGET_MEAN_S = 2.83
"""Target: mean held-out time saved per phase >= 2.83 s (85% of the oracle's 3.33 s)."""
TARGET_SEED_S = 2.6
"""Target: every seed >= 2.6 s."""
TARGET_BOX_S = 2.4
"""Target: the box phase >= 2.4 s in every seed."""


def style_summary(runs: dict[int, dict]) -> dict:
    """Held-out figures of one style's runs (seed -> metrics)."""
    seeds = sorted(runs)
    final = np.array([runs[s]["heldout_mean_reward_s"] for s in seeds])
    phase = {ph: np.array([runs[s]["heldout_by_phase"][ph]["mean_reward_s"] for s in seeds])
             for ph in PHASES}
    oracle = np.array([runs[s]["oracle_mean_reward_s"] for s in seeds])
    return {
        "seeds": seeds, "heldout_s": final.tolist(), "mean_s": float(final.mean()),
        "std_s": float(final.std()), "ci95_s": ci95(final),
        "heldout_ci95_per_seed_s": [runs[s]["heldout_ci95_s"] for s in seeds],
        "phase_mean_s": {ph: float(v.mean()) for ph, v in phase.items()},
        "phase_ci95_s": {ph: ci95(v) for ph, v in phase.items()},
        "phase_per_seed_s": {ph: v.tolist() for ph, v in phase.items()},
        "oracle_mean_s": float(oracle.mean()),
        "fraction_of_oracle": float((final / oracle).mean()),
        "targets": {"mean_ge_2.83_s": bool(final.mean() >= TARGET_MEAN_S),
                    "every_seed_ge_2.6_s": bool(final.min() >= TARGET_SEED_S),
                    "box_every_seed_ge_2.4_s": bool(phase["box"].min() >= TARGET_BOX_S)},
        "wall_s": [runs[s]["wall_s"] for s in seeds],
        "vae_s": [runs[s].get("vae_s") for s in seeds],
        "vae": [runs[s].get("vae", "not recorded") for s in seeds],
        "cost": P.cost_line([runs[s] for s in seeds]),
    }


def paired(runs: dict[int, dict], ref: dict[int, dict]) -> dict:
    """style - reference, paired by seed: overall and per phase, mean and 95% interval."""
    common = sorted(set(runs) & set(ref))

    def diff(get) -> dict:
        d = np.array([get(runs[s]) - get(ref[s]) for s in common])
        return {"per_seed_s": d.tolist(), "mean_s": float(d.mean()) if d.size else float("nan"),
                "ci95_s": ci95(d)}

    out = {"seeds": common, "all": diff(lambda m: m["heldout_mean_reward_s"])}
    for ph in PHASES:
        out[ph] = diff(lambda m, ph=ph: m["heldout_by_phase"][ph]["mean_reward_s"])
    return out


def beyond_noise(d: dict) -> str:
    """'higher' / 'lower' when the paired 95% interval excludes 0, else 'within seed noise'
    ('identical' when every seed's difference is below 0.005 s)."""
    if d["per_seed_s"] and max(abs(v) for v in d["per_seed_s"]) < 0.005:
        return "identical"
    lo, hi = d["mean_s"] - d["ci95_s"], d["mean_s"] + d["ci95_s"]
    return "higher" if lo > 0 else "lower" if hi < 0 else "within seed noise"


def plot(dest: O.Outputs, by_style: dict[str, dict[int, dict]], summ: dict[str, dict],
         note: str) -> None:
    """Learning curves per style (left) and the final held-out result per phase (right)."""
    plt = P.pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9.6, 3.8))
    for style, runs in by_style.items():
        ys = P.curves([runs[s] for s in sorted(runs)])
        P.band(ax, np.arange(1, ys.shape[1] + 1), ys, f"{style}, held out")
    oracle = float(np.mean([o["oracle_mean_s"] for o in summ.values()]))
    ax.axhline(oracle, ls="--", c="k", lw=1, label="oracle")
    ax.set_xlabel("iteration")
    ax.set_ylabel("time saved per phase [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    groups = ("all", *PHASES)
    width = 0.8 / max(1, len(summ))
    for k, (style, o) in enumerate(summ.items()):
        vals = [o["heldout_s"], *(o["phase_per_seed_s"][ph] for ph in PHASES)]
        cis = [o["ci95_s"], *(o["phase_ci95_s"][ph] for ph in PHASES)]
        xs = np.arange(len(groups)) + (k - (len(summ) - 1) / 2) * width
        bx.bar(xs, [np.mean(v) for v in vals], width * 0.9, yerr=np.nan_to_num(cis),
               capsize=3, color=f"C{k}", alpha=0.6, label=f"{style} (mean, 95% CI)")
        for x, v in zip(xs, vals, strict=True):
            bx.plot(np.full(len(v), x), v, "o", c="k", ms=3)
    bx.axhline(TARGET_BOX_S, ls=":", c="grey", lw=1, label=f"box target {TARGET_BOX_S} s")
    bx.set_xticks(range(len(groups)), ["all phases", *PHASES])
    bx.set_ylabel("held-out time saved [s] (dots: seeds)")
    bx.grid(alpha=0.3, axis="y")
    bx.legend(fontsize=7, loc="lower left")
    fig.suptitle(P.wrap(f"Default learner on motion v1 and v2, {note}"), fontsize=7)
    fig.tight_layout()
    P.save_fig(dest, fig, NAME)


def main(argv: list[str] | None = None) -> int:
    args = P.parser(NAME, __doc__).parse_args(argv)
    dest = O.outputs(args)
    sweep = P.build_sweep(NAME, args)
    results = P.run(sweep, args)
    _, note = P.reduced_note(sweep)
    by_style: dict[str, dict[int, dict]] = {}
    folders: dict[str, list[str]] = {}
    for job, m in results:
        by_style.setdefault(str(job.overrides["motion"]), {})[job.overrides["seed"]] = m
        folders.setdefault(str(job.overrides["motion"]), []).append(f"{sweep.out}/{job.name}")
    if REFERENCE not in by_style:
        raise RuntimeError(f"no finished {REFERENCE} run in {sweep.out}: nothing to pair with")
    styles = [REFERENCE, *sorted(s for s in by_style if s != REFERENCE)]
    by_style = {s: by_style[s] for s in styles}
    summ = {s: style_summary(by_style[s]) for s in styles}
    diffs = {s: paired(by_style[s], by_style[REFERENCE]) for s in styles if s != REFERENCE}
    out = {"protocol": note, "reference": REFERENCE, "styles": summ,
           "minus_reference": diffs,
           "targets": {"mean_s": TARGET_MEAN_S, "every_seed_s": TARGET_SEED_S,
                       "box_every_seed_s": TARGET_BOX_S},
           "cost": P.cost_line([m for _, m in results])}
    plot(dest, by_style, summ, note)
    P.save_json(dest, NAME, out)
    dest.write_section(NAME, section(summ, diffs, note, args, folders, dest.link(f"{NAME}.png")))
    for s in styles:
        o = summ[s]
        print(f"{NAME}: {s}: {o['mean_s']:+.2f} ± {o['std_s']:.2f} s (box "
              f"{o['phase_mean_s']['box']:+.2f})"
              + (f", - {REFERENCE} {diffs[s]['all']['mean_s']:+.2f} ± "
                 f"{diffs[s]['all']['ci95_s']:.2f}" if s in diffs else ""))
    print(f"{NAME}: {dest.describe()}")
    return 0


def _command(args) -> str:
    flags = [f"--{k} {getattr(args, k)}" for k in ("seeds", "iterations", "sessions")
             if getattr(args, k) is not None]
    flags += [f"--set {s}" for s in args.set]
    return " ".join(["python benchmarks/studies/motion_learning.py", *flags,
                     f"--jobs {args.jobs}" if args.jobs else ""]).strip()


def _rows(summ: dict[str, dict]) -> tuple[list[str], list[str], list[str]]:
    """Per motion style: its row of the table, its per-seed row and its targets' row."""
    mark = {True: "yes", False: "**no**"}
    rows, seed_rows, target_rows = [], [], []
    for s, o in summ.items():
        rows.append(f"| {s} | {len(o['seeds'])} | {o['mean_s']:+.2f} ± {o['std_s']:.2f} | "
                    f"± {o['ci95_s']:.2f} | " + " | ".join(
                        f"{o['phase_mean_s'][ph]:+.2f}" for ph in PHASES)
                    + f" | {100 * o['fraction_of_oracle']:.0f}% | {o['oracle_mean_s']:.2f} |")
        seed_rows.append(f"| {s} | " + " | ".join(
            f"{v:+.2f} ({o['phase_per_seed_s']['box'][i]:+.2f} / "
            f"{o['phase_per_seed_s']['bubble'][i]:+.2f} / "
            f"{o['phase_per_seed_s']['wrap'][i]:+.2f})"
            for i, v in enumerate(o["heldout_s"])) + " |")
        t = o["targets"]
        target_rows.append(f"| {s} | {mark[t['mean_ge_2.83_s']]} ({o['mean_s']:+.2f}) | "
                           f"{mark[t['every_seed_ge_2.6_s']]} (worst {min(o['heldout_s']):+.2f}) | "
                           f"{mark[t['box_every_seed_ge_2.4_s']]} (worst "
                           f"{min(o['phase_per_seed_s']['box']):+.2f}) |")
    return rows, seed_rows, target_rows


def _diff_rows(diffs: dict[str, dict]) -> list[str]:
    """Each style's paired difference to the reference, over all phases and by phase."""
    diff_rows = []
    for s, d in diffs.items():
        for key in ("all", *PHASES):
            per = ", ".join(f"{v:+.2f}" for v in d[key]["per_seed_s"])
            diff_rows.append(f"| {s} - {REFERENCE} | {key} | {d[key]['mean_s']:+.2f} ± "
                             f"{d[key]['ci95_s']:.2f} | {per} | {beyond_noise(d[key])} |")
    return diff_rows


def _verdicts(summ: dict[str, dict], diffs: dict[str, dict]) -> list[str]:
    """Per style: the time saved against the reference's, paired, and the targets held."""
    verdicts = []
    for s, d in diffs.items():
        t = summ[s]["targets"]
        held = [k for k, v in (("every seed >= 2.6 s", t["every_seed_ge_2.6_s"]),
                               ("the box phase >= 2.4 s in every seed",
                                t["box_every_seed_ge_2.4_s"])) if v]
        missed = [k for k, v in (("every seed >= 2.6 s", t["every_seed_ge_2.6_s"]),
                                 ("the box phase >= 2.4 s in every seed",
                                  t["box_every_seed_ge_2.4_s"])) if not v]
        verdicts.append(
            f"On {s} the default learner saves {summ[s]['mean_s']:+.2f} s per phase against "
            f"{summ[REFERENCE]['mean_s']:+.2f} s on {REFERENCE}: paired by seed "
            f"{d['all']['mean_s']:+.2f} ± {d['all']['ci95_s']:.2f} s "
            f"({beyond_noise(d['all'])}); box phase {d['box']['mean_s']:+.2f} ± "
            f"{d['box']['ci95_s']:.2f} s ({beyond_noise(d['box'])}). The per-seed targets "
            + (f"held on {s}: {' and '.join(held)}." if not missed else
               f"missed on {s}: {' and '.join(missed)}"
               + (f" (held: {' and '.join(held)})." if held else ".")))
    return verdicts

def section(summ: dict[str, dict], diffs: dict[str, dict], note: str, args,
            folders: dict[str, list[str]], figure: str) -> str:
    """The page's block (``folders``: each style's run folders; ``figure``: the link to
    the figure)."""
    runs = "; ".join(f"{s}: " + ", ".join(f"`{f}`" for f in sorted(fs))
                     for s, fs in folders.items())
    rows, seed_rows, target_rows = _rows(summ)
    diff_rows = _diff_rows(diffs)
    seeds = next(iter(summ.values()))["seeds"]
    verdicts = _verdicts(summ, diffs)
    cost = " ".join(f"{s}: {o['cost']}." for s, o in summ.items())
    vae = "; ".join(f"{s} VAE pretraining {np.mean([v for v in o['vae_s'] if v is not None]):.0f}"
                    f" s per run ({', '.join(sorted(set(o['vae'])))})" for s, o in summ.items())
    return f"""
## The learner on the v2 motion (`benchmarks/studies/motion_learning.py`)

Run: `{_command(args)}` ({note}); timing rewards, the default learner
(`benchmarks/sweeps/motion_learning.json`: `motion` v1 and v2, all else default; the default data
set's motion is {DEFAULT_MOTION}, whose runs are `learning.py`'s). v2 keeps the v1
sessions' plans, phases and event times, with motion held to real mocap
(`benchmarks/studies/realism.py`); each v2 run pretrains its own VAE on v2 windows. Runs: {runs}.
Held out = the test partners, greedy policy. 95% CI: Student t over seeds; "paired": v2 - v1
for the same seed, seeds {', '.join(map(str, seeds))} (the targets are for 5).

| motion | seeds | held-out [s] (mean ± std) | 95% CI of the mean | box | bubble | wrap \
| of oracle | oracle [s] |
| --- | --- | --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

Per seed, held-out (box / bubble / wrap):

| motion | {' | '.join(f'seed {s}' for s in seeds)} |
| --- | {' | '.join('---' for _ in seeds)} |
{chr(10).join(seed_rows)}

Paired by seed:

| difference | phase | mean ± 95% CI [s] | per seed | verdict |
| --- | --- | --- | --- | --- |
{chr(10).join(diff_rows)}

The learner's targets under each motion:

| motion | mean >= {TARGET_MEAN_S} s | every seed >= {TARGET_SEED_S} s | box >= {TARGET_BOX_S} s \
in every seed |
| --- | --- | --- | --- |
{chr(10).join(target_rows)}

{' '.join(verdicts)} Cost: {cost} {vae}; a v1 run read its seed's cached VAE, so its wall
time is the Q-learning's alone. ![motion learning]({figure})
"""


if __name__ == "__main__":
    P.exit_with(main)

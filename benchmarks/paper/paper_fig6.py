"""Paper Fig. 6: the three supervised baselines' reward against the threshold, beside RL.

    python benchmarks/paper/paper_fig6.py                    # 5 seeds, 100 iterations, 200 sessions
    python benchmarks/paper/paper_fig6.py --seeds 2 --iterations 5 --sessions 24 \\
        --set vae_windows=1000 --baseline-updates 300    # a reduced check
    python benchmarks/paper/paper_fig6.py --end-to-end --set end_to_end=true --set threads=1 \\
        --out runs/e2e --jobs 1      # baselines and RL both end to end (paper §4.3 and §1)

For each seed: the default RL run of ``benchmarks/sweeps/paper_fig6.json`` (the default
learner, shared with ``learning.py`` in ``runs/paper``), then
:func:`hrc_sim.app.baselines.run_baselines` on that run's frozen VAE latents (bootstrapping,
MC dropout, both; thresholds 0.05 to 0.95), written to the run's ``baselines.json`` (reused
on a rerun with the same baseline settings). The figure: held-out mean
reward per phase against the threshold, mean +- std over seeds, with RL's held-out mean. Writes
``paper_fig6.{png,json}`` and the ``paper_fig6`` block of its page into ``--out``
(``--publish``: the published ones).

Both exploration schemes of the RL runs: the figure and the method table are the
default scheme's (``explore_act=(0.05, 0.05)``); the baselines are also run on the runs of
uniformly random exploration (``explore_act=(0.833, 0.833)``, same VAE: the exploration does
not touch the VAE pretraining) and the section gives RL - best baseline under each scheme.
``--only-default`` leaves the uniform scheme out.

``--end-to-end`` trains each baseline's encoder with it (from the run's pretrained ``vae.pt``;
:mod:`hrc_sim.app.baselines`), written to ``baselines_e2e.json``, and writes
``paper_fig6_e2e.{png,json}`` and the ``paper_fig6_e2e`` section, which also quotes the frozen
baselines of ``paper_fig6.json`` (the one beside it, else the published one). Whether the RL
runs are end to end is the sweep's setting (``--set end_to_end=true``); only the default
exploration scheme's runs.
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import asdict
from pathlib import Path

import _paper
import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.app.baselines import METHODS, BaselineConfig, run_baselines
from hrc_sim.app.run import BASELINES, BASELINES_E2E, CONFIG, run_envs
from hrc_sim.util.stats import ci95

NAME = "paper_fig6"
TARGET_MARGIN_S = 0.5
"""The target: RL - best baseline >= +0.5 s with its 95% interval above 0."""


def _margin_by_scheme(sweep, all_results, bcfg: BaselineConfig) -> list[dict]:
    """Per exploration scheme: RL, the best baseline (highest seed-mean reward at any
    threshold, any method) on that scheme's runs, and RL - best with 95% intervals."""
    out = []
    for scheme in sorted({tuple(_paper.scheme(j)) for j, _ in all_results}):
        group = [(j, m) for j, m in all_results if tuple(_paper.scheme(j)) == scheme]
        studies = _studies(sweep, group, bcfg)
        rl = np.array([s["rl"]["mean_reward_s"] for s in studies])
        best = None
        for method in METHODS:
            ys = np.array([[r["mean_reward_s"] for r in s["methods"][method]["thresholds"]]
                           for s in studies])
            k = int(ys.mean(0).argmax())
            if best is None or ys[:, k].mean() > best[2].mean():
                best = (method, bcfg.thresholds[k], ys[:, k])
        method, threshold, base = best
        margins = rl - base
        o = {"explore_act": list(scheme), "seeds": [j.overrides["seed"] for j, _ in group],
             "rl_s": rl.tolist(), "rl_mean_s": float(rl.mean()), "rl_std_s": float(rl.std()),
             "best_method": method, "best_threshold": float(threshold),
             "best_mean_s": float(base.mean()), "best_std_s": float(base.std()),
             "margin_s": margins.tolist(), "margin_mean_s": float(margins.mean()),
             "margin_ci95_t_s": ci95(margins)}
        o["target_holds"] = bool(o["margin_mean_s"] >= TARGET_MARGIN_S
                                 and o["margin_mean_s"] - o["margin_ci95_t_s"] > 0)
        out.append(o)
    return out


def _scheme_table(schemes: list[dict]) -> str:
    rows = []
    for o in schemes:
        sc = o["explore_act"]
        name = ("default: act with p 0.05" if sc == _paper.DEFAULT_SCHEME else
                "uniform random actions" if sc == _paper.UNIFORM_SCHEME else "other")
        rows.append(f"| {name} ({sc[0]:g}, {sc[1]:g}) | {len(o['seeds'])} | "
                    f"{o['rl_mean_s']:+.2f} ± {o['rl_std_s']:.2f} | {o['best_method']} at "
                    f"{o['best_threshold']:.2f}: {o['best_mean_s']:+.2f} ± {o['best_std_s']:.2f} "
                    f"| {o['margin_mean_s']:+.2f} | ± {o['margin_ci95_t_s']:.2f} | "
                    f"{'yes' if o['target_holds'] else 'NO'} |")
    holds = [o for o in schemes if o["target_holds"]]
    fails = [o for o in schemes if not o["target_holds"]]
    say = ("The margin >= +0.5 s with its 95% interval (Student t) above 0 holds under "
           + (" and ".join(f"explore_act {tuple(o['explore_act'])}" for o in holds)
              if holds else "neither scheme")
           + ("" if not fails else "; it does NOT hold under " + " and ".join(
               f"explore_act {tuple(o['explore_act'])}" for o in fails)) + ".")
    return f"""
RL - best baseline under each exploration scheme of the RL runs (the baselines are
trained on each run's frozen VAE, which the exploration of the Q-learning after it does not
touch; the best baseline is chosen per scheme as above, on that scheme's runs). Margin
interval: 95%, Student t over seeds. Target: margin >=
+{TARGET_MARGIN_S} s with its 95% interval above 0.

| RL exploration scheme | seeds | RL [s] | best baseline [s] | RL - best [s] | 95% CI \
| target holds |
| --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

{say}
"""


def _studies(sweep, results, bcfg: BaselineConfig) -> list[dict]:
    """Every run's baselines study (``baselines.json``, made once per setting)."""
    envs = None
    studies = []
    for job, _metrics in results:
        path = sweep.out / job.name / (BASELINES_E2E if bcfg.end_to_end else BASELINES)
        if path.is_file() and json.loads(path.read_text())["config"] == json.loads(
                json.dumps(asdict(bcfg))):
            studies.append(json.loads(path.read_text()))
            continue
        if envs is None:  # every run of the sweep shares data and reward: load them once
            envs = run_envs(json.loads((sweep.out / job.name / CONFIG).read_text()))
        studies.append(run_baselines(sweep.out / job.name, bcfg, envs))
        print(f"  baselines {job.name}: {studies[-1]['wall_s']:.0f} s", file=sys.stderr)
    return studies


def _section(dest: O.Outputs, note: str, bcfg: BaselineConfig, rows: list[str], rl: np.ndarray,
             best: str, b: dict, n_seeds: int, out: dict, schemes: str = "") -> None:
    """The page's block."""
    if bcfg.end_to_end:
        return _section_e2e(dest, note, bcfg, rows, rl, best, b, n_seeds, out)
    dest.write_section(NAME, f"""
## Fig. 6: supervised baselines against the threshold (`benchmarks/paper/paper_fig6.py`)

Run: {note}; RL on {out['setting']}; baselines: {bcfg.updates} Adam updates per
classifier, {bcfg.n_heads} bootstrap heads, dropout {bcfg.dropout}, {bcfg.n_samples} MC
samples, entropy uncertainty. Held-out mean
reward per phase (test partners). "best" = the threshold with the highest seed-mean reward on
the test partners (the paper's protocol, optimistic for the baselines); "best on train" = the
threshold chosen on the training partners, scored on the test partners.

| method | best threshold | reward at best [s] | wrong-action rate | best on train [s] \
| RL - best [s] (95% CI over seeds) |
| --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

RL (same runs, same episodes): {rl.mean():+.2f} ± {rl.std():.2f} s. Best baseline: {best} at
{b['best_threshold']:.2f}, margin RL - baseline {b['margin_rl_minus_best_s']:+.2f} s
(95% CI ± {b['margin_ci95_over_seeds_s']:.2f}, Student t over {n_seeds} seeds;
per-seed paired CIs over episodes in the JSON).
Paper: RL 3.4 s; best baseline bootstrapping + dropout at threshold 0.3, about 2.9 s.
Difference in setup: the paper trains the classifier end to end; ours reads the RL run's frozen
VAE latents (only LSTM and dense layers trained, CPU budget). {out['cost']}; baselines per seed:
{np.mean(out['baseline_wall_s']):.0f} s. ![fig6]({dest.link(NAME + '.png')})
{schemes}""")


def _ranking(methods: dict) -> str:
    order = sorted(methods, key=lambda m: -methods[m]["best_mean_s"])
    return " > ".join(f"{m} ({methods[m]['best_mean_s']:+.2f} at "
                      f"{methods[m]['best_threshold']:.2f})" for m in order)


def _phases(methods: dict) -> str:
    return "; ".join(f"{m} " + " / ".join(f"{v['by_phase_at_best_s'][ph]:+.2f}"
                                          for ph in ("box", "bubble", "wrap"))
                     for m, v in methods.items())


def _section_e2e(dest: O.Outputs, note: str, bcfg: BaselineConfig, rows: list[str],
                  rl: np.ndarray, best: str, b: dict, n_seeds: int, out: dict) -> None:
    """The page's block of the end-to-end baselines, beside the frozen ones (the
    ``paper_fig6.json`` of the same folder, else the published one)."""
    frozen_path = next((p for p in (dest.folder / f"{NAME}.json", P.RESULTS_DIR / f"{NAME}.json")
                        if p.is_file()), None)
    frozen = json.loads(frozen_path.read_text()) if frozen_path is not None else None
    frozen_link = (None if frozen_path is None else
                   Path(os.path.relpath(frozen_path, dest.pages)).as_posix())
    beside = (f"no frozen-baseline results ({NAME}.json) to compare with" if frozen
              is None else f"frozen-latent baselines ([{NAME}.json]({frozen_link}), "
              f"{frozen['protocol']}): {_ranking(frozen['methods'])}; RL there "
              f"{frozen['rl_mean_s']:+.2f} s")
    idle = all(abs(v["by_phase_at_best_s"]["box"]) < 0.05 for v in out["methods"].values())
    box_note = (" No method acts before the barcode in the box phase at its best threshold, "
                f"where RL gains {out['rl_by_phase_s']['box']:+.2f} s." if idle else "")
    dest.write_section(f"{NAME}_e2e", f"""
## Fig. 6 end to end: the baselines train their encoder too (`paper_fig6.py --end-to-end`)

Run: {note}; baselines: {bcfg.updates} Adam updates per classifier (as the frozen ones), every
{bcfg.encoder_every}th through the encoder (Adam {bcfg.encoder_lr}, from the run's pretrained
vae.pt, one copy per method; the other updates read the pretrained latents), {bcfg.n_heads}
bootstrap heads, dropout {bcfg.dropout}, {bcfg.n_samples} MC samples, entropy uncertainty;
thresholds swept on both splits encoded by each method's fine-tuned encoder.

| method | best threshold | reward at best [s] | wrong-action rate | best on train [s] \
| RL - best [s] (95% CI over seeds) |
| --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

RL (same runs{', end to end' if out.get('rl_end_to_end') else ''}): {rl.mean():+.2f} ±
{rl.std():.2f} s.
Ranking end to end: {_ranking(out['methods'])}. Beside them, the {beside}. Paper: bootstrapping +
dropout best, at threshold 0.3, about 2.9 s. Per phase at each method's best threshold (box /
bubble / wrap, seed means): {_phases(out['methods'])}.{box_note}
{out['cost']}; baselines per seed:
{np.mean(out['baseline_wall_s']):.0f} s. ![fig6 e2e]({dest.link(NAME + '_e2e.png')})
""")


def _method(ax, studies: list[dict], method: str, th: np.ndarray, rl: np.ndarray
            ) -> tuple[dict, str]:
    """One baseline method over the seeds: its curve over thresholds (drawn on ``ax``), its
    best threshold and RL's margin over it; and its table row."""
    ys = np.array([[r["mean_reward_s"] for r in s["methods"][method]["thresholds"]]
                   for s in studies])
    wrong = np.array([[r["wrong_action_rate"] for r in s["methods"][method]["thresholds"]]
                      for s in studies])
    P.band(ax, th, ys, method)
    k = int(ys.mean(0).argmax())
    margins = rl - ys[:, k]
    per_seed_best = [s["methods"][method]["best"]["threshold"] for s in studies]
    o = {
        "mean_s": ys.mean(0).tolist(), "std_s": ys.std(0).tolist(),
        "wrong_action_rate": wrong.mean(0).tolist(),
        "best_threshold": float(th[k]), "best_mean_s": float(ys[:, k].mean()),
        "best_std_s": float(ys[:, k].std()),
        "margin_rl_minus_best_s": float(margins.mean()),
        "margin_ci95_over_seeds_s": ci95(margins),
        "per_seed_best_threshold": per_seed_best,
        "per_seed_paired_margin": [s["methods"][method]["margin_rl_minus_best"]
                                   for s in studies],
        "best_on_train_mean_s": float(np.mean([s["methods"][method]["best_on_train"]
                                               ["mean_reward_s"] for s in studies])),
        "by_phase_at_best_s": {ph: float(np.mean([
            s["methods"][method]["thresholds"][k]["by_phase"][ph]["mean_reward_s"]
            for s in studies])) for ph in ("box", "bubble", "wrap")},
    }
    ax.plot([th[k]], [ys[:, k].mean()], "o", c=ax.lines[-1].get_color())
    row = (f"| {method} | {o['best_threshold']:.2f} | {o['best_mean_s']:+.2f} ± "
           f"{o['best_std_s']:.2f} | {wrong.mean(0)[k]:.2f} | "
           f"{o['best_on_train_mean_s']:+.2f} | {o['margin_rl_minus_best_s']:+.2f} ± "
           f"{o['margin_ci95_over_seeds_s']:.2f} |")
    return o, row


def _paper_marks(ax, rl: np.ndarray) -> None:
    """RL's band over seeds and the paper's figures, on the Fig. 6 axes."""
    ax.axhspan(rl.mean() - rl.std(), rl.mean() + rl.std(), color="k", alpha=0.08, lw=0)
    ax.axhline(rl.mean(), c="k", lw=1.2, label="RL (ours)")
    ax.axhline(_paper.PAPER_RL_S, c="k", ls="--", lw=1, label="paper RL 3.4 s")
    ax.plot([_paper.PAPER_BASELINE_THRESHOLD], [_paper.PAPER_BASELINE_S], "k*", ms=10,
            label="paper best baseline (both, 0.3)")
    ax.axhline(0, ls=":", c="grey", lw=1)


def main(argv: list[str] | None = None) -> int:
    ap = P.parser(NAME, __doc__)
    ap.add_argument("--baseline-updates", type=int, default=BaselineConfig.updates,
                    help="Adam steps per classifier")
    ap.add_argument("--n-samples", type=int, default=BaselineConfig.n_samples)
    ap.add_argument("--end-to-end", action="store_true",
                    help="train each baseline's encoder with it (baselines_e2e.json)")
    ap.add_argument("--encoder-every", type=int, default=BaselineConfig.encoder_every)
    ap.add_argument("--only-default", action="store_true",
                    help="only the default exploration scheme's RL runs")
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    sweep = P.build_sweep(NAME, args, {"explore_act": [_paper.DEFAULT_SCHEME]}
                          if args.only_default or args.end_to_end else None)
    all_results = P.run(sweep, args)
    results = [(j, m) for j, m in all_results if _paper.scheme(j) == _paper.DEFAULT_SCHEME]
    _, note = P.reduced_note(sweep)
    if args.end_to_end:  # end_to_end, threads and the default explore_act are the protocol
        from end_to_end import _note

        note = _note(sweep)
    bcfg = BaselineConfig(updates=args.baseline_updates, n_samples=args.n_samples,
                          end_to_end=args.end_to_end, encoder_every=args.encoder_every)
    name = f"{NAME}_e2e" if bcfg.end_to_end else NAME
    import torch

    # small recurrent classifiers: one thread is fastest, and two oversubscribe a 2-core machine
    # that also runs the sweep's workers (the same 30x slow-down as the Q-learning's)
    torch.set_num_threads(1)
    studies = _studies(sweep, results, bcfg)
    th = np.array(bcfg.thresholds)
    rl = np.array([s["rl"]["mean_reward_s"] for s in studies])
    plt = P.pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    out = {"protocol": note, "setting": _paper.setting(results[0][0]),
           "baseline_config": asdict(bcfg),
           "frozen_encoder": not bcfg.end_to_end,
           "rl_end_to_end": all(s.get("rl_end_to_end", False) for s in studies),
           "rl_mean_s": float(rl.mean()), "rl_std_s": float(rl.std()),
           "rl_by_phase_s": {ph: float(np.mean([s["rl"]["by_phase"][ph]["mean_reward_s"]
                                                for s in studies]))
                             for ph in ("box", "bubble", "wrap")},
           "methods": {}}
    rows = []
    for method in METHODS:
        out["methods"][method], row = _method(ax, studies, method, th, rl)
        rows.append(row)
    _paper_marks(ax, rl)
    P.finish_plot(dest, fig, ax, name, "uncertainty threshold",
                  "held-out mean reward per phase [s]",
                  f"Fig. 6{' end to end' if bcfg.end_to_end else ''}: {note}",
                  legend_loc="lower left", legend_size=7)
    best = max(out["methods"], key=lambda m: out["methods"][m]["best_mean_s"])
    out["best_method"] = best
    out["cost"] = P.cost_line([m for _, m in results])
    out["baseline_wall_s"] = [s["wall_s"] for s in studies]
    if bcfg.end_to_end:
        schemes: list[dict] = []
        P.save_json(dest, name, out)
    else:
        schemes = _margin_by_scheme(sweep, all_results, bcfg)
        out["exploration_schemes"] = schemes
        P.save_json(dest, NAME, out)
    b = out["methods"][best]
    _section(dest, note, bcfg, rows, rl, best, b, len(studies), out,
             _scheme_table(schemes) if len(schemes) > 1 else "")
    for o in schemes:
        print(f"{NAME}: explore_act {tuple(o['explore_act'])}: RL {o['rl_mean_s']:+.2f}, best "
              f"{o['best_method']} {o['best_mean_s']:+.2f}, margin {o['margin_mean_s']:+.2f} "
              f"± {o['margin_ci95_t_s']:.2f} (t)")
    print(f"{name}: {len(studies)} seeds; {dest.describe()}")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

"""Online adaptation to a new partner: RL against the supervised baseline, with a
specialist trained from scratch as the reference.

    python benchmarks/adaptation/adaptation.py                  # 5 seeds x p6..p11 x rl, supervised
    python benchmarks/adaptation/adaptation.py --runs runs/paper/seed-0 --partners p8 p9   # fewer
    python benchmarks/adaptation/adaptation.py --summary            # table, figure, page only
    python benchmarks/adaptation/adaptation.py --jobs 2              # runs in 2 worker processes
    python benchmarks/adaptation/adaptation.py --publish       # the published rows, figure, section

For every run (default: the 5 runs of the default learner, ``runs/paper/seed-0..4``) and
partner (the test partners p6, p7 and the novel p8..p11): the partner's data are encoded once;
the run's DRQN adapts over 16 sessions (:func:`hrc_sim.app.adaptation.adapt_rl`), its saved
MC-dropout baseline adapts the same way (:func:`~hrc_sim.app.adaptation.adapt_supervised`;
made by ``python -m hrc_sim.baselines RUN --methods dropout --checkpoints-only``; a run without
it is reported without), and a specialist is trained from scratch on the same 16 sessions.
Results go to ``adaptation.json`` in ``--out`` (``--publish``: ``benchmarks/results/``) after
every (run, partner), so a stopped benchmark keeps what it measured and a rerun into the same
folder continues (a row measured on another motion style than its run's, or before rows named
their style, i.e. on v1, is redone, and so is a row of a run trained again in its folder);
``--summary`` (also run at the end) writes
``adaptation.png`` and the ``adaptation`` block of that folder's ``adaptation.md`` (``--publish``:
``docs/results/adaptation.md``) from what is there.

Targets: the zero-shot gap on novel partners shown; after 8 sessions RL recovers >= 50% of the
gap between its zero-shot score and the specialist's (novel partners, mean over seeds); RL vs
supervised with intervals; forgetting <= 0.2 s; one adaptation of 16 sessions < 2 min.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path

import _adaptation as A
from adaptation_report import report

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.app.adaptation import AdaptSettings

NAME, RUNS, PARTNERS, NOVEL = A.NAME, A.RUNS, A.PARTNERS, A.NOVEL


def _slim(res: dict) -> dict:
    return {"curve": [{"sessions": r["sessions"],
                       "partner": {k: r["partner"][k] for k in ("mean_reward_s", "ci95_s")},
                       "training_partners": {k: r["training_partners"][k]
                                             for k in ("mean_reward_s", "ci95_s")}}
                      for r in res["curve"]],
            "gain_s": res["gain_s"], "forgetting_s": res["forgetting_s"],
            "update_s": res["update_s"], "undone_sessions": res.get("undone_sessions", []),
            "guard_fractions": res.get("guard_fractions", [])}


def _save_row(dest: O.Outputs, row: dict, st: AdaptSettings) -> None:
    """Add ``row`` to the results file; a lock file makes this safe from several workers."""
    with open(dest.path(f".{NAME}.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        saved = A.load(dest)
        saved["rows"] = [r for r in saved["rows"]
                         if (r["run"], r["partner"]) != (row["run"], row["partner"])] + [row]
        saved["settings"] = asdict(st)
        P.save_json(dest, NAME, {k: v for k, v in saved.items()
                                 if k not in ("generated", "headline")})


def measure(dest: O.Outputs, run: str, partners: list[str], methods: list[str],
            st: AdaptSettings) -> None:
    """Adapt one run to each partner by each method (and train its specialist) where the saved
    rows lack it; each row is saved as soon as it is complete."""
    import torch

    from hrc_sim.app.adapt_data import prepare_old, prepare_partner
    from hrc_sim.app.adaptation import adapt_rl, adapt_supervised, train_specialist
    from hrc_sim.app.run import env_kwargs, load_run_agent, load_run_config, run_digest
    from hrc_sim.app.supervised_run import load_supervised, supervised_path
    from hrc_sim.envs.evaluation import reference_scores

    torch.set_num_threads(1)
    have_sup = supervised_path(Path(run), "dropout").is_file()
    wanted = [m for m in methods if m != "supervised" or have_sup] + ["specialist"]
    motion = env_kwargs(load_run_config(Path(run)))["motion"]
    digest = run_digest(Path(run))
    rows = {r["partner"]: r for r in A.load(dest)["rows"]  # rows of other settings are redone,
            if r["run"] == run and "settings" in r and r.get("motion", "v1") == motion
            and {**asdict(AdaptSettings()), **r["settings"]} == asdict(st)
            and r.get("run_digest") == digest}  # and those of a run trained again there
    # (a setting a row predates counts as its default: a new setting must default to what ran)
    todo = [p for p in partners if any(m not in rows.get(p, {}) for m in wanted)]
    if not todo:
        return
    t0, c0 = time.perf_counter(), time.process_time()
    old = prepare_old(Path(run), st)
    old_s, old_cpu = time.perf_counter() - t0, time.process_time() - c0
    for partner in todo:
        c1 = time.process_time()
        data = prepare_partner(Path(run), partner, st, old)
        row = rows.get(partner, {})
        row.update({"run": run, "run_digest": digest, "partner": partner, "split": data.split,
                    "motion": motion,
                    "settings": asdict(st),
                    "prepare_s": data.prepare_s, "prepare_cpu_s": time.process_time() - c1,
                    "prepare_old_s": old_s, "prepare_old_cpu_s": old_cpu,
                    "eval_episodes": len(data.eval),
                    "oracle_s": reference_scores(data.eval.eps, 0)["oracle"]["mean_reward_s"]})
        for method in wanted:
            if method in row:
                continue
            t1, c1 = time.perf_counter(), time.process_time()
            if method == "rl":
                row["rl"] = _slim(adapt_rl(load_run_agent(Path(run)), data, st))
            elif method == "supervised":
                saved = load_supervised(Path(run), "dropout")
                row["supervised"] = {**_slim(adapt_supervised(saved, data, st)),
                                     "threshold": saved.threshold}
            else:
                spec = train_specialist(load_run_agent(Path(run)).cfg, data, st)
                row["specialist"] = {k: spec[k] for k in ("mean_reward_s", "ci95_s")}
            row[method].update(wall_s=time.perf_counter() - t1, cpu_s=time.process_time() - c1)
        _save_row(dest, row, st)
        rl = row.get("rl", {}).get("curve", [{"partner": {"mean_reward_s": float("nan")}}])
        print(f"{run} {partner}: rl {rl[0]['partner']['mean_reward_s']:+.2f} -> "
              f"{rl[-1]['partner']['mean_reward_s']:+.2f}, specialist "
              f"{row['specialist']['mean_reward_s']:+.2f}", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", nargs="+", default=RUNS)
    ap.add_argument("--partners", nargs="+", default=PARTNERS)
    ap.add_argument("--methods", nargs="+", choices=("rl", "supervised"),
                    default=["rl", "supervised"])
    ap.add_argument("--summary", action="store_true", help="only the table/figure/section")
    ap.add_argument("--fresh", action="store_true", help="forget earlier rows")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (one run each)")
    ap.add_argument("--allow-unfinished", action="store_true",
                    help="accept a run whose training did not finish (no metrics.json)")
    ap.add_argument("--add-cli", nargs=2, metavar=("ADAPTATION_JSON", "COMMAND"),
                    help="record one `python -m hrc_sim.adapt` result (and its command line)")
    O.add_arguments(ap, NAME, what="the rows (adaptation.json), figure and page; "
                    "a rerun into the same folder continues")
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    if args.add_cli:
        saved = A.load(dest)
        saved["cli"] = {**json.loads(Path(args.add_cli[0]).read_text()),
                        "command": args.add_cli[1]}
        P.save_json(dest, NAME, {k: v for k, v in saved.items() if k not in ("generated",)})
        args.summary = True
    st = AdaptSettings()
    if not args.summary:
        if args.fresh:
            P.save_json(dest, NAME, {"rows": []})
        if args.jobs < 1:
            raise ValueError(f"--jobs {args.jobs}: must be at least 1")
        from hrc_sim.app.run import require_finished

        for run in args.runs:  # an unfinished run is refused in one line
            require_finished(Path(run), args.allow_unfinished)
        if args.jobs == 1:
            for run in args.runs:
                measure(dest, run, args.partners, args.methods, st)
        else:
            with ProcessPoolExecutor(args.jobs) as pool:
                for done in [pool.submit(measure, dest, run, args.partners, args.methods, st)
                             for run in args.runs]:
                    done.result()
    report(dest, A.load(dest), NOVEL)
    print(f"{NAME}: {dest.describe()}")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

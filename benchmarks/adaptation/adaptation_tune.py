"""Choosing the RL adaptation scheme: variants of :class:`AdaptSettings` on one run.

    python benchmarks/adaptation/adaptation_tune.py --run runs/paper/seed-0 --partners p8 p10 \\
        --variants base: ramp8:share_ramp=8 anchor10:anchor=10 lr1e-4:lr=1e-4

Each variant is ``NAME:FIELD=VALUE,FIELD=VALUE`` (fields of
:class:`hrc_sim.app.adaptation.AdaptSettings`; nothing after the colon: the defaults). The
partner data are encoded once per partner (kept in ``--cache``, a pickle per run and partner, so
a second call reuses them) and every variant adapts the run's own DRQN from its checkpoint on
the same data; the specialist (the reference of the recovery target) is trained once per
partner. Rows go to ``adaptation_tune.json`` in ``--out`` (``--publish``:
``benchmarks/results/``; appended, one per run x partner x variant) with the numbers the
targets name: the partner's score after 0, 1, 2, 4, 8, 16 sessions, the recovery of the gap to
the specialist after 8, the training partners' drop at the end and at its worst along the
curve, and the CPU time.
"""

from __future__ import annotations

import argparse
import json
import pickle
import time
from dataclasses import fields, replace
from pathlib import Path

import _adaptation as A

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.app.adaptation import AdaptSettings
from hrc_sim.human.mocap.dataset import cache_root

NAME = "adaptation_tune"
EFFECTIVE = ("updates", "partner_share", "share_ramp", "old_episodes", "lr", "anchor", "distill",
             "guard", "guard_mode", "guard_episodes")
"""The settings a row records as run (the ones the variants change)."""


def parse_variant(text: str) -> tuple[str, dict]:
    """``NAME:FIELD=VALUE,...`` -> (name, {field: typed value})."""
    name, _, rest = text.partition(":")
    types = {f.name: type(getattr(AdaptSettings(), f.name)) for f in fields(AdaptSettings)}
    out = {}
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        if key not in types:
            raise ValueError(f"variant {text!r}: unknown setting {key!r}")
        out[key] = types[key](value)
    return name, out


def _cached(path: Path, make):
    if path.is_file():
        return pickle.loads(path.read_bytes())
    value = make()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_bytes(pickle.dumps(value))
    tmp.replace(path)
    return value


def _run_tag(run: str) -> str:
    """What the cached data depend on in the run: its folder, config and VAE (a retrained or
    moved run, or one on another motion style, gets new pickles)."""
    import hashlib

    folder = Path(run).resolve()
    vae = folder / "vae.pt"
    h = hashlib.sha256(str(folder).encode())
    h.update((folder / "config.json").read_bytes())
    h.update(str(vae.stat().st_mtime_ns if vae.is_file() else 0).encode())
    return h.hexdigest()[:12]


def _data(run: str, partner: str, st: AdaptSettings, cache: Path):
    from hrc_sim.app.adapt_data import prepare_old, prepare_partner

    tag = f"perm_{st.old_episodes}_{st.old_eval_episodes}_{st.seed}_{_run_tag(run)}"
    old = _cached(cache / f"{Path(run).name}_old_{tag}.pkl", lambda: prepare_old(Path(run), st))
    return _cached(cache / f"{Path(run).name}_{partner}_{st.sessions}_{st.eval_sessions}_{tag}.pkl",
                   lambda: prepare_partner(Path(run), partner, st, old))


def _at(res: dict, n: int, key: str) -> float:
    return next(r[key]["mean_reward_s"] for r in res["curve"] if r["sessions"] == n)


def summarise(res: dict, spec: float) -> dict:
    """The target numbers of one adaptation against its specialist's score ``spec``."""
    pts = [r["sessions"] for r in res["curve"]]
    zero, train0 = _at(res, 0, "partner"), _at(res, 0, "training_partners")
    gap = spec - zero
    return {"partner_s": {n: _at(res, n, "partner") for n in pts},
            "training_s": {n: _at(res, n, "training_partners") for n in pts},
            "recovery_at_8": (_at(res, 8, "partner") - zero) / gap if gap > 0.05 else None,
            "forgetting_s": res["forgetting_s"]["mean_s"],
            "forgetting_ci95_s": res["forgetting_s"].get("ci95_s"),
            "worst_drop_s": max(train0 - r["training_partners_s"] for r in res["every_session"]),
            "first_session_dip_s": max(zero - res["every_session"][1]["partner_s"],
                                       train0 - res["every_session"][1]["training_partners_s"]),
            "gain_s": res["gain_s"]["mean_s"], "specialist_s": spec}


def main(argv: list[str] | None = None) -> int:
    import torch

    from hrc_sim.app.adaptation import adapt_rl, train_specialist
    from hrc_sim.app.run import load_run_agent, require_finished

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", default="runs/paper/seed-0")
    ap.add_argument("--partners", nargs="+", default=list(A.TUNING_PARTNERS))
    ap.add_argument("--variants", nargs="+", default=["base:"])
    ap.add_argument("--allow-unfinished", action="store_true",
                    help="accept a run whose training did not finish (no metrics.json)")
    ap.add_argument("--cache", type=Path, default=cache_root() / "adaptation_tune",
                    help="the encoded partner data (default: %(default)s)")
    ap.add_argument("--results", default=NAME,
                    help="the rows' file, RESULTS.json in the output folder (default: the "
                         "scheme's tuning; a new file takes its specialists from it)")
    O.add_arguments(ap, NAME, what="the rows; a rerun into the same folder continues")
    args = ap.parse_args(argv)
    require_finished(Path(args.run), args.allow_unfinished)
    dest = O.outputs(args)
    torch.set_num_threads(1)
    base = AdaptSettings()
    variants = [parse_variant(v) for v in args.variants]
    path, tune = dest.folder / f"{args.results}.json", dest.folder / f"{NAME}.json"
    saved = json.loads(path.read_text()) if path.is_file() else {"rows": [], "specialist": {}}
    if path != tune and tune.is_file():  # the same settings and data: the same specialist
        saved["specialist"] = {**json.loads(tune.read_text())["specialist"],
                               **saved["specialist"]}
    for partner in args.partners:
        data = _data(args.run, partner, base, args.cache)
        key = f"{args.run}:{partner}:{_run_tag(args.run)}"  # a retrained run: a new one
        if key not in saved["specialist"]:
            c0 = time.process_time()
            spec = train_specialist(load_run_agent(Path(args.run)).cfg, data, base)
            saved["specialist"][key] = {"mean_reward_s": spec["mean_reward_s"],
                                        "ci95_s": spec["ci95_s"],
                                        "cpu_s": time.process_time() - c0}
        spec_s = saved["specialist"][key]["mean_reward_s"]
        for name, over in variants:
            st = replace(base, **over)
            st.validate()
            if (st.old_episodes, st.old_eval_episodes) != (base.old_episodes,
                                                           base.old_eval_episodes):
                data = _data(args.run, partner, st, args.cache)
            else:
                data = _data(args.run, partner, base, args.cache)
            c0 = time.process_time()
            res = adapt_rl(load_run_agent(Path(args.run)), data, st)
            row = {"run": args.run, "partner": partner, "variant": name, "settings": over,
                   "effective": {k: getattr(st, k) for k in EFFECTIVE},
                   **summarise(res, spec_s), "cpu_s": time.process_time() - c0,
                   "undone_sessions": res["undone_sessions"],
                   "guard_fractions": res["guard_fractions"]}
            saved["rows"] = [r for r in saved["rows"]
                             if (r["run"], r["partner"], r["variant"]) != (args.run, partner, name)]
            saved["rows"].append(row)
            P.save_json(dest, args.results, {k: v for k, v in saved.items()
                                             if k != "generated"})
            ps = row["partner_s"]
            print(f"{partner} {name:14s} partner " + " ".join(f"{ps[n]:+.2f}" for n in ps)
                  + f" | spec {spec_s:+.2f} rec8 "
                  + ("  –  " if row["recovery_at_8"] is None else f"{row['recovery_at_8']:+.2f}")
                  + f" | forget {row['forgetting_s']:+.2f} worst {row['worst_drop_s']:+.2f}"
                  f" dip1 {row['first_session_dip_s']:+.2f} | {row['cpu_s']:.0f} cpu-s"
                  + (f" | fractions {row['guard_fractions']}" if st.guard > 0 else ""),
                  flush=True)
    print(f"{NAME}: {dest.describe()}")
    return 0


if __name__ == "__main__":
    P.exit_with(main)

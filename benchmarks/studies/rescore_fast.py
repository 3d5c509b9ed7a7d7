"""The fast model rescored on recorded physics trials, without physics: what a change to the
timing rewards' rules does to their agreement with the referee, in seconds rather than minutes.

    python benchmarks/studies/rescore_fast.py [FILE ...] [--out DIR] [--publish]

Each FILE is a ``physics_vs_fast.json`` (default: the five published ones of the timing
rewards, ``--seed`` 0 to 4). Its trials' test episodes are rebuilt from the data set and
the reward model its summary names, as the code has them now (a changed rule changes the
model's cache key, so its tables are built again), and each trial's decision and action get
the env's reward and contact forecast. The referee's side, ``physics_s`` and the contact
verdict, is the file's: the physics is not played again, so the figures hold for the layer the
file was made with. Prints, per file and over all of them, the mean |fast - physics| and the
share of equal contact verdicts as the file has them and as the model gives them now, and
writes them as ``rescore_fast.json`` into ``--out`` (``--publish``: ``benchmarks/results/``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.envs.packaging import REWARDS, PackagingEnv
from hrc_sim.work.task import ACTION_NAMES

RESULTS = Path(__file__).resolve().parents[1] / "results"
PUBLISHED = ("physics_vs_fast.json", *(f"physics_vs_fast_seed{s}.json" for s in range(1, 5)))


def load_trials(path: Path) -> dict[str, Any]:
    """A physics_vs_fast file's summary and trials; ValueError naming the file and the problem."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read it as JSON ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("trials"), list) \
            or not isinstance(doc.get("summary"), dict):
        raise ValueError(f"{path}: not a physics_vs_fast.json (no summary and trials)")
    if doc["summary"].get("reward") not in REWARDS:
        raise ValueError(f"{path}: its summary names no reward model of {', '.join(REWARDS)}")
    return doc


def rescore(env: PackagingEnv, trials: list[dict[str, Any]], path: Path) -> list[dict]:
    """Each trial's fast reward and contact forecast as ``env`` has them now, beside the
    referee's and the file's."""
    out = []
    for r in trials:
        ep = env.episodes[int(r["episode"])]
        i = int(np.argmin(np.abs(ep.t_b - float(r["t_b"]))))
        if abs(float(ep.t_b[i]) - float(r["t_b"])) > 1e-6:
            raise ValueError(f"{path}: test episode {r['episode']} has no decision at t_b "
                             f"{r['t_b']} (another data set?)")
        a = ACTION_NAMES.index(r["action"])
        fast = float(ep.rewards[i, a])
        forecast = None if ep.contacts is None else bool(ep.contacts[i, a])
        out.append({"physics_s": float(r["physics_s"]), "fast_then": float(r["fast_s"]),
                    "fast_now": fast, "contact": bool(r["contact"]),
                    "forecast_then": r.get("predicted_contact"), "forecast_now": forecast})
    return out


def figures(rows: list[dict]) -> dict[str, Any]:
    """Mean |fast - physics| and the share of equal contact verdicts, as recorded and now (None
    where a side forecasts no contacts), and how many trials the model changed."""
    def err(key: str) -> float:
        return float(np.mean([abs(r[key] - r["physics_s"]) for r in rows]))

    def agree(key: str) -> float | None:
        if any(r[key] is None for r in rows):
            return None
        return float(np.mean([r[key] == r["contact"] for r in rows]))

    changed = sum(r["fast_now"] != r["fast_then"] or r["forecast_now"] != r["forecast_then"]
                  for r in rows)
    return {"trials": len(rows), "abs_err_mean_s_recorded": err("fast_then"),
            "abs_err_mean_s_now": err("fast_now"),
            "contact_agreement_recorded": agree("forecast_then"),
            "contact_agreement_now": agree("forecast_now"), "changed": changed}


def line(f: dict[str, Any]) -> str:
    """:func:`figures` as one printed line."""
    def share(x: float | None) -> str:
        return "-" if x is None else f"{x:.1%}"

    return (f"{f['trials']} trials: |fast - physics| {f['abs_err_mean_s_recorded']:.3f} s "
            f"recorded, {f['abs_err_mean_s_now']:.3f} s now; contact verdicts "
            f"{share(f['contact_agreement_recorded'])} recorded, "
            f"{share(f['contact_agreement_now'])} now; {f['changed']} trials changed")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("files", nargs="*", type=Path,
                        help="physics_vs_fast.json files (default: the published timing ones)")
    O.add_arguments(parser, "rescore_fast", what="rescore_fast.json")
    args = parser.parse_args(argv)
    dest = O.outputs(args)
    files = args.files or [RESULTS / name for name in PUBLISHED]
    try:
        docs = [(f, load_trials(f)) for f in files]
        envs: dict[tuple[int, str], PackagingEnv] = {}
        every, per_file = [], {}
        for path, doc in docs:
            s = doc["summary"]
            key = (int(s.get("sessions", 200)), str(s["reward"]))
            if key not in envs:
                envs[key] = PackagingEnv(split="test", sessions=key[0], reward=key[1])
            rows = rescore(envs[key], doc["trials"], path)
            every += rows
            per_file[str(path)] = {"safety": s.get("safety"), "seed": s.get("seed"),
                                   **figures(rows)}
            print(f"{path.name} (layer {s.get('safety', '?')}, seed {s.get('seed', '?')}): "
                  f"{line(per_file[str(path)])}", flush=True)
    except ValueError as exc:
        print(f"rescore_fast.py: {exc}", file=sys.stderr)
        return 2
    total = figures(every)
    if len(docs) > 1:
        print(f"all: {line(total)}")
    dest.write_json("rescore_fast.json", {"files": per_file, "all": total})
    print(dest.describe())
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The trial pool's speed-up: physics_vs_fast on 1 and 2 workers, local processes and Ray.

    python benchmarks/speed/trial_pool_speedup.py [--episodes 20] [--repeats 2]
        [--configs process:1,process:2,ray:1,ray:2] [--sessions 200] [--reward timing]
        [--safety pfl] [--out DIR] [--publish]

Each config ``EXECUTOR:WORKERS`` runs ``benchmarks/studies/physics_vs_fast.py`` with those flags
(``--executor``, ``--workers``; ray: a local Ray instance started by the run) as a user runs it,
after one untimed serial run (it fills the caches: the data set, the reward's predictions, the
retargeted clips), the configs taking turns ``--repeats`` times, so that a change of the
machine's load falls on all of them. Per config: the median wall time of the whole command
(start-up, the data set's loading, the workers' start and their world builds included) and of
its trial loop (the summary's ``wall_s``), the speed-up against ``process:1`` (the serial path),
the plays' CPU seconds summed over the workers (the summary's ``cpu_s``), and whether its trials
are the serial run's bit for bit. The load average before each run is recorded: on a shared
machine the other users' work is in every figure. Writes ``trial_pool_speedup.json`` into
``--out`` and the ``trial_pool_speedup`` block of ``docs/results/physics_vs_fast.md``
(``--publish``: ``benchmarks/results/`` and that page).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hrc_sim.app import bench_outputs as O

CONFIGS = "process:1,process:2,ray:1,ray:2"
SCRIPT = Path(__file__).resolve().parents[1] / "studies" / "physics_vs_fast.py"


def _configs(text: str) -> list[tuple[str, int]]:
    out = []
    for part in text.split(","):
        executor, _, workers = part.partition(":")
        if executor not in ("process", "ray") or not workers.isdigit() or int(workers) < 1:
            raise ValueError(f"{part!r}: expected EXECUTOR:WORKERS, e.g. "
                                             "process:2 or ray:2")
        out.append((executor, int(workers)))
    if ("process", 1) not in out:
        raise ValueError("the configs need process:1, the serial baseline")
    return out


def run_once(args: argparse.Namespace, executor: str, workers: int, folder: Path) -> dict:
    """One physics_vs_fast command: its wall time, its summary and its trials."""
    cmd = [sys.executable, str(SCRIPT), "--episodes", str(args.episodes), "--sessions",
           str(args.sessions), "--reward", args.reward, "--safety", args.safety,
           "--executor", executor, "--workers", str(workers), "--out", str(folder)]
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"error: {' '.join(cmd)} failed:\n{out.stderr[-2000:]}")
    name = ("physics_vs_fast.json" if args.reward == "timing"
            else f"physics_vs_fast_{args.reward}.json")
    doc = json.loads((folder / name).read_text())
    return {"wall_s": wall, "loop_wall_s": doc["summary"]["wall_s"], "load_1min": load,
            "cpu_s": doc["summary"]["cpu_s"],
            "summary": doc["summary"], "trials": doc["trials"], "failures": doc["failures"]}


def section(result: dict[str, Any]) -> str:
    """The page's block of a measurement."""
    rows = "\n".join(
        f"| {c['executor']} | {c['workers']} | {c['wall_s']:.1f} | {c['loop_wall_s']:.1f} | "
        f"{c['cpu_s']:.1f} | {c['cpu_s'] / c['loop_wall_s']:.2f} | {c['speedup']:.2f}x | "
        f"{'yes' if c['identical'] else 'NO'} |"
        for c in result["configs"])
    loads = [r["load_1min"] for c in result["configs"] for r in c["runs"]]
    return f"""## Workers: the trial pool's speed-up (`benchmarks/speed/trial_pool_speedup.py`)

`{result['command']}`: `physics_vs_fast.py --episodes {result['episodes']} --reward
{result['reward']} --safety {result['safety']}` with `--executor` and `--workers` as below, the
configs taking turns after an untimed serial run, {result['repeats']} runs each (medians). The
command's wall time counts its start, the data set's loading and, on workers, their start and
their own world builds; the trial loop is the summary's `wall_s`. Speed-up: the serial command's
wall time over this one's. Play CPU: the summary's `cpu_s`, the CPU seconds of the plays summed
over the workers; cores used: that over the trial loop's wall time. Identical: the trials equal
the serial run's, every number bit for bit.

| executor | workers | command wall [s] | trial loop [s] | play CPU [s] | cores used | speed-up \
| identical |
| --- | --- | --- | --- | --- | --- | --- | --- |
{rows}

On this machine's {result['cpus']} cores, shared with other work: the 1-minute load average
before the runs was {min(loads):.1f} to {max(loads):.1f}. The plays' CPU is about the same on every
config, the same work split differently; the wall time falls only as far as free cores allow
("cores used"), and a Ray run adds the start of its local instance.
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--configs", default=CONFIGS,
                        help="EXECUTOR:WORKERS, comma-separated (default: %(default)s)")
    parser.add_argument("--sessions", type=int, default=200)
    parser.add_argument("--reward", choices=("timing", "nominal-timing"), default="timing")
    parser.add_argument("--safety", choices=("pfl", "off"), default="pfl")
    O.add_arguments(parser, "physics_vs_fast", default=O.RUNS / "trial_pool_speedup",
                    what="trial_pool_speedup.json and the page's block")
    args = parser.parse_args()
    if args.repeats < 1 or args.episodes < 1:
        parser.error("--repeats and --episodes must be >= 1")
    try:
        args.configs = _configs(args.configs)
    except ValueError as exc:
        parser.error(f"--configs {exc}")
    dest = O.outputs(args)
    runs: dict[tuple[str, int], list[dict]] = {c: [] for c in args.configs}
    with tempfile.TemporaryDirectory(prefix="trial_pool_speedup_") as tmp:
        # untimed: the first run fills the caches (data set, reward predictions, retargeting)
        warm = run_once(args, "process", 1, Path(tmp) / "warmup")
        print(f"warm-up run (process:1, not counted): {warm['wall_s']:.1f} s", flush=True)
        for rep in range(args.repeats):
            for executor, workers in args.configs:
                r = run_once(args, executor, workers, Path(tmp) / f"{executor}{workers}_{rep}")
                runs[(executor, workers)].append(r)
                print(f"{executor}:{workers} run {rep + 1}: {r['wall_s']:.1f} s (trial loop "
                      f"{r['loop_wall_s']:.1f} s, load {r['load_1min']:.1f})", flush=True)
    base = runs[("process", 1)][0]
    serial_wall = statistics.median(r["wall_s"] for r in runs[("process", 1)])
    configs = []
    for (executor, workers), rs in runs.items():
        wall = statistics.median(r["wall_s"] for r in rs)
        configs.append({"executor": executor, "workers": workers, "wall_s": wall,
                        "loop_wall_s": statistics.median(r["loop_wall_s"] for r in rs),
                        "cpu_s": statistics.median(r["cpu_s"] for r in rs),
                        "speedup": serial_wall / wall,
                        "identical": all(r["trials"] == base["trials"]
                                         and r["failures"] == base["failures"] for r in rs),
                        "runs": [{k: r[k] for k in ("wall_s", "loop_wall_s", "cpu_s",
                                                    "load_1min")}
                                 for r in rs]})
    command = ("python benchmarks/speed/trial_pool_speedup.py"
               + (f" --episodes {args.episodes}" if args.episodes != 20 else "")
               + (f" --repeats {args.repeats}" if args.repeats != 2 else "")
               + (f" --sessions {args.sessions}" if args.sessions != 200 else "")
               + (f" --reward {args.reward}" if args.reward != "timing" else "")
               + (f" --safety {args.safety}" if args.safety != "pfl" else "")
               + (f" --configs {','.join(f'{e}:{w}' for e, w in args.configs)}"
                  if args.configs != _configs(CONFIGS) else ""))
    result = {"command": command, "episodes": args.episodes, "repeats": args.repeats,
              "sessions": args.sessions, "reward": args.reward, "safety": args.safety,
              "cpus": os.cpu_count(), "warmup_wall_s": warm["wall_s"], "configs": configs}
    for c in configs:
        print(f"{c['executor']}:{c['workers']}: {c['wall_s']:.1f} s, {c['speedup']:.2f}x, "
              f"identical {c['identical']}")
    dest.write_json("trial_pool_speedup.json", result)
    dest.write_section("trial_pool_speedup", section(result))
    print(dest.describe())


if __name__ == "__main__":
    main()

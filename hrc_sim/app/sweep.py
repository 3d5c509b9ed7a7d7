"""Run a grid of training runs (TrainConfig overrides x seeds) in parallel processes or on Ray.

Each job is one training run in ``<out>/<job>/``, named after its settings that differ from
the defaults; a finished job is skipped on a rerun, an interrupted one resumed, and
``<out>/summary-<name>.json`` lists every job with its held-out result. The config's format is
:data:`CONFIG_FORMAT` (the ``--help`` epilog); the executors and signals: docs/design.md §14,
"Sweep".
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from hrc_sim.app.config import config_json, with_added_settings
from hrc_sim.app.executors import check_executor, import_ray, run_calls
from hrc_sim.app.processes import Stopped, stop_on_signals
from hrc_sim.app.run import CHECKPOINT, CONFIG, METRICS, stale_rewards
from hrc_sim.app.sweep_config import (  # noqa: F401  (the config's names, re-exported)
    CONFIG_FORMAT,
    IGNORED_ON_MATCH,
    SWEEP_MANAGED,
    Job,
    Sweep,
    SweepConfigError,
    job_name,
    load_sweep,
    parse_sweep,
)
from hrc_sim.util.atomic import check_writable, write_bytes_atomic, write_json_atomic
from hrc_sim.util.cli import HelpParser, progress_bar, run_cli

# -- running ------------------------------------------------------------------------------------

def job_state(folder: Path, job: Job) -> str:
    """'done' (metrics.json present and config matches), 'partial' (checkpoint only) or 'new'.

    Raises SweepConfigError when the folder holds a run of different settings, or one trained
    on rewards its model no longer gives (:func:`~hrc_sim.app.run.stale_rewards`).
    """
    cfg_path = folder / CONFIG
    if cfg_path.is_file():
        try:
            saved = json.loads(cfg_path.read_text())
        except json.JSONDecodeError:
            raise SweepConfigError(f"{cfg_path}: not valid JSON (a damaged job folder)") from None
        saved = with_added_settings(saved) if isinstance(saved, dict) else saved
        mine = config_json(job.train_config(folder))
        # a key missing on either side is a difference too: a run made before a setting
        # existed is not a run with that setting's current default (except the settings of
        # ADDED_LATER, whose default is what such a run did)
        differ = [k for k in sorted(set(saved) | set(mine)) if k not in IGNORED_ON_MATCH
                  and saved.get(k, "<missing>") != mine.get(k, "<missing>")]
        if differ:
            raise SweepConfigError(f"{cfg_path}: job {job.name} already holds a run with "
                                   f"other settings ({', '.join(differ)})")
    if (folder / METRICS).is_file():
        stale = stale_rewards(folder)
        if stale is not None:
            raise SweepConfigError(f"job {job.name}: {stale}")
        return "done"
    return "partial" if (folder / CHECKPOINT).is_file() else "new"


def _run_local(job: Job, folder: str, threads: int, resume: bool) -> dict[str, Any]:
    """Worker: one training run into ``folder`` (runs in a spawned process)."""
    from hrc_sim.app.train import train

    cfg = job.train_config(Path(folder), threads)
    cfg.resume = resume
    return _result(train(cfg))


def _result(metrics: dict[str, Any]) -> dict[str, Any]:
    keys = ("heldout_mean_reward_s", "heldout_ci95_s", "oracle_mean_reward_s",
            "random_mean_reward_s", "fraction_of_oracle", "reward_model", "wall_s")
    return {k: metrics[k] for k in keys if k in metrics}


def _run_shipped(job: Job, threads: int, files: dict[str, bytes]) -> dict[str, Any]:
    """Worker for remote executors: train in a temporary folder (seeded with ``files`` of a
    partial run), return {"result": ..., "files": {relative path: bytes}}."""
    with tempfile.TemporaryDirectory(prefix=f"hrc_sweep_{job.name[:40]}_") as tmp:
        folder = Path(tmp) / job.name
        folder.mkdir()
        for rel, data in files.items():
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            (folder / rel).write_bytes(data)
        result = _run_local(job, str(folder), threads, resume=bool(files))
        out = {str(p.relative_to(folder)): p.read_bytes()
               for p in sorted(folder.rglob("*")) if p.is_file()}
    return {"result": result, "files": out}


def _write_files(folder: Path, files: dict[str, bytes]) -> None:
    """Write a shipped run folder; metrics.json last, each file atomically."""
    order = sorted(files, key=lambda r: (r == METRICS, r))
    for rel in order:
        target = folder / rel
        if ".." in Path(rel).parts or Path(rel).is_absolute():
            raise ValueError(f"refusing to write {rel!r} outside {folder}")
        write_bytes_atomic(target, files[rel])


def _summary(sweep: Sweep, records: dict[str, dict[str, Any]]) -> dict[str, Any]:
    return {"name": sweep.name, "config": sweep.source, "out": str(sweep.out),
            "jobs": [{"name": j.name, "overrides": j.overrides, **records.get(j.name, {})}
                     for j in sweep.jobs]}


def run_sweep(sweep: Sweep, executor: str = "process", jobs: int | None = None,
              address: str | None = None,
              log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every unfinished job of ``sweep``; returns (and writes) the summary.

    A failing job does not stop the others: its record holds ``status: "failed"`` and the error.
    """
    check_executor(executor)
    check_writable(sweep.out, folder=True)
    sweep.out.mkdir(parents=True, exist_ok=True)
    cpus = os.cpu_count() or 1
    n_jobs = max(1, jobs or cpus)
    threads = max(1, cpus // n_jobs)
    records: dict[str, dict[str, Any]] = {}
    todo: list[tuple[Job, str]] = []
    for job in sweep.jobs:
        state = job_state(sweep.out / job.name, job)
        if state == "done":
            metrics = json.loads((sweep.out / job.name / METRICS).read_text())
            records[job.name] = {"status": "done", "skipped": True, **_result(metrics)}
        else:
            todo.append((job, state))
    bar = progress_bar(len(todo), "sweep jobs", unit="job", delay=0.0)
    log = log or (lambda msg: bar.write(msg, file=sys.stderr))
    log(f"sweep {sweep.name}: {len(sweep.jobs)} jobs, {len(sweep.jobs) - len(todo)} finished, "
        f"{len(todo)} to run ({executor}) -> {sweep.out}")
    write_json_atomic(sweep.summary_path, _summary(sweep, records))

    def finished(job: Job, t0: float, result: dict[str, Any] | None, exc: BaseException | None):
        if exc is None and result is not None:
            records[job.name] = {"status": "done", "skipped": False, **result}
            log(f"  done {job.name}: held-out {result['heldout_mean_reward_s']:+.3f} s, "
                f"run {result['wall_s']:.0f} s (+{time.perf_counter() - t0:.0f} s into the sweep)")
        else:
            msg = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
            records[job.name] = {"status": "failed", "error": msg}
            log(f"  FAILED {job.name}: {msg}")
        bar.update(1)
        write_json_atomic(sweep.summary_path, _summary(sweep, records))

    try:
        if todo:
            t0 = time.perf_counter()
            if executor == "process":
                calls = [(_run_local, (job, str(sweep.out / job.name), threads, state == "partial"))
                         for job, state in todo]

                def on_done(i: int, result: Any, exc: BaseException | None) -> None:
                    finished(todo[i][0], t0, result, exc)
            else:
                import_ray()  # before the partial runs are read: the one-line error first
                calls = [(_run_shipped, (job, 1, _shipped_files(sweep.out / job.name)
                                         if state == "partial" else {})) for job, state in todo]

                def on_done(i: int, shipped: Any, exc: BaseException | None) -> None:
                    # a cancelled job shipped nothing back, so a rerun starts it afresh
                    if exc is None:
                        _write_files(sweep.out / todo[i][0].name, shipped["files"])
                    finished(todo[i][0], t0, None if exc else shipped["result"], exc)
            # a stop (SIGTERM/SIGINT under main, Ctrl-C) ends every worker before it propagates
            run_calls(calls, executor, min(n_jobs, len(todo)), on_done, address)
    finally:
        bar.close()
    summary = _summary(sweep, records)
    write_json_atomic(sweep.summary_path, summary)
    return summary


def _shipped_files(folder: Path) -> dict[str, bytes]:
    """A partial run's files, shipped to a remote worker to resume from."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def load_results(sweep: Sweep) -> list[tuple[Job, dict[str, Any]]]:
    """(job, metrics.json) of every finished job of the sweep, in the sweep's order."""
    out = []
    for job in sweep.jobs:
        path = sweep.out / job.name / METRICS
        if path.is_file():
            out.append((job, json.loads(path.read_text())))
    return out


def _print_plan(sweep: Sweep) -> None:
    for job in sweep.jobs:
        state = job_state(sweep.out / job.name, job)
        print(f"{state:8s} {sweep.out / job.name}")


def main(argv: Iterable[str] | None = None) -> int:
    """Parse the flags, run the sweep, print one line per job."""
    parser = HelpParser(prog="python -m hrc_sim.sweep", description=__doc__.split("\n")[0],
                        epilog=CONFIG_FORMAT, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config", type=Path, help="a .json or .toml sweep config (below)")
    parser.add_argument("--jobs", type=int, default=None,
                        help="parallel local processes (default: the CPU count)")
    parser.add_argument("--executor", choices=("process", "ray"), default="process",
                        help="process: local worker processes; ray: a Ray cluster")
    parser.add_argument("--address", default=None,
                        help="Ray cluster address (ray executor; default: local)")
    parser.add_argument("--out", type=Path, default=None, help="override the config's out")
    parser.add_argument("--dry-run", action="store_true", help="list the jobs and their state")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = parser.parse_args(None if argv is None else list(argv))
    if args.jobs is not None and args.jobs < 1:
        parser.error("--jobs must be >= 1")
    if args.address is not None and args.executor != "ray":
        parser.error("--address needs --executor ray")
    return run_cli(lambda: _sweep(args), progress=not args.no_progress)


def _sweep(args: argparse.Namespace) -> int:
    sweep = load_sweep(args.config, args.out)
    if args.dry_run:
        _print_plan(sweep)
        return 0
    try:
        with stop_on_signals():
            summary = run_sweep(sweep, args.executor, args.jobs, args.address)
    except Stopped as stop:
        print(f"stopped by {stop}: the workers are ended; run the same command again to "
              f"resume -> {sweep.summary_path}", file=sys.stderr, flush=True)
        return 128 + stop.signum
    failed = [j["name"] for j in summary["jobs"] if j.get("status") == "failed"]
    print(f"{len(summary['jobs']) - len(failed)}/{len(summary['jobs'])} jobs finished -> "
          f"{sweep.summary_path}")
    return 1 if failed else 0

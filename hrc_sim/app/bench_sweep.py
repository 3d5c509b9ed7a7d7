"""Shared plumbing of the benchmark scripts that run training sweeps: shrink flags, the sweep.

A script reads its grid from ``benchmarks/sweeps/<script>.json`` (the paper's protocol: 5 seeds,
at least its 100 iterations, 200 sessions), lets the flags shrink it, runs it with
:func:`hrc_sim.app.sweep.run_sweep` (jobs shared between scripts through ``--out``, default
``runs/paper/``), and writes its figure, JSON and section through
:mod:`hrc_sim.app.bench_outputs`.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app.config import TrainConfig
from hrc_sim.app.sweep import Sweep, load_results, parse_sweep, run_sweep
from hrc_sim.envs.packaging import REWARDS

PAPER_ITERATIONS = 100
"""Paper §4.2: 100 training iterations of 50 minibatch updates."""
HERE = O.HERE
RESULTS_DIR = O.RESULTS_DIR


def parser(name: str, doc: str, out: Path = Path("runs/paper")) -> argparse.ArgumentParser:
    """The flags every paper script has (``--out``: the sweep's job folder, default ``out``)."""
    p = argparse.ArgumentParser(description=doc,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=None, help="use the first N seeds (paper: 5)")
    p.add_argument("--iterations", type=int, default=None,
                   help="Q-learning iterations (the sweep's, else the default "
                        f"{TrainConfig.iterations}; paper: {PAPER_ITERATIONS})")
    p.add_argument("--sessions", type=int, default=None, help="synthetic sessions (200)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any other TrainConfig override of every job (JSON value), e.g. "
                        "--set vae_windows=1000")
    p.add_argument("--reward", choices=REWARDS, default=None,
                   help="reward model of training (default: the sweep config's)")
    p.add_argument("--jobs", type=int, default=None, help="parallel local processes")
    p.add_argument("--executor", choices=("process", "ray"), default="process")
    p.add_argument("--address", default=None, help="Ray cluster address")
    O.add_arguments(p, name, default=out, what="the sweep's jobs, and this script's figure, "
                    "JSON and page unless --publish")
    return p


def build_sweep(name: str, args: argparse.Namespace, grid: dict | None = None) -> Sweep:
    """The sweep of ``benchmarks/sweeps/<name>.json`` with the shrink flags applied."""
    raw = json.loads((HERE / "sweeps" / f"{name}.json").read_text())
    raw.setdefault("base", {})
    if args.seeds is not None:
        if args.seeds < 1:
            raise ValueError("--seeds must be >= 1")
        raw["seeds"] = raw["seeds"][:args.seeds]
    for key in ("iterations", "sessions", "reward"):
        if getattr(args, key) is not None:
            raw["base"][key] = getattr(args, key)
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        try:
            raw["base"][key] = json.loads(value)
        except json.JSONDecodeError:
            raw["base"][key] = value
    if grid is not None:
        raw["grid"] = grid
    for key in raw.get("grid", {}):
        raw["base"].pop(key, None)
    raw["out"] = str(args.out)
    return parse_sweep(raw, f"benchmarks/sweeps/{name}.json (with flags)")


def run(sweep: Sweep, args: argparse.Namespace) -> list[tuple[Any, dict]]:
    """Run the sweep (unfinished jobs only) and return (job, metrics) of every finished job."""
    summary = run_sweep(sweep, args.executor, args.jobs, args.address)
    failed = [j for j in summary["jobs"] if j.get("status") == "failed"]
    if failed:
        raise RuntimeError(f"{len(failed)} job(s) failed, e.g. {failed[0]['name']}: "
                           f"{failed[0]['error']}")
    return load_results(sweep)


def reduced_note(sweep: Sweep) -> tuple[bool, str]:
    """(is the paper's full protocol, a sentence saying what was run)."""
    job = sweep.jobs[0].overrides
    seeds = sorted({j.overrides["seed"] for j in sweep.jobs})
    iters, sess = job.get("iterations", TrainConfig.iterations), job.get("sessions", 200)
    others = {k: v for k, v in job.items()
              if k not in ("seed", "iterations", "sessions", "reward")
              and k not in {g for j in sweep.jobs for g in j.overrides
                            if j.overrides[g] != job[g]}}
    full = len(seeds) >= 5 and iters >= PAPER_ITERATIONS and sess == 200 and not others
    paper = "" if iters == PAPER_ITERATIONS else f" (paper: {PAPER_ITERATIONS})"
    text = (f"{len(seeds)} seed(s), {iters} iterations{paper}, {sess} sessions"
            + (f", other overrides {others}" if others else "")
            + ("" if full else " -- REDUCED, not the paper's protocol (5 seeds, 100 iterations "
                               "or more, 200 sessions)"))
    return full, text


def mean_std(values: list[list[float]] | list[float]) -> tuple[np.ndarray, np.ndarray]:
    """Mean and (population) standard deviation over the first axis (seeds)."""
    a = np.asarray(values, dtype=float)
    return a.mean(axis=0), a.std(axis=0)


def curves(metrics: list[dict], key: str = "heldout_reward_s") -> np.ndarray:
    """(seeds, iterations) of a curve quantity."""
    return np.asarray([[p[key] for p in m["curve"]] for m in metrics], dtype=float)


def band(ax, x, ys: np.ndarray, label: str, **kw) -> None:
    """Mean line with a +-1 std band over seeds."""
    m, s = ys.mean(axis=0), ys.std(axis=0)
    (line,) = ax.plot(x, m, label=label, **kw)
    ax.fill_between(x, m - s, m + s, color=line.get_color(), alpha=0.2, lw=0)


def cost_line(metrics: list[dict]) -> str:
    """Measured wall time per training run (as recorded in each run's metrics.json)."""
    walls = np.array([m["wall_s"] for m in metrics])
    per = walls.mean()
    source = [m.get("vae", "not recorded") for m in metrics]
    vae = ", ".join(f"{source.count(k)} {k}" for k in ("pretrained", "cache", "resumed",
                                                         "not recorded") if k in source)
    return (f"measured wall time per training run: {per:.0f} s (min {walls.min():.0f}, max "
            f"{walls.max():.0f}, {len(walls)} runs) on {platform.node() or 'this machine'} "
            f"({os.cpu_count()} CPUs, shared with other work); VAE of the runs: {vae}")


def save_fig(dest: O.Outputs, fig, name: str) -> Path:
    """Write ``<name>.png`` into ``dest`` atomically."""
    return dest.save_fig(fig, f"{name}.png")


def finish_plot(dest: O.Outputs, fig, ax, name: str, xlabel: str, ylabel: str, title: str,
                legend_loc: str = "lower right", legend_size: int = 8) -> Path:
    """Label, grid, legend and title one-axes figures alike, then write ``<name>.png``."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size, loc=legend_loc)
    ax.set_title(wrap(title), fontsize=7)
    fig.tight_layout()
    return save_fig(dest, fig, name)


def save_json(dest: O.Outputs, name: str, obj: dict) -> Path:
    """Write ``<name>.json`` into ``dest`` atomically, stamped with the time it was made."""
    return dest.write_json(f"{name}.json", {"generated": time.strftime("%Y-%m-%d %H:%M:%S"),
                                            **obj})


def wrap(text: str, width: int = 110) -> str:
    """A figure title that fits: the protocol note wrapped onto lines."""
    import textwrap

    return "\n".join(textwrap.wrap(text, width))


def exit_with(main) -> None:
    """Run a script's ``main`` and exit with its code; our errors become one ``error:`` line."""
    import sys

    try:
        sys.exit(main())
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt

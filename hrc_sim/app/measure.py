"""``python -m hrc_sim.measure``: measure the skills' durations in physics, or show a table."""

from __future__ import annotations

import argparse
from pathlib import Path

from hrc_sim.robot.measure import MeasureError, format_durations, format_rewards, measure
from hrc_sim.robot.pfl import DEFAULT_SAFETY, SAFETY_MODES
from hrc_sim.util.atomic import check_writable
from hrc_sim.util.cli import HelpParser, run_cli
from hrc_sim.work.timing import (
    DEFAULT_DURATIONS,
    DurationTable,
)


def main(argv: list[str] | None = None) -> int:
    """Measure the skill durations and write the durations file."""
    parser = HelpParser(prog="python -m hrc_sim.measure", description=main.__doc__)
    parser.add_argument("--trials", type=int, default=20, help="trials per variant (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the jitter (default 0)")
    parser.add_argument("--out", type=Path, default=Path("durations.json"),
                        help="durations file to write (default durations.json)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="worker processes (default 1; results do not depend on it)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument("--safety", choices=SAFETY_MODES, default=DEFAULT_SAFETY,
                        help="the safety layer on the skills (pfl, default; nobody is in this "
                        "scene, so it never intervenes) or off")
    parser.add_argument("--show", type=Path, metavar="DURATIONS",
                        help="only print the tables of an existing durations file")
    parser.add_argument("--sweeps", type=Path, metavar="FILE",
                        help="instead, sweep every skill's moving tool once (nobody near) and "
                        "write FILE (.npz; the shipped one: hrc_sim/data/sweeps.npz), what the "
                        "timing rewards check against the person")
    args = parser.parse_args(argv)
    if args.sweeps is not None:
        return run_cli(lambda: _sweep(args.sweeps))
    if args.show is None:
        if args.trials < 1:
            parser.error("--trials must be >= 1")
        if args.jobs < 1:
            parser.error("--jobs must be >= 1")
    return run_cli(lambda: _show(args.show) if args.show is not None else _measure(args))


def _sweep(path: Path) -> int:
    from hrc_sim.robot.sweep import save_sweeps, sweep_skills

    if path.is_dir():
        raise MeasureError(f"{path}: is a folder; --sweeps takes the .npz file to write")
    check_writable(path)
    sweeps = sweep_skills()
    save_sweeps(path, sweeps)
    print(f"wrote {path}: {len(sweeps)} skill variants, "
          f"{sum(len(s.spheres) for s in sweeps.values())} samples of 10 ms")
    return 0


def _show(path: Path) -> int:
    table = DurationTable.load(path)
    print(format_durations(table))
    print()
    print(format_rewards(table))
    return 0


def _measure(args: argparse.Namespace) -> int:
    if args.out.is_dir():
        raise MeasureError(f"{args.out}: is a folder; --out takes the durations file to write")
    check_writable(args.out)
    result = measure(args.trials, args.seed, args.jobs, progress=not args.no_progress,
                     safety=args.safety)
    result.table.save(args.out)
    print(format_durations(result.table))
    print()
    print(format_rewards(result.table))
    print()
    print(f"wrote {args.out}: {sum(len(r) for r in result.results.values())} skill runs in "
          f"{result.wall_s:.1f} s wall, {result.sim_s:.0f} s simulated "
          f"(real-time factor {result.real_time_factor:.1f}, {args.jobs} process(es))")
    if args.out.resolve() != DEFAULT_DURATIONS.resolve():
        print(f"(the shipped default is {DEFAULT_DURATIONS})")
    return 0

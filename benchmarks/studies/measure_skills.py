"""Skill measurement targets: run the full measurement and check them.

    python benchmarks/studies/measure_skills.py [--trials 20] [--seed 0] [--jobs 1] [--out DIR]
        [--publish] [--timestep S] [--iterations N] [--solver newton|cg|pgs]

Targets:

- the IK reaches every waypoint of every trial within 5 mm and 3 degrees;
- at least 95 % of the trials of every variant succeed (each variant's count is printed);
- ``max_speed_ratio <= 1.05`` everywhere and every ``mean_s >= lower_bound_s`` (and each trial's
  duration is at least its own bound);
- the full measurement (20 trials per variant) takes under 2 minutes of wall time on this 2-core
  machine; the simulation's real-time factor is reported.

Exits with status 1 when a target is missed. Writes the measured durations (the format of
``hrc_sim/data/durations.json``) as ``measure_skills.json`` into ``--out`` (``--publish``:
``benchmarks/results/``; the shipped durations file is never written here).
``--timestep``, ``--iterations`` and ``--solver`` measure on a scene with other MuJoCo options
(benchmark only, see ``hrc_sim/app/physics_options.py``; default: the shipped scene): such a
file is not the shipped durations, only something to compare with them.
"""

from __future__ import annotations

import argparse
import sys

from hrc_sim.app import bench_outputs as O
from hrc_sim.app.physics_options import add_arguments, apply
from hrc_sim.robot.measure import format_durations, format_rewards, measure

POS_TOL_M = 0.005
ORI_TOL_DEG = 3.0
MIN_SUCCESS = 0.95
MAX_SPEED_RATIO = 1.05
MAX_WALL_S = 120.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1)
    O.add_arguments(parser, "measure_skills", what="measure_skills.json (the durations)")
    add_arguments(parser)
    args = parser.parse_args()
    dest = O.outputs(args)
    apply(args)
    result = measure(args.trials, args.seed, args.jobs, progress=False, safety=args.safety)
    table = result.table
    print(format_durations(table))
    print()
    print(format_rewards(table))
    print()
    runs = [r for rs in result.results.values() for r in rs]
    planned = [r for r in runs if r.duration_s > 0 or r.success]
    checks: list[tuple[str, bool]] = []
    ik_pos = max(r.ik_pos_err_m for r in planned)
    ik_ori = max(r.ik_ori_err_deg for r in planned)
    ik_failed = [r for r in runs if r.reason.startswith("IK:")]
    checks.append((f"IK: worst waypoint residual {ik_pos * 1e3:.2f} mm, {ik_ori:.2f} deg over "
                   f"{len(planned)} planned skills; {len(ik_failed)} IK failures "
                   f"(target <= {POS_TOL_M * 1e3:.0f} mm, {ORI_TOL_DEG:.0f} deg)",
                   ik_pos <= POS_TOL_M and ik_ori <= ORI_TOL_DEG and not ik_failed))
    for v, s in table.skills.items():
        checks.append((f"success {v}: {s.successes}/{s.trials}",
                       s.successes >= MIN_SUCCESS * s.trials))
    worst = max(table.skills.items(), key=lambda kv: kv[1].max_speed_ratio)
    checks.append((f"max_speed_ratio: worst {worst[1].max_speed_ratio:.3f} ({worst[0]}) "
                   f"(target <= {MAX_SPEED_RATIO})", worst[1].max_speed_ratio <= MAX_SPEED_RATIO))
    below = [v for v, s in table.skills.items() if s.mean_s < s.lower_bound_s]
    below_trials = [r for r in runs if r.success and r.duration_s < r.lower_bound_s]
    tightest = min(table.skills.items(), key=lambda kv: kv[1].mean_s / kv[1].lower_bound_s)
    checks.append((f"mean_s >= lower_bound_s: tightest {tightest[0]} "
                   f"{tightest[1].mean_s:.2f} s vs {tightest[1].lower_bound_s:.2f} s; "
                   f"{len(below_trials)} trials below their own bound",
                   not below and not below_trials))
    checks.append((f"wall time {result.wall_s:.1f} s for {len(runs)} skill runs, "
                   f"{args.jobs} process(es) (target < {MAX_WALL_S:.0f} s at 20 trials); "
                   f"real-time factor {result.real_time_factor:.1f} "
                   f"({result.sim_s:.0f} s simulated)",
                   args.trials != 20 or result.wall_s < MAX_WALL_S))
    failed = 0
    for text, ok in checks:
        failed += not ok
        print(f"[{'PASS' if ok else 'FAIL'}] {text}")
    for r in runs:
        if not r.success:
            print(f"    failed {r.skill}: {r.reason}")
    table.save(dest.path("measure_skills.json"))
    print(dest.describe())
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

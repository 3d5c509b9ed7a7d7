"""Benchmark-only override of the physics scene's MuJoCo options (timestep, solver iterations).

:func:`apply` makes every scene this process builds from then on use ``--timestep``,
``--iterations`` or ``--solver``, without touching a default; worlds already built keep their
options. Results under an override are not the referee's. What each option costs:
docs/design.md §14, "Physics options".
"""

from __future__ import annotations

import argparse

import mujoco

import hrc_sim.cell.scene as scene
from hrc_sim.robot.pfl import DEFAULT_SAFETY, SAFETY_MODES

SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG,
           "pgs": mujoco.mjtSolver.mjSOL_PGS}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The override flags (default: the shipped scene, unchanged) and the safety layer's mode
    (``--safety``: the referee's, the executor's)."""
    parser.add_argument("--safety", choices=SAFETY_MODES, default=DEFAULT_SAFETY,
                        help="the safety layer on the robot's skills: pfl (default) or off (the "
                        "robot as planned; hrc_sim.robot.guard)")
    g = parser.add_argument_group("physics options (benchmark only; default: the shipped scene)")
    g.add_argument("--timestep", type=float, default=None,
                   help="MuJoCo timestep [s] of every scene built (shipped: 0.002)")
    g.add_argument("--iterations", type=int, default=None,
                   help="constraint solver iterations (shipped: MuJoCo's default, 100)")
    g.add_argument("--solver", choices=sorted(SOLVERS), default=None,
                   help="constraint solver (shipped: newton)")


def apply(args: argparse.Namespace) -> dict[str, object]:
    """Install the override given by the flags; returns what was overridden (empty: nothing)."""
    over: dict[str, object] = {k: getattr(args, k) for k in ("timestep", "iterations", "solver")
                               if getattr(args, k, None) is not None}
    if args.timestep is not None and not 0.0 < args.timestep <= 0.02:
        raise SystemExit(f"--timestep {args.timestep}: expected a value in (0, 0.02] s")
    if args.iterations is not None and args.iterations < 1:
        raise SystemExit(f"--iterations {args.iterations}: expected >= 1")
    if not over:
        return over
    base = scene._base_spec

    def patched(options: scene.SceneOptions) -> mujoco.MjSpec:
        spec = base(options)
        if args.timestep is not None:
            spec.option.timestep = args.timestep
        if args.iterations is not None:
            spec.option.iterations = args.iterations
        if args.solver is not None:
            spec.option.solver = SOLVERS[args.solver]
        return spec

    scene._base_spec = patched
    return over

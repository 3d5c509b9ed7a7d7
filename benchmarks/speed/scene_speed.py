"""mj_step rate of the packaging scene (YuMi holding its home pose, props at rest).

    python benchmarks/speed/scene_speed.py [--steps 2000] [--runs 5] [--out DIR] [--publish]

Prints the median over runs of steps per second and the real-time factor at the scene's 2 ms
timestep, and writes them as ``scene_speed.json`` into ``--out`` (``--publish``:
``benchmarks/results/``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco

from hrc_sim.app import bench_outputs as O
from hrc_sim.cell.scene import home_qpos, load_model


def steps_per_second(model: mujoco.MjModel, steps: int) -> float:
    """Steps per second from the home keyframe."""
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model)
    data.ctrl[:] = model.key_ctrl[0]
    mujoco.mj_forward(model, data)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--runs", type=int, default=5)
    O.add_arguments(parser, "scene_speed")
    args = parser.parse_args()
    dest = O.outputs(args)
    model = load_model()
    rates = [steps_per_second(model, args.steps) for _ in range(args.runs)]
    med = statistics.median(rates)
    print(f"packaging scene: median {med:,.0f} mj_step/s over {args.runs} runs of {args.steps} "
          f"steps (min {min(rates):,.0f}, max {max(rates):,.0f}); real-time factor "
          f"{med * model.opt.timestep:.1f}x; nq={model.nq}, ngeom={model.ngeom}")
    dest.write_json("scene_speed.json", {
        "steps": args.steps, "steps_per_s": rates, "steps_per_s_median": med,
        "timestep_s": model.opt.timestep, "real_time_factor": med * model.opt.timestep,
        "nq": model.nq, "ngeom": model.ngeom})
    print(dest.describe())


if __name__ == "__main__":
    main()

"""Retargeting speed (frames/s) and keypoint errors per clip.

Runs :func:`hrc_sim.retarget.retarget_clip` on every BVH given (default: the real CMU clips in
``../shared/mocap/cmu``) and on a humanoid-FK motion (targets the humanoid can reach exactly),
one process, one thread. Prints one line per clip and a total; the issue's target is >= 200
frames/s with mean <= 3 cm and max <= 8 cm.

    python benchmarks/retarget_speed.py [--bvh FILE ...] [--fk-frames 1000]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

from hrc_sim.humanoid import KEYPOINTS, humanoid_model, keypoint_sites
from hrc_sim.retarget import _posture, retarget, retarget_clip

SHARED_CMU = Path(__file__).resolve().parents[2] / "shared" / "mocap" / "cmu"


def fk_keypoints(n: int, seed: int = 0) -> np.ndarray:
    """(n, K, 3) keypoints of the standard humanoid moving every joint smoothly (60 % of range)."""
    model = humanoid_model()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    base = _posture(model)
    lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
    t = np.arange(n)[:, None] / 100.0
    q = np.tile(base, (n, 1))
    q[:, 7:] = (lo + hi) / 2 + 0.3 * (hi - lo) * np.sin(
        2 * np.pi * rng.uniform(0.3, 1.5, model.nq - 7) * t + rng.uniform(0, 6.3, model.nq - 7))
    q[:, 0] += 1.2 * t[:, 0]
    ids = [model.site(s).id for s in keypoint_sites().values()]
    out = np.empty((n, len(ids), 3))
    for i in range(n):
        data.qpos[:] = q[i]
        mujoco.mj_kinematics(model, data)
        out[i] = data.site_xpos[ids]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bvh", type=Path, nargs="*", default=None,
                        help="BVH files (default: every clip in ../shared/mocap/cmu)")
    parser.add_argument("--fk-frames", type=int, default=1000)
    args = parser.parse_args()
    from hrc_sim.mocap import read_bvh

    files = args.bvh if args.bvh is not None else sorted(SHARED_CMU.glob("*.bvh"))
    total_frames, total_s = 0, 0.0
    print(f"{'clip':<14} {'frames':>6} {'fps':>5} {'mean_cm':>7} {'max_cm':>7} {'frames/s':>8}")
    jobs = [(f.name, lambda f=f: retarget_clip(read_bvh(f))) for f in files]
    jobs.append(("humanoid-FK", lambda: retarget(fk_keypoints(args.fk_frames), KEYPOINTS, 100.0,
                                                 scale=1.0)))
    for name, job in jobs:
        t0 = time.perf_counter()
        result = job()
        dt = time.perf_counter() - t0
        n = result.qpos.shape[0]
        total_frames, total_s = total_frames + n, total_s + dt
        print(f"{name:<14} {n:>6} {result.fps:>5.0f} {100 * result.mean_err:>7.2f} "
              f"{100 * result.max_err:>7.2f} {n / dt:>8.0f}")
    print(f"{'total':<14} {total_frames:>6} {'':>5} {'':>7} {'':>7} {total_frames / total_s:>8.0f}")


if __name__ == "__main__":
    main()

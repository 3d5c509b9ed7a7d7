"""Retargeting speed (frames/s) and keypoint errors per clip, now and (optionally) before.

Runs :func:`hrc_sim.human.retarget.retarget_clip` on every BVH given (default: the real CMU clips in
``../shared/mocap/cmu``, ``$HRC_SHARED_DIR`` naming another ``../shared``; else the trimmed ones in
``tests/data/cmu``; none at all is an error) and on a humanoid-FK motion (targets the humanoid
can reach exactly), one process, one BLAS thread. Prints one line per clip and a total: frames
per CPU second of this process (``cpu_f/s``: per core, the figure that does not depend on how
loaded the machine is) and per wall second (``wall_f/s``), and the mean and max keypoint errors.
The issue's target is >= 1,000 frames/s per core with mean <= 1 cm and max <= 6 cm on the CMU
clips.

``--before REV`` runs the same clips through the retargeter of git revision ``REV`` as well (its
``hrc_sim/human/retarget.py`` loaded beside the current package; e.g. ``9deecc3``, the last one on
mink), so one run prints the figures before and after.

    python benchmarks/speed/retarget_speed.py [--bvh FILE ...] [--fk-frames 1000] [--before REV]
                                        [--out DIR] [--publish]

The rows also go to ``retarget_speed.json`` in ``--out`` (``--publish``: ``benchmarks/results/``).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy: one core means one BLAS thread

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from types import ModuleType  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from hrc_sim.app import bench_outputs as O  # noqa: E402
from hrc_sim.human.humanoid import KEYPOINTS, humanoid_model, keypoint_sites  # noqa: E402
from hrc_sim.human.ik import relaxed_pose  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SHARED_CMU = Path(os.environ.get("HRC_SHARED_DIR", ROOT.parent / "shared")) / "mocap" / "cmu"
TESTS_CMU = ROOT / "tests" / "data" / "cmu"


def default_clips() -> list[Path]:
    """The BVH clips of ``SHARED_CMU``, else those of ``TESTS_CMU`` (empty: neither has one)."""
    for folder in (SHARED_CMU, TESTS_CMU):
        files = sorted(folder.glob("*.bvh"))
        if files:
            if folder != SHARED_CMU:
                print(f"note: no clip in {SHARED_CMU}; timing the {len(files)} clips of "
                      f"{folder}", file=sys.stderr)
            return files
    return []


def fk_keypoints(n: int, seed: int = 0) -> np.ndarray:
    """(n, K, 3) keypoints of the standard humanoid moving every joint smoothly (60 % of range)."""
    model = humanoid_model()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(seed)
    base = relaxed_pose(model)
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


def retargeter_at(rev: str) -> ModuleType:
    """``hrc_sim/human/retarget.py`` of git revision ``rev``, imported as its own module."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:hrc_sim/human/retarget.py"],
                         capture_output=True, text=True, check=True).stdout
    path = Path(tempfile.mkdtemp()) / f"retarget_{rev}.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return module


def run(label: str, retargeter: ModuleType, clips: list, fk: np.ndarray) -> list[dict]:
    """Print one line per clip and the total for one retargeter; the rows, as printed."""
    print(f"{label}\n{'clip':<14} {'frames':>6} {'fps':>5} {'mean_cm':>7} {'max_cm':>7} "
          f"{'cpu_f/s':>8} {'wall_f/s':>8}")
    jobs = [(name, lambda c=c: retargeter.retarget_clip(c)) for name, c in clips]
    jobs.append(("humanoid-FK", lambda: retargeter.retarget(fk, KEYPOINTS, 100.0, scale=1.0)))
    frames = cpu = wall = 0.0
    worst_mean = worst_max = 0.0
    rows = []
    for name, job in jobs:
        c0, w0 = time.process_time(), time.perf_counter()
        result = job()
        dc, dw = time.process_time() - c0, time.perf_counter() - w0
        n = result.qpos.shape[0]
        frames, cpu, wall = frames + n, cpu + dc, wall + dw
        if name != "humanoid-FK":
            worst_mean, worst_max = max(worst_mean, result.mean_err), max(worst_max,
                                                                          result.max_err)
        print(f"{name:<14} {n:>6} {result.fps:>5.0f} {100 * result.mean_err:>7.2f} "
              f"{100 * result.max_err:>7.2f} {n / dc:>8.0f} {n / dw:>8.0f}")
        rows.append({"clip": name, "frames": n, "fps": float(result.fps),
                     "mean_err_cm": 100 * result.mean_err, "max_err_cm": 100 * result.max_err,
                     "cpu_frames_per_s": n / dc, "wall_frames_per_s": n / dw})
    print(f"{'total':<14} {frames:>6.0f} {'':>5} {100 * worst_mean:>7.2f} {100 * worst_max:>7.2f} "
          f"{frames / cpu:>8.0f} {frames / wall:>8.0f}   (errors: the worst real clip)")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bvh", type=Path, nargs="*", default=None,
                        help="BVH files (default: every clip in ../shared/mocap/cmu, else in "
                        "tests/data/cmu)")
    parser.add_argument("--fk-frames", type=int, default=1000)
    parser.add_argument("--before", default=None, metavar="REV",
                        help="also run the retargeter of this git revision")
    O.add_arguments(parser, "retarget_speed", what="retarget_speed.json")
    args = parser.parse_args()
    dest = O.outputs(args)
    from hrc_sim.human import retarget
    from hrc_sim.human.mocap import read_bvh

    files = args.bvh if args.bvh is not None else default_clips()
    if not files:
        where = ("--bvh gave none" if args.bvh is not None
                 else f"none in {SHARED_CMU} or {TESTS_CMU}")
        raise SystemExit(f"error: no BVH clip to time ({where}); give --bvh FILE ...")
    clips = [(f.name, read_bvh(f)) for f in files]
    fk = fk_keypoints(args.fk_frames)
    doc = {}
    if args.before:
        doc[f"before {args.before}"] = run(f"before ({args.before})",
                                           retargeter_at(args.before), clips, fk)
        print()
    doc["now"] = run("now", retarget, clips, fk)
    dest.write_json("retarget_speed.json", doc)
    print(dest.describe())


if __name__ == "__main__":
    main()

"""Motion benchmark: generation time of the default data set and realism figures, ours beside
the real CMU clips (``../shared/mocap/cmu``).

    python benchmarks/studies/motion.py [--sessions 200] [--workers 2] [--keep] [--out DIR]
        [--publish]

Prints: wall time to generate and write N sessions; per source (ours, each CMU clip) the
walking-bout cruise speeds, foot skate while in contact, and joint-speed percentiles over
walking frames (pelvis faster than 0.5 m/s, so standing time does not dilute ours). Metric
definitions: :mod:`hrc_sim.human.mocap.metrics`. The CMU ``02_01`` and ``007_04`` files start with
an added T-pose frame, dropped here (their README). The figures also go to ``motion.json`` in
``--out`` (``--publish``: ``benchmarks/results/``); ``--keep`` keeps the sessions in
``OUT/sessions``.

The retargeting figures (frames/s onto the humanoid) belong to ``retarget_benchmark`` below,
to be filled in by the retargeting module's owner.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.human.mocap import ROKOKO21, Clip, keypoints, mapping_for, read_bvh
from hrc_sim.human.mocap.dataset import load_session
from hrc_sim.human.mocap.gait import gaussian_smooth
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_sessions
from hrc_sim.human.mocap.metrics import foot_skate, joint_speed_percentiles, walking_bouts
from hrc_sim.human.mocap.skeleton import KEYPOINTS

CMU = Path(__file__).resolve().parents[3] / "shared" / "mocap" / "cmu"
T_POSE_FIRST = {"02_01.bvh", "007_04.bvh"}


def walking_frames(kp: np.ndarray, fps: float, v_min: float = 0.5) -> np.ndarray:
    """Frames where the smoothed pelvis horizontal speed exceeds ``v_min``."""
    hips = kp[:, KEYPOINTS.index("hips"), :2]
    v = gaussian_smooth(np.linalg.norm(np.gradient(hips, axis=0) * fps, axis=1), 0.25 * fps)
    return v > v_min


def figures(kps: list[tuple[np.ndarray, float]]) -> dict[str, float]:
    """Pooled realism figures over several clips' keypoints."""
    bouts, skate, share, speeds, wrist, ankle = [], [], [], [], [], []
    for kp, fps in kps:
        bouts += walking_bouts(kp, fps)
        fs = foot_skate(kp, fps)
        skate.append(fs["mean"])
        share.append(fs["contact_share"])
        walk = walking_frames(kp, fps)
        if walk.sum() > fps:
            speeds.append(joint_speed_percentiles(kp, fps, frames=walk))
            wrist.append(joint_speed_percentiles(kp, fps, joints=("l_hand", "r_hand"),
                                                 frames=walk))
            ankle.append(joint_speed_percentiles(kp, fps, joints=("l_foot", "r_foot"),
                                                 frames=walk))
    out = {"bouts": len(bouts), "bout_speed_min": min(bouts, default=np.nan),
           "bout_speed_median": float(np.median(bouts)) if bouts else np.nan,
           "bout_speed_max": max(bouts, default=np.nan), "skate_cm_s": 100 * float(np.mean(skate)),
           "contact_share": float(np.mean(share))}
    for name, rows in (("all", speeds), ("wrist", wrist), ("ankle", ankle)):
        for q in ("p50", "p95", "p99"):
            out[f"{name}_{q}"] = float(np.mean([r[q] for r in rows])) if rows else np.nan
    return out


def retarget_benchmark() -> None:
    """Placeholder slot for the retargeting frames/s figure (owned by hrc_sim.human.retarget)."""
    print("retarget frames/s: see the retargeting benchmark (not part of hrc_sim.human.mocap)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--keep", action="store_true", help="keep the sessions in OUT/sessions")
    O.add_arguments(ap, "motion", what="motion.json (and the sessions with --keep)")
    args = ap.parse_args()
    dest = O.outputs(args)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out / "sessions" if args.keep else Path(tmp)
        t0 = time.perf_counter()
        paths = generate_sessions(args.sessions, args.seed, out, GeneratorConfig(), args.workers)
        gen_s = time.perf_counter() - t0
        frames = 0
        ours = []
        t0 = time.perf_counter()
        for p in paths:
            clip, _ = load_session(p)
            frames += clip.n_frames
            ours.append((keypoints(clip, mapping_for(clip.skeleton)), clip.fps))
        load_s = time.perf_counter() - t0
        size_mb = sum(p.stat().st_size for p in paths) / 1e6
    print(f"generated {len(paths)} sessions ({frames / 100 / 60:.1f} min of 100 Hz motion, "
          f"{size_mb:.0f} MB BVH) in {gen_s:.1f} s; reading them back took {load_s:.1f} s")
    long = Clip(ROKOKO21, 100.0, np.zeros((60_000, 3)),
                np.broadcast_to(np.eye(3), (60_000, ROKOKO21.n_joints, 3, 3)).copy())
    fk = []
    for _ in range(5):
        t0 = time.perf_counter()
        long.positions()
        fk.append(time.perf_counter() - t0)
    print(f"forward kinematics of a 10-minute 100 Hz clip: median {np.median(fk):.3f} s (5 runs)")
    rows = {"ours": figures(ours)}
    if CMU.is_dir():
        for f in sorted(CMU.glob("*.bvh")):
            clip = read_bvh(f)
            kp = keypoints(clip, mapping_for(clip.skeleton))
            if f.name in T_POSE_FIRST:
                kp = kp[1:]
            rows[f.stem] = figures([(kp, clip.fps)])
    else:
        print(f"(no CMU clips at {CMU})")
    keys = list(rows["ours"])
    print(f"{'figure':20s}" + "".join(f"{k:>10s}" for k in rows))
    for k in keys:
        print(f"{k:20s}" + "".join(f"{rows[r][k]:10.3f}" for r in rows))
    retarget_benchmark()
    dest.write_json("motion.json", {
        "sessions": len(paths), "generate_s": gen_s, "read_s": load_s, "size_mb": size_mb,
        "fk_10_min_clip_s": float(np.median(fk)), "figures": rows})
    print(dest.describe())


if __name__ == "__main__":
    main()

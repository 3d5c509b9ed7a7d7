"""Motion realism: the synthetic sessions measured against real mocap, the same way on both.

    python benchmarks/studies/realism.py [--sessions 40] [--motion v1 v2] [--real DIR ...]
                                 [--run RUN_DIR] [--out DIR] [--publish]

Real clips: ``../shared/mocap/cmu`` (when present) plus every ``--real DIR`` (its ``*.bvh``; a
folder without one is an error), on any rig of :data:`hrc_sim.human.mocap.rigs.RIGS` (the rigs the
retargeter reads). A measure a clip cannot give (no walking bout, no step, no foot contact) is
left out of that measure's real range and reported as absent, with the reason.

Synthetic: for each motion style of ``--motion`` (:mod:`hrc_sim.human.mocap.styles`; default both v1
and v2), the first ``--sessions`` sessions of the default data set in that style
(``hrc_sim.human.mocap.default_dataset``: 200 sessions, seed 0, the generator's defaults; generated
once and cached; where a style's 200-session set is not cached, only the first ``--sessions``
are generated), which take the eight partners in turn. Both
are mapped onto the 17 keypoints of ``hrc_sim.human.mocap.KEYPOINTS`` with the rig table
(``mapping_for``) and measured by :mod:`hrc_sim.human.mocap.realism` (definitions and thresholds
there and in the section). A leading T-pose frame (both wrists at shoulder height, far apart)
is dropped.

The Fréchet distance is taken in the latent space of the ST-GCN VAE of ``--run DIR``
(``DIR/vae.pt``) between 25-frame windows of walking (mean pelvis speed above 0.5 m/s, a window
every 5 frames at 100 Hz), on the 21 suit joints. Real clips are brought into the VAE's input
frame: resampled to 100 Hz, the floor (1st percentile of the lowest foot point) moved to the
synthetic floor, and each window turned and moved so that its first-frame pelvis and heading
are those of a randomly drawn synthetic walking window (the VAE reads world coordinates, and
the real clips walk anywhere). One real clip is one person on one rig, so it is compared with one
synthetic partner: the real range is, for each real clip, its distance to the other real clips'
windows; the synthetic value is, for each real clip, the median over partners of the distance
of as many windows of one partner (mean of 5 draws) to the same other real clips' windows, so
both use the same reference and the same sample sizes. Beside it: all synthetic against all
real windows, and the synthetic train partners against the test partners (the scale of a
difference between people the learner has to bridge anyway).

Writes ``realism.json`` (every per-clip and per-session figure), ``realism.png`` and the
``realism`` block of its page into ``--out``; ``--publish`` writes the published ones
(``benchmarks/results/realism.{json,png}`` and the block of ``docs/results/realism.md``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from realism_data import (
    CMU,
    LITERATURE,
    absent,
    load_real,
    load_synthetic,
    measurable,
    measure_all,
    per_clip_values,
    table,
)
from realism_frechet import frechet_rows
from realism_report import markdown, plot

from hrc_sim.app import bench_outputs as O
from hrc_sim.human.mocap import realism as R
from hrc_sim.human.mocap.styles import MOTION_STYLES


def main() -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/studies/realism.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sessions", type=int, default=40,
                    help="synthetic sessions from the default data set (default 40)")
    ap.add_argument("--motion", nargs="+", choices=tuple(MOTION_STYLES), default=["v1", "v2"],
                    help="motion styles of the synthetic sessions (default: v1 v2)")
    ap.add_argument("--real", type=Path, action="append", default=[],
                    help="another folder of real BVH clips (repeatable)")
    ap.add_argument("--run", type=Path, default=None,
                    help="training run folder whose vae.pt gives the latent space")
    ap.add_argument("--no-cmu", action="store_true", help="leave ../shared/mocap/cmu out")
    O.add_arguments(ap, "realism", what="realism.json, realism.png and the page's block")
    args = ap.parse_args()
    dest = O.outputs(args)
    if args.sessions < 1:
        ap.error("--sessions must be at least 1")
    t0 = time.perf_counter()
    folders = ([CMU] if CMU.is_dir() and not args.no_cmu else []) + list(args.real)
    if not folders:
        raise ValueError(f"no real clips: {CMU} is absent and no --real DIR was given")
    real, unmeasured = measurable(load_real(folders))
    versions: dict[str, dict] = {}
    for m in dict.fromkeys(args.motion):
        data, syn = load_synthetic(args.sessions, m)
        measure_all(syn)
        fd = frechet_rows(args.run, real, syn)
        versions[m] = {"data": data, "syn": syn, "fd": fd, "rows": table(real, syn, fd)}
    seconds = time.perf_counter() - t0
    plot(real, versions, dest)
    for c in real + [s for v in versions.values() for s in v["syn"]]:
        for r in c["measures"]["reaches"]:
            r.pop("profile", None)
    doc = {"command": " ".join(sys.argv), "seconds": seconds,
           "versions": {m: {
               "synthetic_data": str(v["data"]),
               "synthetic_sessions": [s["name"] for s in v["syn"]],
               "rows": v["rows"], "frechet": v["fd"],
               "per_session": {s["name"]: per_clip_values(s["measures"]) for s in v["syn"]},
               "synthetic_counts": {s["name"]: {"steps": len(s["measures"]["steps"]),
                                                "reaches": len(s["measures"]["reaches"]),
                                                "walking_s": s["measures"]["walking_s"]}
                                    for s in v["syn"]}} for m, v in versions.items()},
           "real_clips": {c["name"]: {"path": c["path"], "fps": c["fps"],
                                      "tpose_frames_dropped": c["tpose"]} for c in real},
           "thresholds": {k: getattr(R, k) for k in (
               "RATE", "SMOOTH_S", "SPEED_STEP_S", "MOVING_V", "WALK_V", "BOUT_MIN_S",
               "SWING_V", "SWING_MIN_S", "STEP_S", "CONTACT_M", "FLOOR_PERCENTILE",
               "FLOOR_WINDOW_S", "REACH_START_V", "REACH_PEAK_V", "REACH_S", "REACH_PELVIS_V",
               "REACH_STRAIGHT")},
           "literature": LITERATURE,
           "per_clip": {c["name"]: per_clip_values(c["measures"]) for c in real},
           "absent": {c["name"]: absent(c["measures"]) for c in real},
           "unmeasured": unmeasured,
           "real_measures": {c["name"]: c["measures"] for c in real}}
    dest.write_json("realism.json", doc)
    md = markdown(versions, args, real, seconds, dest.link("realism.png"), unmeasured)
    print(md)
    dest.write_section("realism", md)
    print(f"\nrealism.json, realism.png and the realism section {dest.describe()}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (ValueError, OSError) as exc:  # MocapError is a ValueError: one line, the file named
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)

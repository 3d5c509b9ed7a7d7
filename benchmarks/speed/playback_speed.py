"""Playback speed and event timing of sessions played in the packaging scene
(hrc_sim.human.playback).

Generates ``--sessions`` synthetic sessions into a temporary folder, then

1. plays the first ``--seconds`` of session 0 (with YuMi, and without) and prints the real-time
   factor of the physics loop (simulated seconds per wall second; the retargeting is cached and
   timed separately);
2. plays a short slice around every annotated event of every session and prints the difference
   between the event the scene reports (barcode read, sheet placed, tape picked) and the
   annotation's ``event_s``.

The figures also go to ``playback_speed.json`` in ``--out`` (``--publish``:
``benchmarks/results/``).

``python benchmarks/speed/playback_speed.py [--sessions 4] [--seed 3] [--seconds 10] [--out DIR]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.human.mocap import generate_sessions
from hrc_sim.human.playback import ScenePlayer, annotated_events


def real_time_factor(bvh: Path, seconds: float, with_robot: bool, cache: Path) -> tuple[float,
                                                                                        float]:
    """(real-time factor, setup seconds) of playing ``seconds`` of a session."""
    t = time.perf_counter()
    player = ScenePlayer(bvh, 0.0, seconds, with_robot=with_robot, cache_dir=cache)
    setup = time.perf_counter() - t
    t = time.perf_counter()
    player.run()
    return player.time / (time.perf_counter() - t), setup


def event_offsets(bvh: Path, cache: Path) -> list[tuple[str, float, float]]:
    """(kind, annotated s, reported - annotated s) for every annotated event of a session."""
    out = []
    probe = ScenePlayer(bvh, 0.0, 0.2, with_robot=False, cache_dir=cache)
    for kind, t_ev, _ in annotated_events(probe.annotation):
        player = ScenePlayer(bvh, max(0.0, t_ev - 0.6), t_ev + 0.4, with_robot=False,
                             cache_dir=cache)
        player.run()
        got = [e.time_s for e in player.events if e.kind == kind]
        out.append((kind, t_ev, (min(got, key=lambda x: abs(x - t_ev)) - t_ev) if got
                    else float("nan")))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sessions", type=int, default=4)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=10.0)
    O.add_arguments(parser, "playback_speed")
    args = parser.parse_args()
    dest = O.outputs(args)
    doc: dict = {"sessions": args.sessions, "seed": args.seed, "seconds": args.seconds,
                 "cpus": os.cpu_count()}
    with tempfile.TemporaryDirectory() as tmp:
        folder, cache = Path(tmp) / "sessions", Path(tmp) / "cache"
        bvhs = generate_sessions(args.sessions, args.seed, folder, workers=1)
        t = time.perf_counter()
        ScenePlayer(bvhs[0], 0.0, args.seconds, cache_dir=cache)  # retargets and caches
        frames = int(args.seconds * 100)
        doc["retarget_setup_s"] = time.perf_counter() - t
        print(f"retarget + setup of {args.seconds:g} s: {doc['retarget_setup_s']:.1f} s "
              f"(about {frames} frames)")
        for robot in (True, False):
            rtf, setup = real_time_factor(bvhs[0], args.seconds, robot, cache)
            key = "with_yumi" if robot else "without_yumi"
            doc[f"real_time_factor_{key}"], doc[f"cached_setup_s_{key}"] = rtf, setup
            print(f"real-time factor {'with' if robot else 'without'} YuMi: {rtf:.1f} "
                  f"(cached setup {setup:.2f} s, cpus {os.cpu_count()})")
        rows = [(b.stem, *r) for b in bvhs for r in event_offsets(b, cache)]
        doc["events"] = [{"session": s, "kind": k, "annotated_s": t_ev,
                          "reported_minus_annotated_s": None if np.isnan(d) else d}
                         for s, k, t_ev, d in rows]
        for kind in ("barcode_read", "sheet_placed", "tape_picked"):
            d = np.array([r[3] for r in rows if r[1] == kind]) * 1000.0
            if len(d):
                print(f"{kind:<13} n={len(d):3d}  reported - annotated: mean {np.nanmean(d):+6.1f}"
                      f" ms, min {np.nanmin(d):+6.1f}, max {np.nanmax(d):+6.1f}, missing "
                      f"{int(np.isnan(d).sum())}")
    dest.write_json("playback_speed.json", doc)
    print(dest.describe())


if __name__ == "__main__":
    main()

"""Annotating recordings where the truth is known: generated sessions re-exported under another
rig, rest pose, frame rate and room frame, their annotations dropped, then annotated again.

    python benchmarks/studies/annotate_accuracy.py [--sessions 20] [--first 0] [--motion v1|v2]
                                           [--keep] [--out DIR] [--publish]

Session i of the default data set (its first ``--sessions``) is re-exported by
:func:`hrc_sim.human.mocap.export.reexport` under the Mixamo (``mixamorig:`` names), Rokoko Newton,
Xsens MVN or Perception Neuron rig in turn, at 60, 120, 90 or 50 fps (the four cycling
independently of the rigs), every joint's rest frame turned by 25 degrees, and placed in a room
frame shifted up to 3 m and turned by any heading (seeded per session). ``annotate`` then
estimates the placement and detects the events, as ``python -m hrc_sim.mocap annotate REC.bvh
--partner P --out REC.json`` does. Measured: the sessions whose phases come back identical
(kinds, box type, position, next), the event times against the generator's, and the placement
against the truth. ``--keep`` keeps the re-exported recordings with their annotations in
``OUT/recordings`` (a folder ``python -m hrc_sim.train --data DIR`` reads). ``--motion`` picks
the data set's motion style (:mod:`hrc_sim.human.mocap.styles`; the annotator's thresholds were
tuned
on v1). Writes ``annotate_accuracy.json`` (every session's row) and the ``annotate`` block
(``annotate_<style>`` for a style that is not the default) of its page into ``--out``
(``--publish``: the published ones).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.human.mocap import GeneratorConfig, default_dataset, load_session, write_bvh
from hrc_sim.human.mocap.annotate import annotate
from hrc_sim.human.mocap.export import reexport
from hrc_sim.human.mocap.rigs import RIGS
from hrc_sim.human.mocap.skeleton import MocapError
from hrc_sim.human.mocap.styles import DEFAULT_MOTION, MOTION_STYLES
from hrc_sim.human.mocap.suit import Placement
from hrc_sim.util.atomic import write_text_atomic

RIG_CYCLE = (("mixamo", "mixamorig:"), ("rokoko_newton", ""), ("xsens_mvn", ""),
             ("perception_neuron", ""))
FPS_CYCLE = (60.0, 120.0, 90.0, 50.0, 60.0)
TOLERANCE_S = 0.1


def truth_placement(i: int) -> Placement:
    """The room frame of re-exported session i (seeded)."""
    rng = np.random.default_rng([17, i])
    return Placement(tuple(rng.uniform(-3.0, 3.0, 2)), float(rng.uniform(0.0, 360.0)))


def reexport_session(src: Path, i: int, out: Path) -> tuple[Path, dict, Placement, str, float]:
    """Re-export session i to ``out/rec_XXXX.bvh``; its truth annotation, placement, rig, fps."""
    clip, truth = load_session(src / f"session_{i:04d}.bvh")
    key, prefix = RIG_CYCLE[i % len(RIG_CYCLE)]
    fps = FPS_CYCLE[i % len(FPS_CYCLE)]
    rig = next(r for r in RIGS if r.key == key)
    place = truth_placement(i)
    rec = reexport(clip, rig, fps, place, seed=i, prefix=prefix)
    path = out / f"rec_{i:04d}.bvh"
    write_bvh(rec, path)
    return path, truth, place, rig.label, fps


def compare(truth: dict, ann: dict) -> tuple[bool, list[float]]:
    """Identical phases (kind and truth), and the event time errors (s) when they are."""
    key = [(p["kind"], p["truth"]) for p in truth["phases"]]
    same = key == [(p["kind"], p["truth"]) for p in ann["phases"]]
    errs = [b["event_s"] - a["event_s"] for a, b in zip(truth["phases"], ann["phases"],
                                                         strict=False)] if same else []
    return same, errs


def placement_error(est: dict, place: Placement) -> tuple[float, float]:
    """Offset error (m, at the table's centre) and heading error (deg) of an estimate."""
    e = Placement.from_dict(est)
    probe = place.inverse().apply(np.array([[0.6, 0.0, 0.0]]))
    d = float(np.linalg.norm(e.apply(probe)[0, :2] - [0.6, 0.0]))
    dh = abs((e.heading_deg - place.heading_deg + 180.0) % 360.0 - 180.0)
    return d, dh


def run(n: int, first: int, out: Path, motion: str = DEFAULT_MOTION) -> dict:
    """Re-export, annotate and compare sessions first..first+n-1 of the ``motion`` data set."""
    src = default_dataset(config=GeneratorConfig(motion=motion))
    rows = []
    for i in range(first, first + n):
        t0 = time.perf_counter()
        path, truth, place, rig, fps = reexport_session(src, i, out)
        try:
            ann = annotate(path, partner=truth["partner"])
        except MocapError as exc:  # counted as a failure, not a crash of the benchmark
            print(f"session {i:3d}: {exc}")
            ann = {"phases": [], "placement": {"offset": [0.0, 0.0], "heading_deg": 0.0}}
        else:
            write_text_atomic(path.with_suffix(".json"), json.dumps(ann, indent=1) + "\n")
        same, errs = compare(truth, ann)
        d, dh = placement_error(ann["placement"], place)
        rows.append({"session": i, "rig": rig, "fps": fps, "phases": len(truth["phases"]),
                     "same": same, "errors": errs, "offset_err_m": d, "heading_err_deg": dh,
                     "seconds": time.perf_counter() - t0})
        worst = max(map(abs, errs)) if errs else float("nan")
        print(f"session {i:3d} {rig:17s} {fps:5.0f} fps: phases {'same' if same else 'DIFFER'}"
              f" ({len(truth['phases'])}), worst event {worst:.3f} s, placement {d * 100:.1f} cm"
              f" / {dh:.2f} deg", flush=True)
    return {"rows": rows}


def section(res: dict, n: int, motion: str = DEFAULT_MOTION) -> str:
    rows = res["rows"]
    errs = np.abs(np.concatenate([r["errors"] for r in rows if r["errors"]] or [[np.nan]]))
    same = sum(r["same"] for r in rows)
    n_ev = sum(r["phases"] for r in rows)
    within = int(np.sum(errs <= TOLERANCE_S))
    off = np.array([r["offset_err_m"] for r in rows]) * 100
    head = np.array([r["heading_err_deg"] for r in rows])
    lines = [
        "## Annotating recordings (`benchmarks/studies/annotate_accuracy.py`)"
        + ("" if motion == DEFAULT_MOTION else f", motion {motion}"),
        "",
        f"`python benchmarks/studies/annotate_accuracy.py --sessions {n}"
        + ("" if motion == DEFAULT_MOTION else f" --motion {motion}")
        + f"`: the first {n} sessions of the "
        + ("default data set" if motion == DEFAULT_MOTION else
           f"{motion} data set (the default set's plans and events, motion style {motion})")
        + " re-exported under the Mixamo (`mixamorig:` names), Rokoko Newton, "
        "Xsens MVN and Perception Neuron rigs in turn (their extra trunk joints, head-top and "
        "finger leaves, no toes on Perception Neuron), at 60/120/90/50/60 fps, every rest frame "
        "turned 25 degrees, in a room frame shifted up to 3 m and turned by any heading; "
        "annotations dropped; then `annotate` with the placement estimated from the hands.",
        "",
        "| measure | value |",
        "| --- | --- |",
        f"| sessions with identical phases (kind, box type, position, next) | {same} / {n} |",
        f"| events within {TOLERANCE_S} s of the generator's | {within} / {n_ev} |",
        f"| event time error, mean / p95 / max | {np.mean(errs):.3f} / "
        f"{np.percentile(errs, 95):.3f} / {np.max(errs):.3f} s |",
        f"| placement error at the table, median / max | {np.median(off):.1f} / "
        f"{np.max(off):.1f} cm |",
        f"| heading error, median / max | {np.median(head):.2f} / {np.max(head):.2f} deg |",
        f"| time per session (re-export, write, read, annotate) | "
        f"{np.mean([r['seconds'] for r in rows]):.1f} s |",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sessions", type=int, default=20)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--motion", choices=tuple(MOTION_STYLES), default=DEFAULT_MOTION,
                        help=f"motion style of the sessions (default {DEFAULT_MOTION})")
    parser.add_argument("--keep", action="store_true",
                        help="keep the re-exported recordings in OUT/recordings")
    O.add_arguments(parser, "annotate_accuracy")
    args = parser.parse_args(argv)
    dest = O.outputs(args)
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out / "recordings" if args.keep else Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        res = run(args.sessions, args.first, out, args.motion)
    text = section(res, args.sessions, args.motion)
    print(text)
    dest.write_json("annotate_accuracy.json", {"motion": args.motion, **res})
    dest.write_section("annotate" if args.motion == DEFAULT_MOTION else f"annotate_{args.motion}",
                       text)
    print(dest.describe())
    return 0 if all(r["same"] for r in res["rows"]) else 1


if __name__ == "__main__":
    sys.exit(main())

"""Synthetic sessions, BVH files and annotations: python -m hrc_sim.mocap SUBCOMMAND.

  generate   write DIR/session_XXXX.bvh and .json (--sessions N --seed S --out DIR)
  default    print the cached default data set's folder (generating it the first time)
  info       frames, rate, joints, unit scale and, for a session, the phases of FILE.bvh
  prepare    retarget every session of a folder once, in parallel, into the retarget cache
  annotate   write a recording's session annotation (REC.bvh [--events EVENTS.csv] --out REC.json)
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from hrc_sim.human.mocap.bvh import read_bvh
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_sessions
from hrc_sim.human.mocap.styles import DEFAULT_MOTION, MOTION_STYLES
from hrc_sim.human.playback.player import check_reach
from hrc_sim.human.playback.prepare import prepare_sessions, session_files
from hrc_sim.util.atomic import check_writable
from hrc_sim.util.cli import HelpParser, run_cli

PREPARE_HELP = ("Retarget every session of a folder once, in parallel, into the retarget cache, "
                "so that physics mode, rendering and sweeps start warm.")

_KNOBS = [f for f in dataclasses.fields(GeneratorConfig) if f.type in ("float", "int", float, int)]


def _config(args: argparse.Namespace) -> GeneratorConfig:
    values = {f.name: getattr(args, f.name) for f in _KNOBS
              if getattr(args, f.name, None) is not None}
    if getattr(args, "motion", None) is not None:
        values["motion"] = args.motion
    return GeneratorConfig(**values)


def main(argv: list[str] | None = None,
         reach: Callable[..., None] | None = check_reach) -> int:
    """Run a subcommand; ``reach(bvh, annotation, layout)`` checks that the hands reach what each
    annotated phase needs before ``annotate`` writes it (None: no check)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list[:1] == ["prepare"]:
        return prepare_main(args_list[1:])
    parser = HelpParser(prog="python -m hrc_sim.mocap", description=__doc__,
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    gen = sub.add_parser("generate", help="write synthetic packaging sessions")
    gen.add_argument("--sessions", type=int, required=True)
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--out", type=Path, required=True, help="the folder to write")
    gen.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")
    gen.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    for f in _KNOBS:
        kind = float if f.type in ("float", float) else int
        gen.add_argument("--" + f.name.replace("_", "-"), dest=f.name, type=kind, default=None,
                         help=f"GeneratorConfig.{f.name} (default {f.default})")
    gen.add_argument("--motion", choices=tuple(MOTION_STYLES), default=None,
                     help=f"GeneratorConfig.motion: the motion style (default {DEFAULT_MOTION})")
    dflt = sub.add_parser("default", help="print (and build once) the cached default data set")
    dflt.add_argument("--sessions", type=int, default=200)
    dflt.add_argument("--seed", type=int, default=0)
    dflt.add_argument("--motion", choices=tuple(MOTION_STYLES), default=None,
                      help=f"the motion style (default {DEFAULT_MOTION})")
    dflt.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    info = sub.add_parser("info", help="describe a BVH file")
    info.add_argument("bvh", type=Path)
    sub.add_parser("prepare", add_help=False, help="fill the retarget cache of a data set "
                   "(python -m hrc_sim.mocap prepare --help)")
    ann = sub.add_parser("annotate", help="write a recording's session annotation")
    ann.add_argument("bvh", type=Path)
    ann.add_argument("--events", type=Path, default=None, help="CSV: kind,event_s[,box_type,"
                     "position] (default: the events detected from the motion)")
    ann.add_argument("--layout", type=Path, default=None,
                     help="JSON of hrc_sim.cell.layout.Layout fields (default: the default cell)")
    ann.add_argument("--offset", type=float, nargs=2, default=None, metavar=("X", "Y"),
                     help="the recording's room frame in the cell: shift (m), after --heading")
    ann.add_argument("--heading", type=float, default=None, help="turn about z (degrees)")
    ann.add_argument("--partner", default=None, help="partner id (default: the file's stem)")
    ann.add_argument("--out", type=Path, required=True, help="the annotation JSON to write")
    args = parser.parse_args(args_list)
    if args.cmd == "annotate" and (args.offset is None) != (args.heading is None):
        parser.error("--offset and --heading go together (or neither: estimated)")
    if args.cmd == "generate" and args.sessions < 1:
        parser.error("--sessions must be at least 1")
    # MocapError (a ValueError) names the file and line; OSError too: one line, exit 2
    return run_cli(lambda: _command(args, reach), code=2,
                   progress=not getattr(args, "no_progress", False))


def _command(args: argparse.Namespace, reach: Callable[..., None] | None) -> int:
    if args.cmd == "generate":
        check_writable(args.out, folder=True)
        t0 = time.perf_counter()
        paths = generate_sessions(args.sessions, args.seed, args.out, _config(args),
                                  args.workers)
        print(f"wrote {len(paths)} sessions to {args.out} in "
              f"{time.perf_counter() - t0:.1f} s")
    elif args.cmd == "annotate":
        _annotate(args, reach)
    elif args.cmd == "default":
        from hrc_sim.human.mocap.dataset import default_dataset
        print(default_dataset(args.sessions, args.seed, _config(args)))
    else:
        clip = read_bvh(args.bvh)
        print(f"{args.bvh}: {clip.n_frames} frames at {clip.fps:g} fps "
              f"({clip.duration_s:.2f} s), {clip.skeleton.n_joints} joints, "
              f"{clip.meta['unit_scale']:g} m per unit")
        js = args.bvh.with_suffix(".json")
        if js.is_file():
            from hrc_sim.human.mocap.dataset import load_session
            _, ann = load_session(args.bvh)
            print(f"partner {ann['partner']}, {len(ann['phases'])} phases:")
            for ph in ann["phases"]:
                t = ph["truth"]
                print(f"  {ph['kind']:6s} {ph['start_s']:7.2f} -> {ph['event_s']:7.2f} s  "
                      f"box {t['box_type']} at {t['position']}, next {t['next']}")
    return 0


def _annotate(args: argparse.Namespace, reach: Callable[..., None] | None) -> None:
    import json

    from hrc_sim.human.mocap.annotate import annotate, load_layout
    from hrc_sim.human.mocap.suit import Placement
    from hrc_sim.util.atomic import write_text_atomic

    check_writable(args.out)
    place = None if args.offset is None else Placement(tuple(args.offset), args.heading)
    layout = load_layout(args.layout)
    ann = annotate(args.bvh, args.events, layout, place, args.partner)
    if reach is not None:
        reach(args.bvh, ann, layout)
    write_text_atomic(args.out, json.dumps(ann, indent=1) + "\n")
    kinds = [p["kind"] for p in ann["phases"]]
    pl = ann["placement"]
    print(f"wrote {args.out}: {len(kinds)} phases ({', '.join(kinds)}); placement offset "
          f"{pl['offset']} m, heading {pl['heading_deg']} deg")


def prepare_main(argv: Sequence[str] | None = None) -> int:
    """CLI: ``python -m hrc_sim.mocap prepare [--data DIR] [--jobs N]``."""
    parser = HelpParser(prog="python -m hrc_sim.mocap prepare",
                        description=PREPARE_HELP)
    parser.add_argument("--data", type=Path, default=None,
                        help="folder of session_*.bvh (default: the default data set)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="worker processes (default: the CPUs)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error("--jobs must be at least 1")

    def command() -> int:
        print(prepare_sessions(session_files(args.data), args.jobs,
                               progress=not args.no_progress).summary())
        return 0

    # a bad BVH (MocapError), an unknown skeleton (RetargetError), a missing folder
    # (PlaybackError) are ValueErrors; OSError too: one line, exit 2
    return run_cli(command, code=2, progress=not args.no_progress)

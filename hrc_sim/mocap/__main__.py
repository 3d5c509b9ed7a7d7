"""Command line: ``python -m hrc_sim.mocap {generate,default,info} ...``.

- ``generate --sessions N --seed S --out DIR [--fps F] [--workers W] [--<config knob> V]``
  writes DIR/session_XXXX.bvh and .json (see :mod:`hrc_sim.mocap.generator`).
- ``default [--sessions N] [--seed S]`` prints the cached default data set's folder
  (generating it the first time).
- ``info FILE.bvh`` prints frames, rate, joints, unit scale and, for a session, its phases.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from hrc_sim.cli import run_cli
from hrc_sim.mocap.bvh import read_bvh
from hrc_sim.mocap.generator import GeneratorConfig, generate_sessions

_KNOBS = [f for f in dataclasses.fields(GeneratorConfig) if f.type in ("float", "int", float, int)]


def _config(args: argparse.Namespace) -> GeneratorConfig:
    values = {f.name: getattr(args, f.name) for f in _KNOBS if getattr(args, f.name) is not None}
    return GeneratorConfig(**values)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hrc_sim.mocap", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="cmd", required=True)
    gen = sub.add_parser("generate", help="write synthetic packaging sessions")
    gen.add_argument("--sessions", type=int, required=True)
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--out", type=Path, required=True)
    gen.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")
    for f in _KNOBS:
        kind = float if f.type in ("float", float) else int
        gen.add_argument("--" + f.name.replace("_", "-"), dest=f.name, type=kind, default=None,
                         help=f"GeneratorConfig.{f.name} (default {f.default})")
    dflt = sub.add_parser("default", help="print (and build once) the cached default data set")
    dflt.add_argument("--sessions", type=int, default=200)
    dflt.add_argument("--seed", type=int, default=0)
    info = sub.add_parser("info", help="describe a BVH file")
    info.add_argument("bvh", type=Path)
    args = parser.parse_args(argv)
    if args.cmd == "generate" and args.sessions < 1:
        parser.error("--sessions must be at least 1")
    # MocapError (a ValueError) names the file and line; OSError too: one line, exit 2
    return run_cli(lambda: _command(args), code=2)


def _command(args: argparse.Namespace) -> int:
    if args.cmd == "generate":
        t0 = time.perf_counter()
        paths = generate_sessions(args.sessions, args.seed, args.out, _config(args),
                                  args.workers)
        print(f"wrote {len(paths)} sessions to {args.out} in "
              f"{time.perf_counter() - t0:.1f} s")
    elif args.cmd == "default":
        from hrc_sim.mocap.dataset import default_dataset
        print(default_dataset(args.sessions, args.seed))
    else:
        clip = read_bvh(args.bvh)
        print(f"{args.bvh}: {clip.n_frames} frames at {clip.fps:g} fps "
              f"({clip.duration_s:.2f} s), {clip.skeleton.n_joints} joints, "
              f"{clip.meta['unit_scale']:g} m per unit")
        js = args.bvh.with_suffix(".json")
        if js.is_file():
            from hrc_sim.mocap.dataset import load_session
            _, ann = load_session(args.bvh)
            print(f"partner {ann['partner']}, {len(ann['phases'])} phases:")
            for ph in ann["phases"]:
                t = ph["truth"]
                print(f"  {ph['kind']:6s} {ph['start_s']:7.2f} -> {ph['event_s']:7.2f} s  "
                      f"box {t['box_type']} at {t['position']}, next {t['next']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``python -m hrc_sim.playback SESSION.bvh [--start S] [--seconds S] [--no-robot]``."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from hrc_sim.human.playback.player import ScenePlayer, annotated_events
from hrc_sim.util.cli import HelpParser, run_cli


def main(argv: list[str] | None = None) -> int:
    """Play a session in the packaging scene and print its events beside the annotated ones."""
    parser = HelpParser(prog="python -m hrc_sim.playback", description=main.__doc__)
    parser.add_argument("session", type=Path, help="session_XXXX.bvh (its .json beside it)")
    parser.add_argument("--start", type=float, default=0.0, help="clip time to start at (s)")
    parser.add_argument("--seconds", type=float, default=None, help="how long to play (s)")
    parser.add_argument("--no-robot", action="store_true", help="leave YuMi out of the scene")
    args = parser.parse_args(argv)
    # PlaybackError, MocapError, RetargetError (ValueErrors), OSError: one line, exit 2
    return run_cli(lambda: _play(args), code=2)


def _play(args: argparse.Namespace) -> int:
    t_build = time.perf_counter()
    stop = None if args.seconds is None else args.start + args.seconds
    player = ScenePlayer(args.session, args.start, stop, with_robot=not args.no_robot)
    t_play = time.perf_counter()
    player.run()
    wall = time.perf_counter() - t_play
    sim = player.time - args.start
    print(f"played {sim:.2f} s in {wall:.2f} s (real-time factor {sim / max(wall, 1e-9):.1f}; "
          f"setup {t_play - t_build:.1f} s)")
    ann = [e for e in annotated_events(player.annotation)
           if args.start <= e[1] <= player.time + 1e-9]
    for e in player.events:
        match = min(ann, key=lambda a: abs(a[1] - e.time_s) if a[0] == e.kind else np.inf,
                    default=None)
        note = ""
        if match is not None and match[0] == e.kind:
            note = f"  annotated {match[1]:.3f} s (diff {1000 * (e.time_s - match[1]):+.0f} ms)"
        extra = f" type {e.box_type} at {e.position}" if e.kind == "barcode_read" else ""
        print(f"{e.time_s:8.3f} s  {e.kind:<13} {e.body}{extra}{note}")
    return 0


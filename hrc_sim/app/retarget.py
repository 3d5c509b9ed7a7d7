"""``python -m hrc_sim.retarget``: retarget a BVH clip onto the humanoid and save the result."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from hrc_sim.human.mocap.rigs import RIGS
from hrc_sim.human.retarget import RetargetError, detect_mapping, keypoints_from_joints, retarget
from hrc_sim.util.atomic import check_writable
from hrc_sim.util.cli import HelpParser, run_cli


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: ``python -m hrc_sim.retarget CLIP.bvh --out OUT.npz``."""
    parser = HelpParser(prog="python -m hrc_sim.retarget", description=__doc__.split("\n\n")[0])
    rigs = ", ".join(rig.label for rig in RIGS)
    parser.add_argument("clip", type=Path, help=f"a BVH file of a known skeleton: {rigs} (a "
                        "namespace prefix such as mixamorig: is fine)")
    parser.add_argument("--out", type=Path, required=True,
                        help="the .npz to write (checked before the work)")
    parser.add_argument("--scale", type=float, default=None,
                        help="uniform body scale instead of fitting every segment")
    parser.add_argument("--unit-scale", type=float, default=None,
                        help="metres per BVH unit (default: detected by the BVH reader)")
    parser.add_argument("--start", type=int, default=0, help="first frame to retarget")
    parser.add_argument("--stop", type=int, default=None, help="frame to stop before")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = parser.parse_args(argv)

    # RetargetError and the BVH reader's errors are ValueErrors: one line, exit 2
    return run_cli(lambda: _retarget_file(args), code=2)


def _retarget_file(args: argparse.Namespace) -> int:
    from hrc_sim.human.mocap import read_bvh  # the project's BVH reader (hrc_sim.human.mocap)

    if not args.clip.is_file():
        raise RetargetError(f"{args.clip}: no such file")
    if not args.out.parent.is_dir():
        raise RetargetError(f"{args.out}: folder {args.out.parent} does not exist")
    check_writable(args.out)
    clip = read_bvh(args.clip, scale=args.unit_scale)
    joint_names = list(clip.skeleton.names)
    kp, names = keypoints_from_joints(np.asarray(clip.positions()), joint_names,
                                      detect_mapping(joint_names))
    kp = kp[args.start:args.stop]
    if len(kp) == 0:
        raise RetargetError(f"{args.clip}: --start {args.start} --stop {args.stop} selects no "
                            f"frame of its {clip.n_frames}")
    result = retarget(kp, names, clip.fps, scale=args.scale, progress=not args.no_progress)
    result.save(args.out)
    print(result.summary())
    return 0

"""``python -m hrc_sim.scene``: build the packaging cell and render or save it."""

from __future__ import annotations

import argparse
from pathlib import Path

import mujoco

from hrc_sim.cell.scene import CAMERAS, home_qpos, load_model, render, save_png
from hrc_sim.util.atomic import check_writable
from hrc_sim.util.cli import USER_ERRORS, HelpParser, run_cli
from hrc_sim.util.gl import GLUnavailable, check_rendering


def main(argv: list[str] | None = None) -> int:
    """Render the packaging cell to a PNG."""
    parser = HelpParser(prog="python -m hrc_sim.scene", description=main.__doc__)
    parser.add_argument("--render", type=Path, required=True, metavar="OUT.png")
    parser.add_argument("--camera", choices=CAMERAS, default="overview")
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=720)
    args = parser.parse_args(argv)
    if not (16 <= args.width <= 1920 and 16 <= args.height <= 1080):
        parser.error("--width must be 16..1920 and --height 16..1080")
    return run_cli(lambda: _render_cli(args), errors=(*USER_ERRORS, GLUnavailable))


def _render_cli(args: argparse.Namespace) -> int:
    if args.render.suffix.lower() != ".png":
        raise ValueError(f"{args.render}: --render writes a PNG; give the file a .png name")
    check_writable(args.render)
    check_rendering()
    model = load_model()
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model)
    mujoco.mj_forward(model, data)
    image = render(model, data, args.camera, args.width, args.height)
    save_png(args.render, image)
    print(f"wrote {args.render} ({args.width}x{args.height}, camera {args.camera})")
    return 0

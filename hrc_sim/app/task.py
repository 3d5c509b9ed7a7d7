"""``python -m hrc_sim.task --show``: print the behavior trees of the task."""

from __future__ import annotations

from hrc_sim.util.cli import HelpParser
from hrc_sim.work.behavior import describe_trees
from hrc_sim.work.task import ACTION_NAMES


def main(argv: list[str] | None = None) -> int:
    """``python -m hrc_sim.task --show``: print the behaviour trees and the action set."""
    parser = HelpParser(prog="python -m hrc_sim.task", description=main.__doc__)
    parser.add_argument("--show", action="store_true", help="print both behaviour trees")
    args = parser.parse_args(argv)
    if not args.show:
        parser.print_help()
        return 0
    print(describe_trees())
    print("actions:", ", ".join(f"{i}={n}" for i, n in enumerate(ACTION_NAMES)))
    return 0

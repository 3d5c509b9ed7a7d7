"""Where a benchmark script writes: ``--out`` and ``--publish``, the same for every script.

A run writes its files (JSON, figures) and its page ``<name>.md`` into ``--out`` (by default
``runs/benchmarks/<name>/``, untracked), so a trial run never rewrites a tracked file.
``--publish`` writes the files into ``benchmarks/results/`` and the generated block of the
script's page ``docs/results/<name>.md`` instead: only the text between ``<!-- BEGIN block -->``
and ``<!-- END block -->`` is replaced, the prose around it is kept.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrc_sim.util.atomic import atomic_path, write_json_atomic, write_text_atomic
from hrc_sim.util.cli import plain

CHECKOUT = Path(__file__).resolve().parents[2]
"""The repository this package was installed from (editable): its benchmarks/ by default."""


def benchmarks_dir() -> Path:
    """The ``benchmarks/`` folder of the running script (``python benchmarks/<group>/<script>.py``,
    so that a copy of the folder publishes into itself), else the checkout's."""
    script = Path(sys.argv[0]).resolve()
    if script.suffix == ".py" and script.parent.parent.name == "benchmarks":
        return script.parent.parent
    return CHECKOUT / "benchmarks"


HERE = benchmarks_dir()
RESULTS_DIR = HERE / "results"
"""The published results (tracked)."""
PAGES_DIR = HERE.parent / "docs" / "results"
"""The published pages, one per script (tracked)."""
RUNS = Path("runs") / "benchmarks"
"""Default parent of ``--out`` (relative to the working directory; ``runs/`` is ignored)."""
PUBLISH_HELP = ("write the results to the project's published ones instead of --out: "
                "benchmarks/results/ and the generated block of this script's page "
                "docs/results/{name}.md; without it nothing tracked is written")
PAGE_KEY = "_results_page"
"""Where :func:`add_arguments` leaves the script's page name in the parsed flags."""


def _folder(text: str) -> Path:
    """An ``--out`` value: a folder (a file name there is an old habit, refused)."""
    if Path(text).suffix in (".json", ".png", ".md"):
        raise argparse.ArgumentTypeError(f"{text}: expected a folder (the script names its "
                                         "files)")
    return Path(text)


def add_arguments(parser: argparse.ArgumentParser, name: str, default: Path | None = None,
                  what: str = "this run's files (JSON, figures, its page <name>.md)") -> None:
    """Add ``--out`` (default ``runs/benchmarks/<name>``, or ``default``) and ``--publish``
    (``name``: the script's page, ``docs/results/<name>.md``); a
    parser left with argparse's default ``prog`` (the script's bare file name) gets the
    command as typed, ``python benchmarks/<group>/<script>.py``, for its usage line, and every
    script's help is plain text (its docstring without reST markup,
    :func:`hrc_sim.util.cli.plain`)."""
    if parser.prog == os.path.basename(sys.argv[0]) and sys.argv[0].endswith(".py"):
        parser.prog = f"python {sys.argv[0]}"
    formatted = parser.format_help
    parser.format_help = lambda: plain(formatted()) or ""  # type: ignore[method-assign]
    group = parser.add_argument_group("where the results go")
    group.add_argument("--out", type=_folder, metavar="DIR",
                       default=RUNS / name if default is None else default,
                       help=f"folder of {what} (default: %(default)s)")
    group.add_argument("--publish", action="store_true", help=PUBLISH_HELP.format(name=name))
    parser.set_defaults(**{PAGE_KEY: name})


@dataclass(frozen=True)
class Outputs:
    """Where one run writes: ``folder`` for its files, ``pages/<page>.md`` for its page."""

    folder: Path
    pages: Path
    page: str
    publish: bool = False

    @property
    def page_path(self) -> Path:
        """The script's page, ``pages/<page>.md``."""
        return self.pages / f"{self.page}.md"

    def path(self, filename: str) -> Path:
        """``folder/filename`` (the folder made on the way)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        return self.folder / filename

    def write_json(self, filename: str, doc: Any) -> Path:
        """Write ``doc`` as ``folder/filename`` atomically."""
        path = self.path(filename)
        write_json_atomic(path, doc)
        return path

    def save_fig(self, fig: Any, filename: str, dpi: int = 110) -> Path:
        """Save a matplotlib figure as ``folder/filename`` atomically (the figure stays open)."""
        path = self.path(filename)
        with atomic_path(path, suffix=path.suffix) as tmp:
            fig.savefig(tmp, dpi=dpi)
        return path

    def write_section(self, name: str, markdown: str) -> Path:
        """Replace block ``name`` of the page (between ``<!-- BEGIN name -->`` and ``<!-- END
        name -->``), or append it; the rest of the page stays as it is. A missing page is
        made with a one-line title."""
        path = self.page_path
        text = path.read_text() if path.is_file() else f"# {self.page}\n"
        write_text_atomic(path, replace_block(text, name, markdown))
        return path

    def link(self, filename: str) -> str:
        """``folder/filename`` relative to the page's folder (a block's figure link)."""
        return Path(os.path.relpath(self.folder / filename, self.pages)).as_posix()

    def describe(self) -> str:
        """Where the files went, for the script's last line."""
        return (f"published to {self.folder} and {self.page_path}" if self.publish
                else f"written to {self.folder} (nothing published: no --publish)")


def replace_block(text: str, name: str, markdown: str) -> str:
    """``text`` with block ``name`` set to ``markdown`` (appended when it has none)."""
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    block = f"{begin}\n{markdown.strip()}\n{end}\n"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end) + r"\n?", re.S)
    if pattern.search(text):
        return pattern.sub(lambda _: block, text, count=1)
    return text.rstrip("\n") + "\n\n" + block


def outputs(args: argparse.Namespace, published: Path = RESULTS_DIR) -> Outputs:
    """The :class:`Outputs` of parsed flags: ``--out`` and ``--out/<name>.md`` unless
    ``--publish`` (then ``published`` and ``docs/results/<name>.md``)."""
    page = getattr(args, PAGE_KEY)
    if args.publish:
        return Outputs(published, PAGES_DIR, page, publish=True)
    return Outputs(args.out, args.out, page)

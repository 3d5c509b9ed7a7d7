"""What every ``python -m hrc_sim.<command>`` does with a user's mistake: one line, no traceback.

Our own exceptions are ``ValueError`` subclasses whose message already names the file (and line)
and the problem; an ``OSError`` carries the file name and the system's reason. :func:`run_cli`
prints either as ``error: <one line>`` on stderr and returns the command's exit code, so that
each ``main()`` states its work once instead of repeating the same ``try``/``except``. Anything
else (a bug) still raises with its traceback: hiding those would hide the bugs.

:func:`parse_tyro` is ``tyro.cli`` with tyro's boxed usage-error panel condensed to the same
one ``error:`` line (exit status 2, like argparse).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
from collections.abc import Callable, Sequence
from typing import TypeVar

T = TypeVar("T")

USER_ERRORS: tuple[type[BaseException], ...] = (ValueError, OSError)
"""Exception types that mean bad input or a bad environment, not a bug."""


def one_line(exc: BaseException) -> str:
    """The exception as one line: ``file: reason`` for an OSError, the message otherwise."""
    if isinstance(exc, OSError) and exc.strerror:
        where = exc.filename if exc.filename is not None else ""
        text = f"{where}: {exc.strerror}" if where != "" else exc.strerror
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def report(exc: BaseException) -> None:
    """Print ``error: <one line>`` on stderr."""
    print(f"error: {one_line(exc)}", file=sys.stderr, flush=True)


def run_cli(body: Callable[[], int], code: int = 1,
            errors: tuple[type[BaseException], ...] = USER_ERRORS) -> int:
    """Run a command's ``body``; a user error becomes one ``error:`` line and exit ``code``.

    ``KeyboardInterrupt`` (Ctrl-C) prints ``interrupted`` and returns 130, the shell's code.
    """
    try:
        return body()
    except errors as exc:
        report(exc)
        return code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr, flush=True)
        return 130


_BOX = re.compile(r"[\u2500-\u257f]")
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def condense_tyro_error(text: str) -> str:
    """tyro's error panel -> its message on one line (the lines before the panel's first rule)."""
    lines = [_ANSI.sub("", line) for line in text.splitlines()]
    body: list[str] = []
    for line in lines[1:] if lines and _BOX.search(lines[0]) else lines:
        core = line.strip().strip("\u2502").strip()
        if not core:
            continue
        if not _BOX.sub("", core).strip():  # a rule or the bottom of the box
            break
        body.append(core)
    return " ".join(" ".join(body).split()) or "bad command line (see --help)"


def parse_tyro(cls: Callable[..., T], argv: Sequence[str] | None, description: str | None,
               default: T | None = None) -> T:
    """``tyro.cli(cls, args=argv, description=description, default=default)`` with usage
    errors on one line (``default``: an instance whose values the flags not given keep).

    Help (``--help``) prints as tyro renders it. A usage error prints ``error: <message>`` on
    stderr and raises ``SystemExit(2)``.
    """
    import tyro

    args = list(sys.argv[1:] if argv is None else argv)
    buf = io.StringIO()
    old_columns = os.environ.get("COLUMNS")
    if not {"-h", "--help"} & set(args):
        os.environ["COLUMNS"] = "400"  # tyro wraps its panel to the terminal: keep lines whole
    try:
        with contextlib.redirect_stderr(buf):
            return tyro.cli(cls, args=args, description=description, default=default)
    except SystemExit as exc:
        if exc.code not in (0, None):
            print(f"error: {condense_tyro_error(buf.getvalue())}", file=sys.stderr, flush=True)
            buf = io.StringIO()
            raise SystemExit(2) from None
        raise
    finally:
        if old_columns is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old_columns
        sys.stderr.write(buf.getvalue())  # tyro's warnings, if any, as tyro wrote them

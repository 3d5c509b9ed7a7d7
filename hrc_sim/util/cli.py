"""What every ``python -m hrc_sim.<command>`` does with a user's mistake: one line, no traceback.

:func:`run_cli` prints our ``ValueError`` subclasses and ``OSError`` as ``error: <one line>``
and returns the exit code (a bug still raises); :func:`parse_tyro` condenses tyro's usage
errors to the same line; :class:`HelpParser` prints plain-text help; :func:`progress_bar` is the
one progress bar of long work (docs/design.md §13).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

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
            errors: tuple[type[BaseException], ...] = USER_ERRORS, progress: bool = True) -> int:
    """Run a command's ``body``; a user error becomes one ``error:`` line and exit ``code``.

    ``KeyboardInterrupt`` (Ctrl-C) prints ``interrupted`` and returns 130, the shell's code.
    ``progress=False`` (the command's ``--no-progress``) hides the progress bars of the work.
    """
    try:
        with progress_shown(progress):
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
               default: T | None = None, prog: str | None = None) -> T:
    """``tyro.cli(cls, args=argv, prog=prog, description=plain(description), default=default)``
    with usage errors on one line (``default``: an instance whose values the flags not given
    keep; ``prog``: the command as the user types it, for the usage line).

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
            return tyro.cli(cls, args=args, prog=prog, description=plain(description),
                            default=default)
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


_ROLE = re.compile(r":(?:[a-z]+:)?[a-z]+:`(~?)([^`<]*?)(?:\s*<[^>]*>)?`")
_LITERAL = re.compile(r"``(.+?)``", re.S)


def plain(text: str | None) -> str | None:
    """``text`` without reStructuredText markup, for help: ``:mod:`a.b``` -> ``a.b``,
    ``:func:`~a.b.c``` -> ``c``, double backquotes dropped, a literal block's ``::`` -> ``:``."""
    if text is None:
        return None
    text = _ROLE.sub(lambda m: m[2].rsplit(".", 1)[-1] if m[1] else m[2], text)
    text = _LITERAL.sub(lambda m: m[1], text)
    return re.sub(r"(\S)::$", r"\1:", text, flags=re.M)


def field_help(cls: type) -> dict[str, str]:
    """The attribute docstrings of a dataclass (the string under each field), as one-line plain
    argparse help (``%`` escaped; a field name with an underscore written as its flag), by
    field name: a command's flags documented where the fields are."""
    import ast
    import inspect
    import textwrap

    body = ast.parse(textwrap.dedent(inspect.getsource(cls))).body[0].body  # type: ignore
    docs = {}
    for field, doc in zip(body, body[1:], strict=False):
        if (isinstance(field, ast.AnnAssign) and isinstance(field.target, ast.Name)
                and isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant)
                and isinstance(doc.value.value, str)):
            docs[field.target.id] = " ".join((plain(doc.value.value) or "").split())
    named = [n for n in docs if "_" in n]  # another field named in a docstring: its flag
    if named:
        flag = re.compile(r"\b(" + "|".join(named) + r")\b")
        docs = {n: flag.sub(lambda m: "--" + m[1].replace("_", "-"), t) for n, t in docs.items()}
    return {n: t.replace("%", "%%") for n, t in docs.items()}


class HelpParser(argparse.ArgumentParser):
    """An ``argparse.ArgumentParser`` whose help is plain text (:func:`plain`), so that a
    command's docstring can serve as its description."""

    def format_help(self) -> str:
        return plain(super().format_help()) or ""


_progress = {"on": True}


@contextlib.contextmanager
def progress_shown(enabled: bool) -> Iterator[None]:
    """Within the block, bars show only if ``enabled`` (and not turned off already): a
    function's own ``progress=False`` reaches the bars of the work it calls."""
    before = _progress["on"]
    _progress["on"] = before and bool(enabled)
    try:
        yield
    finally:
        _progress["on"] = before


def advance(bar: Any) -> Callable[[int, int, dict[str, float]], None]:
    """A progress function as the ``agents`` package calls it, ``(step, total, metrics)``,
    that moves ``bar`` to ``step`` and shows the metrics beside it."""
    done = [0]

    def report(step: int, total: int, metrics: dict[str, float]) -> None:
        bar.update(step - done[0])
        done[0] = step
        bar.set_postfix({k: f"{v:.3g}" for k, v in metrics.items()})

    return report


def progress_bar(total: int | None, desc: str, unit: str = "it", enabled: bool = True,
                 delay: float = 1.0) -> Any:
    """The tqdm bar of long work: on stderr, with the rate and the time left, gone when done.

    Drawn once the work has lasted ``delay`` seconds (quick work stays quiet); hidden when
    ``enabled`` is False or inside :func:`progress_shown` ``(False)``.
    """
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr,
                delay=delay, dynamic_ncols=True, disable=not (enabled and _progress["on"]))

"""Short prose in the code: module docstrings of at most 10 lines, and no history in any
docstring or comment of hrc_sim/, envs/ and agents/ (the reasoning lives in docs/design.md and
docs/facts.md, the history in git)."""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hrc_sim", "envs", "agents")
MAX_MODULE_DOC_LINES = 10

LONG_MODULE_DOCS: dict[str, str] = {}
"""Modules whose long docstring is shortened by work in progress there, with the reason; an
entry whose module is already short fails the test, so the list only shrinks."""

HISTORY = re.compile(r"\bsession #?\d|\bissue #?\d|/" + "tmp/", re.IGNORECASE)
"""What no docstring or comment says: a work session's or an issue's number, a /tmp path."""


def _modules() -> list[tuple[str, Path]]:
    seen: set[Path] = set()
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            real = path.resolve()
            if real in seen or "__pycache__" in path.parts:
                continue
            seen.add(real)
            found.append((real.relative_to(ROOT).as_posix(), real))
    return found


def _module_doc_lines(tree: ast.Module) -> int:
    first = tree.body[0] if tree.body else None
    if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
            and isinstance(first.value.value, str)):
        return first.end_lineno - first.lineno + 1
    return 0


def _prose(source: str, tree: ast.Module) -> list[tuple[int, str]]:
    """Every docstring (module, class, function, attribute) and comment, with its line."""
    texts = []
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        for stmt in body if isinstance(body, list) else []:
            if (isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant)
                    and isinstance(stmt.value.value, str)):
                texts.append((stmt.lineno, stmt.value.value))
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            texts.append((tok.start[0], tok.string))
    return texts


def test_the_modules_are_found():
    names = {name for name, _ in _modules()}
    assert {"hrc_sim/work/task.py", "envs/packaging.py", "agents/stgcn.py"} <= names
    assert not any(name.startswith(("hrc_sim/envs/", "hrc_sim/agents/")) for name in names)


def test_module_docstrings_are_short():
    long = {}
    for name, path in _modules():
        lines = _module_doc_lines(ast.parse(path.read_text(encoding="utf-8")))
        if lines > MAX_MODULE_DOC_LINES and name not in LONG_MODULE_DOCS:
            long[name] = lines
    assert not long, (f"module docstrings over {MAX_MODULE_DOC_LINES} lines (move the reasoning "
                      f"to docs/design.md or docs/facts.md): {long}")


def test_the_allowlist_only_holds_long_docstrings():
    modules = dict(_modules())
    stale = [name for name in LONG_MODULE_DOCS if name not in modules
             or _module_doc_lines(ast.parse(modules[name].read_text(encoding="utf-8")))
             <= MAX_MODULE_DOC_LINES]
    assert not stale, f"drop these from LONG_MODULE_DOCS, their docstrings are short: {stale}"


def test_no_history_in_docstrings_or_comments():
    hits = []
    for name, path in _modules():
        source = path.read_text(encoding="utf-8")
        for line, text in _prose(source, ast.parse(source)):
            match = HISTORY.search(text)
            if match:
                hits.append(f"{name}:{line}: {match.group(0)!r}")
    assert not hits, "history or /tmp paths in the code's prose:\n" + "\n".join(hits)


def test_the_history_pattern_catches_what_it_should():
    assert HISTORY.search("as since session 6 showed")
    assert HISTORY.search("(issue 16 §2)") and HISTORY.search("see Issue #31")
    assert HISTORY.search("a script under /" + "tmp/x/run.py")
    assert not HISTORY.search("a session's phases") and not HISTORY.search("the issue is")

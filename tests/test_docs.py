"""The documentation stays short, self-contained and in the present tense.

The README fits in 160 lines; no tracked file names a path under the system's temporary folder;
every results page names a benchmark command whose script exists; every relative link of the
README and of docs/ points at a file that exists; the README and the results pages state the
project's state, not the history of the work (no session, issue or helper numbers).
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "docs" / "results"
TMP = "/" + "tmp/"  # spelled apart, so this file does not mention it
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
COMMAND = re.compile(r"python (benchmarks/[\w/]+\.py)")
HISTORY = re.compile(r"(?<![-\w])session \d+|\bissue \d+|\bhelpers?\b", re.I)


def _docs() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _pages() -> list[Path]:
    return [p for p in sorted(RESULTS.glob("*.md")) if p.name != "README.md"]


def _tracked() -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [name for name in out.split("\0") if name]


def test_readme_fits_in_160_lines():
    lines = (ROOT / "README.md").read_text().count("\n")
    assert lines <= 160, f"README.md: {lines} lines (at most 160)"


def test_no_tracked_file_names_a_temporary_path():
    hits = []
    for name in _tracked():
        path = ROOT / name
        if not path.is_file() or path.is_symlink():
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, OSError):
            continue  # binary
        hits += [f"{name}:{i}" for i, line in enumerate(text.splitlines(), 1) if TMP in line]
    assert not hits, f"{TMP} named in: {', '.join(hits)}"


def test_results_pages_exist_and_are_indexed():
    pages = _pages()
    assert len(pages) >= 20
    index = (RESULTS / "README.md").read_text()
    missing = [p.name for p in pages if f"({p.name})" not in index]
    assert not missing, f"docs/results/README.md does not list {missing}"


@pytest.mark.parametrize("page", _pages(), ids=lambda p: p.stem)
def test_results_page_names_a_command_whose_script_exists(page):
    text = page.read_text()
    scripts = COMMAND.findall(text)
    assert scripts, f"{page.name}: names no `python benchmarks/...py` command"
    missing = sorted({s for s in scripts if not (ROOT / s).is_file()})
    assert not missing, f"{page.name}: no such script {missing}"
    assert f"/{page.stem}.py" in text, f"{page.name}: does not name its script {page.stem}.py"


@pytest.mark.parametrize("doc", _docs(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_at_files(doc):
    broken = []
    for target in LINK.findall(doc.read_text()):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue  # a web address or an anchor of this page
        if not (doc.parent / target.split("#")[0]).exists():
            broken.append(target)
    assert not broken, f"{doc.relative_to(ROOT)}: broken links {broken}"


@pytest.mark.parametrize("doc", [ROOT / "README.md", *sorted(RESULTS.glob("*.md"))],
                         ids=lambda p: p.name)
def test_no_history_wording(doc):
    text = " ".join(doc.read_text().split())  # wrapped lines joined
    hits = [text[max(m.start() - 30, 0):m.end() + 30] for m in HISTORY.finditer(text)]
    assert not hits, f"{doc.relative_to(ROOT)}: history wording {hits}"


def test_published_blocks_are_marked_in_pairs():
    for page in _pages():
        text = page.read_text()
        begins = re.findall(r"<!-- BEGIN (\S+) -->", text)
        ends = re.findall(r"<!-- END (\S+) -->", text)
        assert begins == ends, f"{page.name}: BEGIN {begins} against END {ends}"

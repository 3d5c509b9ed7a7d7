"""hrc_sim.app.bench_outputs: where a benchmark script writes, and how it publishes its page."""

from __future__ import annotations

import argparse
import re
import sys

import pytest

from hrc_sim.app import bench_outputs as O


def _parser(name: str = "demo") -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser()
    O.add_arguments(ap, name)
    return ap


def _blocks(text: str) -> dict[str, str]:
    return dict(re.findall(r"<!-- BEGIN (\S+) -->\n(.*?)<!-- END \1 -->", text, re.S))


def test_out_writes_the_page_beside_the_files(tmp_path):
    """``--out DIR``: the files and the page ``DIR/<name>.md``, made with a title line."""
    dest = O.outputs(_parser().parse_args(["--out", str(tmp_path)]))
    assert not dest.publish and dest.page_path == tmp_path / "demo.md"
    assert dest.link("demo.png") == "demo.png"
    dest.write_json("demo.json", {"a": 1})
    dest.write_section("demo", "first\n")
    assert (tmp_path / "demo.json").read_text().strip().startswith("{")
    assert (tmp_path / "demo.md").read_text() == ("# demo\n\n<!-- BEGIN demo -->\nfirst\n"
                                                  "<!-- END demo -->\n")
    assert "nothing published" in dest.describe()


def test_a_block_is_replaced_in_place_and_the_prose_stays(tmp_path):
    dest = O.outputs(_parser().parse_args(["--out", str(tmp_path)]))
    page = ("# Demo\n\nProse before.\n\n<!-- BEGIN demo -->\nold\n<!-- END demo -->\n\n"
            "## Reading\n\nProse after.\n")
    (tmp_path / "demo.md").write_text(page)
    dest.write_section("demo", "new")
    dest.write_section("demo_more", "second block")
    dest.write_section("demo", "newer")  # twice: still one block
    text = (tmp_path / "demo.md").read_text()
    assert text.startswith(page.replace("old", "newer"))
    assert _blocks(text) == {"demo": "newer\n", "demo_more": "second block\n"}
    assert text.count("<!-- BEGIN demo -->") == 1


def test_publish_writes_the_checkouts_results_and_page():
    """Outside a benchmark script (here: pytest), --publish means this checkout's folders."""
    dest = O.outputs(_parser().parse_args(["--publish"]))
    root = O.CHECKOUT
    assert dest.publish and dest.folder == root / "benchmarks" / "results"
    assert dest.page_path == root / "docs" / "results" / "demo.md"
    assert dest.link("demo.png") == "../../benchmarks/results/demo.png"


def test_a_script_publishes_beside_its_own_benchmarks_folder(tmp_path, monkeypatch):
    """A copy of benchmarks/ publishes into the copy (its results/ and ../docs/results/)."""
    script = tmp_path / "benchmarks" / "paper" / "learning.py"
    script.parent.mkdir(parents=True)
    script.write_text("")
    monkeypatch.setattr(sys, "argv", [str(script)])
    assert O.benchmarks_dir() == tmp_path / "benchmarks"
    monkeypatch.setattr(sys, "argv", [str(tmp_path / "elsewhere.py")])
    assert O.benchmarks_dir() == O.CHECKOUT / "benchmarks"


def test_the_flags_name_the_page_and_refuse_a_file_for_a_folder(capsys):
    ap = _parser("learning")
    assert "docs/results/learning.md" in " ".join(ap.format_help().split())
    args = ap.parse_args([])
    assert str(args.out) == "runs/benchmarks/learning" and not args.publish
    with pytest.raises(SystemExit):
        ap.parse_args(["--out", "x.md"])
    assert "expected a folder" in capsys.readouterr().err

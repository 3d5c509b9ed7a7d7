"""Evaluation results side by side: python -m hrc_sim.compare A.json B.json ...

Reads the JSONs of python -m hrc_sim.evaluate and prints a markdown table (time saved per phase
and per phase kind with the 95% intervals, the episodes, the contacts in physics mode); writes a
figure of the same (--figure) and, with --markdown, the table. Results whose protocols differ in
data, split, reward or mode are refused unless --allow-mismatch (then the table marks them);
differences in the episode sample, the safety layer or the versions are marked, never refused.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hrc_sim.app.protocol import COMPARED, NOTED, differences, field
from hrc_sim.util.atomic import atomic_path, check_writable, write_text_atomic
from hrc_sim.util.cli import HelpParser, run_cli
from hrc_sim.work.task import PHASES

CONTACTS = "contacts: robot moving + into a still robot (episodes with one)"
"""The physics column: the safety summary's ``contacts`` (while the robot moves) and
``person_into_still_robot``, and the episodes with any contact of all episodes."""


@dataclass(frozen=True)
class Result:
    """One evaluation JSON, its label in the table and the figure."""

    path: Path
    label: str
    doc: dict[str, Any]

    @property
    def protocol(self) -> dict[str, Any] | None:
        return self.doc.get("protocol")

    def contacts(self) -> dict[str, Any] | None:
        """The policy's safety summary in physics mode (None in fast mode)."""
        return field(self.doc, "safety.summary.policy")


def load_result(path: Path, label: str | None = None) -> Result:
    """An evaluation JSON; anything else is refused in one line naming the file."""
    try:
        doc = json.loads(Path(path).read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(doc, dict) or not {"mean_reward_s", "ci95_s", "by_phase"} <= set(doc):
        raise ValueError(f"{path}: not an evaluation result of python -m hrc_sim.evaluate "
                         "(no mean_reward_s, ci95_s, by_phase)")
    return Result(Path(path), label or Path(path).stem, doc)


def _value(result: Result, name: str) -> str:
    value = field(result.protocol, name)
    return "absent" if value is None else str(value)


def mismatches(results: Sequence[Result]) -> dict[Path, list[str]]:
    """Per result, the protocol fields (compared and noted) that differ from the first's."""
    first = results[0]
    return {r.path: [f for f in (*COMPARED, *NOTED)
                     if differences([first.protocol, r.protocol], [f])]
            for r in results}


def check_protocols(results: Sequence[Result]) -> None:
    """Refuse results whose protocols differ in a :data:`COMPARED` field (one line naming the
    field and the two values)."""
    for r in results:
        if r.protocol is None:
            raise ValueError(f"{r.path}: no protocol block (evaluated before results said what "
                             "they were measured on: evaluate it again), or --allow-mismatch")
    for name in COMPARED:
        for r in results[1:]:
            if differences([results[0].protocol, r.protocol], [name]):
                raise ValueError(
                    f"protocols differ in {name}: {results[0].path} has "
                    f"{_value(results[0], name)}, {r.path} has {_value(r, name)} (compare "
                    "results of one protocol, or mark the difference with --allow-mismatch)")


def _cell(stats: dict[str, Any] | None) -> str:
    if not stats:
        return "-"
    return f"{stats['mean_reward_s']:+.2f} ± {stats['ci95_s']:.2f}"


def _contacts(result: Result) -> str:
    s = result.contacts()
    if not s:
        return "-"
    return (f"{s.get('contacts', 0)} + {s.get('person_into_still_robot', 0)} "
            f"({s.get('episodes_with_contact', 0)}/{s.get('episodes', 0)})")


def table(results: Sequence[Result], marks: dict[Path, list[str]] | None = None) -> str:
    """The markdown table: one row per result, time saved [s] with 95% intervals."""
    marks = marks or {}
    physics = any(r.contacts() for r in results)
    head = ["result", "policy", "split", "mode", "all phases [s]", *PHASES, "episodes"]
    head += [CONTACTS] * physics + ["protocol"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in results:
        d = r.doc
        differ = marks.get(r.path, [])
        proto = ("no protocol" if r.protocol is None else
                 "; ".join(f"**≠ {f}**" if f in COMPARED else f"≠ {f}" for f in differ)
                 or "same")
        row = [r.label, f"`{d.get('policy', '?')}`", str(d.get("split", "?")),
               str(d.get("mode", "?")), _cell(d),
               *(_cell(d["by_phase"].get(k)) for k in PHASES), str(d.get("episodes", "?"))]
        row += [_contacts(r)] * physics + [proto]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def protocol_note(result: Result) -> str:
    """The protocol of ``result`` in one markdown line (under the table)."""
    p = result.protocol
    if p is None:
        return f"`{result.path}`: no protocol block."
    versions = p.get("versions", {})
    pinned = ", ".join(f"{k} {v.get('installed')}" + ("" if v.get("matches_lock") else
                                                         f" (lock: {v.get('locked')})")
                       for k, v in versions.items() if isinstance(v, dict))
    lock = "matches the lock" if versions.get("all_match_lock") else "differs from the lock"
    return (f"Protocol of `{result.label}`: hrc_sim {p.get('hrc_sim')}, data fingerprint "
            f"`{field(p, 'data.fingerprint')}`, split {p.get('split')}, "
            f"{field(p, 'episodes.count')} of {field(p, 'episodes.available')} episodes, reward "
            f"{p.get('reward')}, mode {p.get('mode')}, safety {p.get('safety')}; {pinned} "
            f"({lock}).")


def figure(results: Sequence[Result], path: Path) -> None:
    """Time saved per phase kind with 95% intervals; contacts beside it where present."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    physics = [r for r in results if r.contacts()]
    groups = ["all", *PHASES]
    fig, axes = plt.subplots(1, 2 if physics else 1, figsize=(10 if physics else 7, 3.8),
                             gridspec_kw={"width_ratios": [3, 1]} if physics else None,
                             squeeze=False)
    ax = axes[0, 0]
    width = 0.8 / len(results)
    for k, r in enumerate(results):
        stats = [r.doc, *(r.doc["by_phase"].get(p) for p in PHASES)]
        mean = [s["mean_reward_s"] if s else np.nan for s in stats]
        ci = [s["ci95_s"] if s else 0.0 for s in stats]
        ax.bar(np.arange(len(groups)) + (k - (len(results) - 1) / 2) * width, mean, width,
               yerr=ci, capsize=3, label=r.label)
    ax.axhline(0, c="grey", lw=0.8)
    ax.set_xticks(np.arange(len(groups)), groups)
    ax.set_ylabel("time saved per phase [s] (95% CI)")
    ax.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.08))
    if physics:
        cx = axes[0, 1]
        moving = np.array([r.contacts().get("contacts", 0) for r in physics])
        still = np.array([r.contacts().get("person_into_still_robot", 0) for r in physics])
        x = np.arange(len(physics))
        cx.bar(x, moving, color="tab:red", label="robot moving")
        cx.bar(x, still, bottom=moving, color="tab:orange", alpha=0.5,
               label="person into a still robot")
        cx.set_xticks(x, [r.label for r in physics], rotation=60, ha="right", fontsize=7)
        cx.set_ylabel("contacts")
        cx.legend(fontsize=7)
        cx.yaxis.get_major_locator().set_params(integer=True)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def compare(paths: Sequence[Path], allow_mismatch: bool = False,
            labels: Sequence[str] | None = None) -> tuple[list[Result], str]:
    """The results of ``paths`` (refused on differing protocols unless ``allow_mismatch``) and
    their markdown: the table and the first result's protocol."""
    if labels is not None and len(labels) != len(paths):
        raise ValueError(f"{len(labels)} labels for {len(paths)} results")
    results = [load_result(p, None if labels is None else labels[i])
               for i, p in enumerate(paths)]
    if not allow_mismatch:
        check_protocols(results)
    text = table(results, mismatches(results)) + "\n\n" + protocol_note(results[0])
    return results, text


def main(argv: list[str] | None = None) -> int:
    """Compare evaluation results of one protocol side by side."""
    parser = HelpParser(prog="python -m hrc_sim.compare", description=__doc__)
    parser.add_argument("results", nargs="+", type=Path, help="evaluation JSONs")
    parser.add_argument("--labels", nargs="+", default=None,
                        help="the rows' names (default: the files' names)")
    parser.add_argument("--figure", type=Path, default=Path("compare.png"),
                        help="the figure to write (default: %(default)s)")
    parser.add_argument("--markdown", type=Path, default=None,
                        help="also write the table to this file")
    parser.add_argument("--allow-mismatch", action="store_true",
                        help="compare results whose protocols differ (the table marks them)")
    args = parser.parse_args(argv)
    return run_cli(lambda: _run(args))


def _run(args: argparse.Namespace) -> int:
    for out in (args.figure, args.markdown):
        if out is not None:
            check_writable(out)
    results, text = compare(args.results, args.allow_mismatch, args.labels)
    figure(results, args.figure)
    if args.markdown is not None:
        write_text_atomic(args.markdown, text + "\n")
    print(text)
    return 0

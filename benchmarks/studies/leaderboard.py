"""One leaderboard: every policy on the published protocol, test and novel partners, fast and
physics.

    python benchmarks/studies/leaderboard.py           # the full setting: 5 seeds, every episode in
                                                # fast mode, 20 episodes per row in physics
    python benchmarks/studies/leaderboard.py --seeds 1 --physics-episodes 4     # a reduced setting

Rows: ``reactive``, ``random``, ``oracle`` (``--policy``); the default DRQN
(``python -m hrc_sim.train --seed S``, ``--seeds`` seeds); the three supervised baselines at
their best thresholds (``python -m hrc_sim.baselines RUN`` on each DRQN run, then ``--checkpoint
RUN/supervised_<method>.pt``); stable-baselines3's DQN of ``examples/train_sb3.py`` trained
``--sb3-steps`` steps (then ``--policy-module examples/sb3_policy.py:load``). Every row is scored
by the same command, ``python -m hrc_sim.evaluate``, run as a user types it (a subprocess), on
the same episodes: all of the split in fast mode (or ``--episodes``), a seeded sample of
``--physics-episodes`` in physics. Each table is ``python -m hrc_sim.compare``'s
(:mod:`hrc_sim.app.compare`), which refuses rows of differing protocols. Rows over seeds give
the mean of the seeds' figures and a Student-t 95% interval over the seeds (one seed: that
run's interval over the episodes).

The runs, models and evaluation JSONs go to ``--work`` (default ``runs/leaderboard``), in a
subfolder per setting and per default learner (:func:`work_tag`), and a rerun reuses what is
finished there; the tables ``leaderboard_tables.md``, its figures and
``leaderboard.json`` go to ``--out``, or with ``--publish`` to ``benchmarks/results/`` (with the
``leaderboard`` block of the page ``docs/results/leaderboard.md`` pointing to the tables).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app.compare import Result, check_protocols, figure, mismatches, protocol_note, table
from hrc_sim.human.mocap.partners import NOVEL_PARTNERS, TEST_PARTNERS
from hrc_sim.util.atomic import write_json_atomic, write_text_atomic
from hrc_sim.util.stats import ci95
from hrc_sim.work.task import PHASES

NAME = "leaderboard"
TABLES = f"{NAME}_tables.md"
NOVEL = tuple(p.pid for p in NOVEL_PARTNERS)
"""Every table of the leaderboard with its protocol line (the page links it)."""
ROOT = Path(__file__).resolve().parents[2]
METHODS = ("bootstrap", "dropout", "both")
SPLITS = ("test", "novel")
MODES = ("fast", "physics")
FULL = {"seeds": 5, "episodes": None, "physics_episodes": 20, "sb3_steps": 30_000,
        "sessions": 200, "train_args": "", "baseline_args": ""}
"""The published protocol's setting (what a run without shrink flags does)."""


@dataclass
class Row:
    """One leaderboard row: its name, how it was made, and how ``evaluate`` scores it (one
    list of flags per seed)."""

    name: str
    key: str
    how: str
    who: list[list[str]]
    evals: dict[tuple[str, str], list[Path]] = field(default_factory=dict)


@dataclass
class Log:
    """Every command that made the work folder's files, with its wall time (the page's cost
    table): kept in ``work/steps.json``, so a rerun that reuses them still counts them."""

    work: Path
    steps: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        saved = self.work / "steps.json"
        if saved.is_file():
            self.steps = json.loads(saved.read_text())

    def run(self, argv: list[str], what: str, kind: str) -> str:
        """Run ``argv`` from the repository root; its stdout, or a RuntimeError with the
        command's last error line."""
        t0 = time.perf_counter()
        proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True,
                              env={**os.environ, "PYTHONUNBUFFERED": "1"})
        wall = time.perf_counter() - t0
        shown = " ".join("python" if a == sys.executable else _short(a) for a in argv)
        self.steps.append({"what": what, "kind": kind, "command": shown,
                           "wall_s": round(wall, 1), "rc": proc.returncode})
        log = self.work / "commands.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        with open(log, "a", encoding="utf-8") as fh:
            fh.write(f"$ {shown}\n{proc.stdout}{proc.stderr}\n[{wall:.1f} s, rc {proc.returncode}]"
                     "\n\n")
        if proc.returncode != 0:
            self.steps.pop()
            last = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
            raise RuntimeError(f"{shown} failed ({last}); see {log}")
        write_json_atomic(self.work / "steps.json", self.steps)
        print(f"[{wall:6.1f} s] {what}", flush=True)
        return proc.stdout


def _py(*args: str) -> list[str]:
    return [sys.executable, *args]


def _short(path: Path | str) -> str:
    """``path`` relative to the repository when inside it (the page's shorter names)."""
    return str(path).replace(f"{ROOT}{os.sep}", "")


def _sessions(args: argparse.Namespace) -> list[str]:
    """The synthetic set's size flag, when it is not the default 200."""
    return [] if args.sessions == 200 else ["--sessions", str(args.sessions)]


def drqn_run(log: Log, seed: int, args: argparse.Namespace) -> Path:
    """The default DRQN of ``seed`` under ``work/runs`` (trained unless finished)."""
    run = log.work / "runs" / f"drqn_s{seed}"
    if (run / "metrics.json").is_file():
        return run
    resume = ["--resume"] if (run / "config.json").is_file() else []
    log.run(_py("-m", "hrc_sim.train", "--seed", str(seed), "--out", str(run), "--no-progress",
                *_sessions(args), *shlex.split(args.train_args), *resume),
            f"train the default DRQN, seed {seed}", "training")
    return run


def baselines(log: Log, run: Path, args: argparse.Namespace) -> None:
    """Train the supervised baselines of ``run`` (unless saved)."""
    if all((run / f"supervised_{m}.pt").is_file() for m in METHODS):
        return
    log.run(_py("-m", "hrc_sim.baselines", str(run), "--no-progress",
                *shlex.split(args.baseline_args)),
            f"supervised baselines of {run.name}", "training")


def sb3_model(log: Log, args: argparse.Namespace) -> Path:
    """SB3's DQN of examples/train_sb3.py after ``--sb3-steps`` steps (unless saved)."""
    steps = args.sb3_steps
    model = log.work / "sb3" / f"dqn_{steps}.zip"
    if model.is_file():
        return model
    model.parent.mkdir(parents=True, exist_ok=True)
    log.run(_py("examples/train_sb3.py", "--steps", str(steps), "--sessions",
                str(args.sessions), "--save", str(model)),
            f"train SB3's DQN, {steps} steps", "training")
    return model


def evaluate(log: Log, key: str, who: list[str], split: str, mode: str,
             episodes: int | None) -> Path:
    """``python -m hrc_sim.evaluate`` of one row's seed -> its JSON (named by the command's
    flags, so a rerun reuses exactly the evaluations it would repeat)."""
    count = [] if episodes is None else ["--episodes", str(episodes)]
    flags = [*who, "--split", split, "--mode", mode, *count]
    digest = hashlib.sha1(json.dumps(flags).encode()).hexdigest()[:8]
    out = log.work / "evals" / f"{key}_{split}_{mode}_{digest}.json"
    if out.is_file():  # written atomically: there means finished
        return out
    log.run(_py("-m", "hrc_sim.evaluate", *flags, "--out", str(out), "--no-progress"),
            f"evaluate {key} on {split}, {mode}", f"evaluation, {mode}")
    return out


def defaults_digest() -> str:
    """A digest of what a run of ``python -m hrc_sim.train`` with no flags is: the training
    defaults and the default reward model's rules (its cache key). A changed default gets a
    new work folder, so that runs and evaluations of the old one are not reused for it."""
    from dataclasses import asdict

    from hrc_sim.app.config import TrainConfig
    from hrc_sim.envs.packaging import reward_model

    cfg = TrainConfig()
    rules = getattr(reward_model(cfg.reward, cfg.durations), "fingerprint", cfg.reward)
    text = json.dumps(asdict(cfg), sort_keys=True, default=str) + rules
    return hashlib.sha1(text.encode()).hexdigest()[:8]


def work_tag(args: argparse.Namespace) -> str:
    """The subfolder of ``--work`` for this training setting and these defaults
    (:func:`defaults_digest`): runs of another are not reused."""
    extra = f"{args.train_args}|{args.baseline_args}"
    digest = hashlib.sha1(extra.encode()).hexdigest()[:8]
    return f"sessions{args.sessions}_{defaults_digest()}" + (
        f"_{digest}" if extra != "|" else "")


def _over_seeds(stats: list[dict[str, Any]]) -> dict[str, Any]:
    means = np.array([s["mean_reward_s"] for s in stats])
    ci = ci95(means) if means.size > 1 else float(stats[0]["ci95_s"])
    return {"mean_reward_s": float(means.mean()), "ci95_s": ci,
            "episodes": int(sum(s["episodes"] for s in stats))}


def aggregate(docs: list[dict[str, Any]]) -> dict[str, Any]:
    """One result of a row's seeds: the mean of their figures, a t interval over the seeds
    (one seed: its own), episodes and contacts summed, the first seed's protocol."""
    if len(docs) == 1:
        return docs[0]
    out = {**docs[0], **_over_seeds(docs), "seeds": len(docs),
           "policy": f"{docs[0]['policy']} and {len(docs) - 1} more seed(s)"}
    out["by_phase"] = {k: _over_seeds([d["by_phase"][k] for d in docs])
                       for k in PHASES if all(k in d["by_phase"] for d in docs)}
    if "safety" in docs[0]:
        summaries = [d["safety"]["summary"]["policy"] for d in docs]
        out["safety"] = {"summary": {"policy": {
            k: int(sum(s.get(k, 0) for s in summaries))
            for k in ("episodes", "contacts", "person_into_still_robot",
                      "episodes_with_contact")}}}
    return out


def build_rows(log: Log, args: argparse.Namespace) -> list[Row]:
    """Train what the rows need (reusing finished work) and list the rows."""
    rows = [Row(p, p, f"`--policy {p}`", [["--policy", p, *_sessions(args)]])
            for p in ("reactive", "random", "oracle")]
    runs = []
    for seed in range(args.seeds):
        runs.append(drqn_run(log, seed, args))
        baselines(log, runs[-1], args)
    seeds = f"{args.seeds} seed{'s' * (args.seeds > 1)}"
    rows.append(Row("DRQN (default)", "drqn", f"`python -m hrc_sim.train --seed S`, {seeds}",
                    [["--checkpoint", str(r)] for r in runs]))
    for m in METHODS:
        rows.append(Row(f"supervised: {m}", f"supervised_{m}",
                        f"`python -m hrc_sim.baselines RUN`, best threshold of each DRQN run "
                        f"({seeds})",
                        [["--checkpoint", str(r / f"supervised_{m}.pt")] for r in runs]))
    model = sb3_model(log, args)
    rows.append(Row(f"SB3 DQN ({args.sb3_steps} steps)", f"sb3_dqn_{args.sb3_steps}",
                    f"`python examples/train_sb3.py --steps {args.sb3_steps} --save M`, then "
                    "`--policy-module examples/sb3_policy.py:load --policy-arg M`",
                    [["--policy-module", "examples/sb3_policy.py:load", "--policy-arg",
                      str(model), *_sessions(args)]]))
    return rows


def score(log: Log, rows: list[Row], args: argparse.Namespace) -> None:
    """Evaluate every row's seeds on every split and mode."""
    for mode in MODES:
        episodes = args.episodes if mode == "fast" else args.physics_episodes
        for split in args.splits:
            for row in rows:
                row.evals[split, mode] = [
                    evaluate(log, row.key if len(row.who) == 1 else f"{row.key}_s{k}", who,
                             split, mode, episodes) for k, who in enumerate(row.who)]


def results(rows: list[Row], split: str, mode: str) -> list[Result]:
    """The rows' results on one split and mode, checked to share one protocol."""
    out = []
    for row in rows:
        docs = [json.loads(p.read_text()) for p in row.evals[split, mode]]
        doc = aggregate(docs)
        doc["policy"] = _short(doc["policy"])
        out.append(Result(row.evals[split, mode][0], row.name, doc))
    check_protocols(out)
    return out


def setting(args: argparse.Namespace) -> tuple[bool, str]:
    """(is the full setting, a sentence saying what was run)."""
    now = {k: getattr(args, k) for k in FULL}
    full = now == FULL and tuple(args.splits) == SPLITS
    text = (f"{args.seeds} DRQN seed(s), "
            f"{'every episode' if args.episodes is None else f'{args.episodes} episodes'} per "
            f"row in fast mode, {args.physics_episodes} in physics, SB3 DQN {args.sb3_steps} "
            f"steps, {args.sessions} sessions, splits {', '.join(args.splits)}"
            + "".join(f", {flag} {value!r}" for flag, value in (
                ("--train-args", args.train_args), ("--baseline-args", args.baseline_args))
                      if value))
    return full, text + ("" if full else " -- REDUCED, not the published setting (5 seeds, "
                         "every episode fast, 20 physics episodes, 30000 SB3 steps, 200 "
                         "sessions, no extra arguments)")


def command_line(argv: list[str]) -> str:
    """The script's command as run, without where it wrote (``--out``, ``--publish``)."""
    kept, skip = [], False
    for a in argv:
        if skip or a == "--publish" or a.startswith("--out="):
            skip = False
            continue
        if a == "--out":
            skip = True
            continue
        kept.append(a)
    return " ".join(["python benchmarks/studies/leaderboard.py", *map(shlex.quote, kept)])


def page(rows: list[Row], log: Log, args: argparse.Namespace,
         figures: dict[tuple[str, str], str], tables: dict[tuple[str, str], str],
         wall_s: float) -> str:
    """The leaderboard page in markdown."""
    _, note = setting(args)
    host = platform.node() or "this machine"
    lines = ["# Leaderboard", "",
             f"Generated by `{args.command}` on {time.strftime('%Y-%m-%d')}: "
             f"{note}. Every row is scored by `python -m hrc_sim.evaluate` on the same episodes "
             "(time saved per phase against the reactive robot, seconds, 95% intervals); rows "
             "over seeds give the mean of the seeds' figures and a Student-t 95% interval "
             "over the seeds (one seed: the run's interval over the episodes). Test partners "
             f"{', '.join(TEST_PARTNERS)} are held out of training; novel partners "
             f"{NOVEL[0]}..{NOVEL[-1]} (late committer, fast, "
             "mirrored left-handed, hesitant) are a data set of their own. Physics: each "
             "episode played closed loop in MuJoCo, with the safety layer the protocol line "
             "names; contacts while the robot moves, and of the person into a still robot "
             "(the ISO/TS 15066 figures are in each evaluation JSON's `safety`).", "",
             "| row | how it is made |", "| --- | --- |"]
    lines += [f"| {r.name} | {r.how} |" for r in rows]
    for (split, mode), text in tables.items():
        lines += ["", f"## {split} partners, {mode} mode", "", text, "",
                  f"![{split}, {mode}]({figures[split, mode]})"]
    lines += ["", "## Cost", "",
              f"The {len(log.steps)} commands behind this page took "
              f"{sum(s['wall_s'] for s in log.steps) / 60:.1f} min of wall time in all on {host} "
              f"({os.cpu_count()} CPUs, shared with other work; this page's last invocation "
              f"{wall_s / 60:.1f} min); by kind, then the slowest:", "",
              "| step | wall [s] |", "| --- | ---: |"]
    kinds: dict[str, list[float]] = {}
    for s in log.steps:
        kinds.setdefault(s["kind"], []).append(s["wall_s"])
    lines += [f"| all {kind} ({len(w)} commands) | {sum(w):.0f} |" for kind, w in kinds.items()]
    for s in sorted(log.steps, key=lambda s: -s["wall_s"])[:12]:
        lines.append(f"| {s['what']} | {s['wall_s']:.0f} |")
    lines += ["", f"Every command with its output: `{_short(log.work / 'commands.log')}` and "
              "`steps.json` there (not published); the commands also in `leaderboard.json`."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Make what the rows need, score them, write the page."""
    ap = argparse.ArgumentParser(prog="python benchmarks/studies/leaderboard.py",
                                 description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=FULL["seeds"],
                    help="DRQN seeds, each with its supervised baselines (default: %(default)s)")
    ap.add_argument("--episodes", type=int, default=None,
                    help="episodes per row in fast mode (default: all of the split)")
    ap.add_argument("--physics-episodes", type=int, default=FULL["physics_episodes"],
                    help="episodes per row in physics, ~4 s each (default: %(default)s)")
    ap.add_argument("--sb3-steps", type=int, default=FULL["sb3_steps"],
                    help="training steps of SB3's DQN (default: %(default)s)")
    ap.add_argument("--splits", nargs="+", choices=SPLITS, default=list(SPLITS),
                    help="partners to score on (default: test novel)")
    ap.add_argument("--sessions", type=int, default=FULL["sessions"],
                    help="size of the synthetic set trained and scored on (default: "
                    "%(default)s)")
    ap.add_argument("--train-args", default="", metavar="FLAGS",
                    help="more flags of python -m hrc_sim.train, e.g. '--iterations 20'")
    ap.add_argument("--baseline-args", default="", metavar="FLAGS",
                    help="more flags of python -m hrc_sim.baselines, e.g. '--updates 100'")
    ap.add_argument("--work", type=Path, default=Path("runs") / NAME,
                    help="runs, models, evaluation JSONs and the command log, reused by a "
                    "rerun (default: %(default)s)")
    O.add_arguments(ap, NAME, what="the page, its figures and leaderboard.json")
    args = ap.parse_args(argv)
    args.command = command_line(sys.argv[1:] if argv is None else argv)
    for flag in ("seeds", "physics_episodes", "sb3_steps", "episodes", "sessions"):
        value = getattr(args, flag)
        if value is not None and value < 1:
            ap.error(f"--{flag.replace('_', '-')} must be >= 1")
    dest = O.outputs(args)
    log = Log(args.work.resolve() / work_tag(args))
    t0 = time.perf_counter()
    rows = build_rows(log, args)
    score(log, rows, args)
    tables, figures, doc = {}, {}, {}
    for mode in MODES:
        for split in args.splits:
            res = results(rows, split, mode)
            tables[split, mode] = (table(res, mismatches(res)) + "\n\n" + protocol_note(res[0]))
            name = f"{NAME}_{split}_{mode}.png"
            figure(res, dest.path(name))
            figures[split, mode] = name
            doc[f"{split}/{mode}"] = [{"row": r.label, **{k: r.doc.get(k) for k in (
                "mean_reward_s", "ci95_s", "by_phase", "episodes", "seeds", "protocol")},
                "contacts": r.contacts()} for r in res]
    wall = time.perf_counter() - t0
    text = page(rows, log, args, figures, tables, wall)
    write_text_atomic(dest.path(TABLES), text)
    full, note = setting(args)
    dest.write_json(f"{NAME}.json", {"generated": time.strftime("%Y-%m-%d %H:%M:%S"),
                                     "command": args.command, "setting": note,
                                     "full_setting": full, "results": doc,
                                     "rows": [{"name": r.name, "how": r.how} for r in rows],
                                     "commands": log.steps, "wall_s": wall})
    link = dest.link(TABLES)
    dest.write_section(NAME, f"## Leaderboard\n\n`{args.command}` ({note}): "
                       "every row scored by `python -m hrc_sim.evaluate`, test and novel "
                       f"partners, fast and physics; the tables: [{TABLES}]({link}). "
                       f"{sum(s['wall_s'] for s in log.steps) / 60:.0f} min of wall time.")
    print(f"{NAME}: {dest.describe()}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)

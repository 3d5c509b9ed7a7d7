"""Bad inputs for every entry point, and the check that each fails as users need: one line on
stderr, non-zero exit, no traceback, no half-written output.

Each ``tests/app/test_<command>_errors.py`` holds a table of :class:`Case` rows for its command; all
rows of a file run once, as real ``python -m hrc_sim.<command>`` subprocesses, four at a time
(:func:`run_cases`), and each row is then its own test (:func:`check_case`). A row's ``out`` must
not exist afterwards or, when the row pre-creates it (``keep``), still hold its old bytes; no
temporary file may be left beside it. The inputs are built once per test session
(:func:`work_folder`).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.human.mocap.generator import GeneratorConfig, generate_sessions

ROOT = Path(__file__).resolve().parents[2]
OLD = b"old output, must survive"


@dataclass(frozen=True)
class Case:
    """One bad invocation: ``python -m module *argv`` (``{d}`` is the work folder)."""

    id: str
    module: str
    argv: tuple[str, ...]
    needles: tuple[str, ...]
    """Substrings the one error line must contain (the file or value, and the problem)."""
    out: str | None = None
    """The output it would write (relative to the work folder)."""
    keep: bool = False
    """Pre-create ``out`` with old bytes, which must survive."""


TINY = ("--reward", "fixed", "--iterations", "1", "--updates-per-iteration", "2", "--batch-size",
        "16", "--episodes-per-iteration", "4", "--vae-epochs", "1", "--vae-windows", "100",
        "--latent-dim", "4", "--lstm-hidden", "8", "--curve-episodes", "10", "--threads", "1",
        "--no-progress")


def _mutated_bvh(d: Path, good: bytes) -> None:
    text = good.decode()
    (d / "trunc.bvh").write_bytes(good[: len(good) * 2 // 3])
    (d / "head.bvh").write_text(text[: text.index("MOTION")])
    rng = np.random.default_rng(0)
    (d / "garbled.bvh").write_bytes(rng.integers(0, 256, 4000, dtype=np.uint8).tobytes())
    lines = text.split("\n")
    k = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 7
    parts = lines[k].split()
    parts[4] = "nan"
    lines[k] = " ".join(parts)
    (d / "nan.bvh").write_text("\n".join(lines))


def _run_folders(d: Path) -> None:
    from hrc_sim.app.config import TrainConfig, config_json

    cfg = TrainConfig(out=d / "run_garbage", data=d / "sess", reward="fixed", iterations=1,
                      updates_per_iteration=2, batch_size=16, episodes_per_iteration=4,
                      vae_epochs=1, vae_windows=100, latent_dim=4, lstm_hidden=8,
                      curve_episodes=10, threads=1, progress=False, resume=True)
    for name in ("run_garbage", "run_badjson", "run_badkey"):
        run = d / name
        run.mkdir()
        (run / "vae.pt").write_bytes(b"\x80garbage, not a torch file")
        (run / "checkpoint.pt").write_bytes(b"garbage too")
        doc = config_json(dataclasses.replace(cfg, out=run))
        if name == "run_badkey":
            doc["latnt_dim"] = doc.pop("latent_dim")
        (run / "config.json").write_text(json.dumps(doc) if name != "run_badjson"
                                         else json.dumps(doc)[:40])


def _durations(d: Path) -> None:
    from hrc_sim.work.timing import DEFAULT_DURATIONS

    good = json.loads(DEFAULT_DURATIONS.read_text())

    def variant(edit) -> dict:
        doc = json.loads(json.dumps(good))
        edit(doc)
        return doc

    docs = {
        "dur_schema": variant(lambda x: x.update(schema=2)),
        "dur_key": variant(lambda x: x["skills"]["lift"].update(
            mean_sec=x["skills"]["lift"].pop("mean_s"))),
        "dur_extra": variant(lambda x: x.update(extra=1)),
        "dur_nan": variant(lambda x: x["skills"]["lift"].update(mean_s=float("nan"))),
    }
    for name, doc in docs.items():
        (d / f"{name}.json").write_text(json.dumps(doc))
    (d / "dur_trunc.json").write_text(json.dumps(good)[:500])


SHORT = GeneratorConfig(second_box_prob=0.0, max_bubbles=1, bubble_prob=0.3)
"""Sessions of one box and at most one bubble: every command that reads them (to validate, or
up to the write it refuses) parses 40% of the frames that full-length ones hold."""


def work_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of good and bad inputs for every command, built once per test session (once per
    pytest-xdist worker)."""
    d = tmp_path_factory.getbasetemp() / "bad_inputs"
    if (d / "ready").is_file():
        return d
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir()
    generate_sessions(8, 3, d / "sess", SHORT, workers=1)
    good = (d / "sess" / "session_0000.bvh").read_bytes()
    (d / "good.bvh").write_bytes(good)
    _mutated_bvh(d, good)
    contra = d / "contra"
    shutil.copytree(d / "sess", contra)
    for js in contra.glob("session_*.json"):  # every session's last event after its clip's end
        ann = json.loads(js.read_text())
        ann["phases"][-1]["end_s"] = ann["phases"][-1]["event_s"] = 9999.0
        js.write_text(json.dumps(ann))
    (d / "afile").write_text("a file, not a folder")
    _durations(d)
    (d / "sweep_key.json").write_text(json.dumps({"grid": {"beta": [1.0]}, "seed": [0]}))
    (d / "sweep_field.json").write_text(json.dumps({"grid": {"latent": [8]}}))
    (d / "sweep_bad.toml").write_text('out = "o"\n[grid\nlatent_dim = [8]\n')
    _run_folders(d)
    (d / "ready").touch()
    return d


def _run(case: Case, d: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HRC_SIM_CACHE": str(d / "cache")}
    argv = [a.replace("{d}", str(d)) for a in case.argv]
    cmd = [sys.executable, "-m", case.module, *argv]
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=d, env=env)
    except subprocess.TimeoutExpired:  # a bad input should fail fast: fail this row only
        return subprocess.CompletedProcess(cmd, -9, "", "did not stop within 60 s")


def run_cases(cases: list[Case], d: Path) -> dict[str, subprocess.CompletedProcess]:
    """Every case's subprocess, four at a time (most wait on interpreter start-up and imports);
    the outputs of the ``keep`` rows are pre-created first."""
    for case in cases:
        if case.keep:
            (d / case.out).write_bytes(OLD)
    with cf.ThreadPoolExecutor(4) as pool:
        futures = {c.id: pool.submit(_run, c, d) for c in cases}
        return {k: f.result() for k, f in futures.items()}


def assert_one_line_error(res: subprocess.CompletedProcess, needles: tuple[str, ...]) -> str:
    """Non-zero exit, no traceback, exactly one ``error:`` line holding every needle."""
    err = res.stderr
    assert res.returncode != 0, f"exit 0; stdout: {res.stdout[-300:]}"
    assert "Traceback" not in err, err[-1500:]
    errors = [line for line in err.splitlines() if "error:" in line]
    assert len(errors) == 1, err[-1500:]
    # argparse puts its usage before the line, and work that lasted a second its progress bar
    # (hrc_sim.util.cli.progress_bar); nothing else may come with it
    others = [line for line in err.splitlines()
              if line.strip() and "error:" not in line and not line.startswith(("usage:", " "))
              and not re.search(r": +\d+%\|", line)]
    assert not others, err[-1500:]
    for needle in needles:
        assert needle in errors[0], (needle, errors[0])
    return errors[0]


def check_case(case: Case, res: subprocess.CompletedProcess, work: Path) -> None:
    """One line and no output: what every row's test asserts."""
    assert_one_line_error(res, case.needles)
    if case.out is not None:
        out = work / case.out
        if case.keep:
            assert out.read_bytes() == OLD
        else:
            assert not out.exists(), f"{out} was written"
        leftovers = [p.name for p in out.parent.glob(f".{out.name}.*")] if out.parent.is_dir() \
            else []
        assert not leftovers, leftovers


def one_line_tests(cases: list[Case]):
    """The module fixture ``ran`` (every case of ``cases`` run once, four at a time) and the
    parametrized check of each case, as the error files of every command use them:
    ``ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)``."""

    @pytest.fixture(scope="module")
    def ran(tmp_path_factory) -> tuple[Path, dict]:
        work = work_folder(tmp_path_factory)
        return work, run_cases(cases, work)

    @pytest.mark.parametrize("case", cases, ids=[c.id for c in cases])
    def test_bad_input_gives_one_line_and_no_output(case: Case, ran) -> None:
        work, results = ran
        check_case(case, results[case.id], work)

    return ran, test_bad_input_gives_one_line_and_no_output

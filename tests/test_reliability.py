"""Every entry point, fed the mistakes users make: one line on stderr, non-zero exit, no traceback,
no half-written output.

The table :data:`CASES` holds one row per (command, bad input). All rows run once, as real
``python -m hrc_sim.<command>`` subprocesses, four at a time (module fixture ``ran``); each row
is then its own test. A row's ``out`` is the output it would have written: it must not exist
afterwards, or, when the row pre-creates it (``keep``), still hold its old bytes; no temporary
file may be left beside it. Failures that need a real simulation (an unreachable IK target, a
simulation that goes unstable) are run in-process through ``main()`` at the end of the file.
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

from hrc_sim.human.mocap import write_bvh
from hrc_sim.human.mocap.generator import generate_sessions

ROOT = Path(__file__).resolve().parents[1]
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

CASES: list[Case] = [
    # -- python -m hrc_sim.mocap ---------------------------------------------------------------
    Case("mocap-info-missing", "hrc_sim.mocap", ("info", "{d}/missing.bvh"),
         ("missing.bvh", "cannot read")),
    Case("mocap-info-truncated", "hrc_sim.mocap", ("info", "{d}/trunc.bvh"),
         ("trunc.bvh:", "truncated")),
    Case("mocap-info-header-truncated", "hrc_sim.mocap", ("info", "{d}/head.bvh"),
         ("head.bvh:", "truncated")),
    Case("mocap-info-garbled", "hrc_sim.mocap", ("info", "{d}/garbled.bvh"),
         ("garbled.bvh:1", "expected 'HIERARCHY'")),
    Case("mocap-info-nan", "hrc_sim.mocap", ("info", "{d}/nan.bvh"),
         ("nan.bvh:", "non-finite value 'nan'")),
    Case("mocap-info-annotation-contradicts", "hrc_sim.mocap",
         ("info", "{d}/contra/session_0000.bvh"), ("session_0000.json", "after the clip's end")),
    Case("mocap-generate-zero", "hrc_sim.mocap",
         ("generate", "--sessions", "0", "--out", "{d}/gen0"), ("--sessions",), out="gen0"),
    Case("mocap-generate-bad-knob", "hrc_sim.mocap",
         ("generate", "--sessions", "1", "--noise-deg", "lots", "--out", "{d}/gen1"),
         ("--noise-deg", "'lots'"), out="gen1"),
    Case("mocap-generate-out-under-a-file", "hrc_sim.mocap",
         ("generate", "--sessions", "1", "--workers", "1", "--out", "{d}/afile/x"),
         ("afile", "Not a directory")),
    Case("mocap-unknown-command", "hrc_sim.mocap", ("convert", "x.bvh"), ("invalid choice",)),
    # -- python -m hrc_sim.retarget ------------------------------------------------------------
    Case("retarget-missing", "hrc_sim.retarget", ("{d}/missing.bvh", "--out", "{d}/r1.npz"),
         ("missing.bvh", "no such file"), out="r1.npz"),
    Case("retarget-truncated", "hrc_sim.retarget", ("{d}/trunc.bvh", "--out", "{d}/r2.npz"),
         ("trunc.bvh:", "truncated"), out="r2.npz"),
    Case("retarget-nan-keeps-old", "hrc_sim.retarget", ("{d}/nan.bvh", "--out", "{d}/r3.npz"),
         ("nan.bvh:", "non-finite"), out="r3.npz", keep=True),
    Case("retarget-garbled", "hrc_sim.retarget", ("{d}/garbled.bvh", "--out", "{d}/r4.npz"),
         ("garbled.bvh:1",), out="r4.npz"),
    Case("retarget-unit-scale-zero", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/r5.npz", "--unit-scale", "0"),
         ("good.bvh", "unit scale", "0.0"), out="r5.npz"),
    Case("retarget-unit-scale-nan", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/r6.npz", "--unit-scale", "nan"),
         ("good.bvh", "unit scale", "nan"), out="r6.npz"),
    Case("retarget-empty-range", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/r7.npz", "--start", "99999"),
         ("good.bvh", "--start 99999", "no frame"), out="r7.npz"),
    Case("retarget-out-folder-missing", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/nodir/r.npz"), ("nodir", "does not exist")),
    Case("retarget-negative-scale", "hrc_sim.retarget",
         ("{d}/good.bvh", "--out", "{d}/r8.npz", "--scale", "-1", "--stop", "5"),
         ("scale must be positive", "-1"), out="r8.npz"),
    # -- python -m hrc_sim.playback ------------------------------------------------------------
    Case("playback-missing", "hrc_sim.playback", ("{d}/missing.bvh",), ("missing.bvh",)),
    Case("playback-truncated", "hrc_sim.playback", ("{d}/trunc.bvh",), ("trunc.bvh:",)),
    Case("playback-annotation-contradicts", "hrc_sim.playback",
         ("{d}/contra/session_0000.bvh",), ("session_0000.json", "after the clip's end")),
    Case("playback-no-annotation", "hrc_sim.playback", ("{d}/good.bvh",),
         ("good.json", "cannot read the annotation")),
    Case("playback-start-nan", "hrc_sim.playback",
         ("{d}/sess/session_0000.bvh", "--start", "nan"), ("start_s=nan", "not finite")),
    Case("playback-range-past-the-end", "hrc_sim.playback",
         ("{d}/sess/session_0000.bvh", "--start", "9999"), ("start_s=9999", "bad range")),
    # -- python -m hrc_sim.scene ---------------------------------------------------------------
    Case("scene-unknown-camera", "hrc_sim.scene", ("--render", "{d}/s1.png", "--camera", "top"),
         ("--camera", "'top'"), out="s1.png"),
    Case("scene-tiny-width", "hrc_sim.scene", ("--render", "{d}/s2.png", "--width", "4"),
         ("--width",), out="s2.png"),
    Case("scene-not-png", "hrc_sim.scene", ("--render", "{d}/s3.jpg"), ("s3.jpg", "PNG"),
         out="s3.jpg"),
    # -- python -m hrc_sim.measure -------------------------------------------------------------
    Case("measure-show-missing", "hrc_sim.measure", ("--show", "{d}/missing.json"),
         ("missing.json", "cannot read")),
    Case("measure-show-schema", "hrc_sim.measure", ("--show", "{d}/dur_schema.json"),
         ("dur_schema.json", "schema: expected 1, got 2")),
    Case("measure-show-wrong-key", "hrc_sim.measure", ("--show", "{d}/dur_key.json"),
         ("dur_key.json", "skills.lift.mean_sec", "unknown key")),
    Case("measure-show-extra-top-key", "hrc_sim.measure", ("--show", "{d}/dur_extra.json"),
         ("dur_extra.json", "extra", "unknown key")),
    Case("measure-show-nan", "hrc_sim.measure", ("--show", "{d}/dur_nan.json"),
         ("dur_nan.json", "skills.lift.mean_s", "not a finite number")),
    Case("measure-show-truncated", "hrc_sim.measure", ("--show", "{d}/dur_trunc.json"),
         ("dur_trunc.json", "not valid JSON")),
    Case("measure-trials-zero", "hrc_sim.measure", ("--trials", "0", "--out", "{d}/m1.json"),
         ("--trials",), out="m1.json"),
    Case("measure-out-is-a-folder", "hrc_sim.measure", ("--trials", "1", "--out", "{d}/sess"),
         ("sess", "is a folder")),
    # -- python -m hrc_sim.train ---------------------------------------------------------------
    Case("train-unknown-reward", "hrc_sim.train", ("--reward", "table", "--out", "{d}/t1"),
         ("'table'", "--reward"), out="t1"),
    Case("train-bad-int", "hrc_sim.train", ("--latent-dim", "big", "--out", "{d}/t2"),
         ("--latent-dim", "'big'"), out="t2"),
    Case("train-unknown-flag", "hrc_sim.train", ("--latent", "8", "--out", "{d}/t3"),
         ("--latent",), out="t3"),
    Case("train-zero-iterations", "hrc_sim.train",
         ("--data", "{d}/sess", "--iterations", "0", "--out", "{d}/t4"),
         ("--iterations must be >= 1",), out="t4"),
    Case("train-explore-act-order", "hrc_sim.train",
         ("--data", "{d}/sess", "--explore-act", "0.5", "0.1", "--out", "{d}/t4b"),
         ("--explore-act LO HI", "0.5 0.1"), out="t4b"),
    Case("train-missing-data", "hrc_sim.train", ("--data", "{d}/nodata", "--out", "{d}/t5"),
         ("nodata", "not a folder of sessions"), out="t5"),
    Case("train-annotation-contradicts", "hrc_sim.train",
         ("--data", "{d}/contra", *TINY, "--out", "{d}/t6"),
         ("session_0000.json", "after the clip's end"), out="t6"),
    Case("train-durations-schema", "hrc_sim.train",
         ("--data", "{d}/sess", "--reward", "timing", "--durations", "{d}/dur_schema.json",
          "--out", "{d}/t7"), ("dur_schema.json", "schema"), out="t7"),
    Case("train-durations-missing", "hrc_sim.train",
         ("--data", "{d}/sess", "--durations", "{d}/missing.json", "--out", "{d}/t8"),
         ("missing.json", "cannot read"), out="t8"),
    Case("train-resume-nothing", "hrc_sim.train",
         ("--data", "{d}/sess", "--resume", "--out", "{d}/t9"), ("nothing to resume",),
         out="t9"),
    Case("train-resume-corrupt-config", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--resume", "--out", "{d}/run_badjson"),
         ("run_badjson/config.json", "not valid JSON"), out="run_badjson/metrics.json"),
    Case("train-resume-config-wrong-key", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--resume", "--out", "{d}/run_badkey"),
         ("run_badkey/config.json", "unknown key(s) latnt_dim"), out="run_badkey/metrics.json"),
    Case("train-resume-other-settings", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--seed", "5", "--resume", "--out", "{d}/run_garbage"),
         ("config.json", "different settings: seed"), out="run_garbage/metrics.json"),
    Case("train-resume-garbage-checkpoint", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--resume", "--out", "{d}/run_garbage"),
         ("run_garbage/vae.pt", "not a readable checkpoint"), out="run_garbage/metrics.json"),
    Case("train-run-already-there", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--out", "{d}/run_garbage"),
         ("run_garbage", "already holds a run"), out="run_garbage/metrics.json"),
    # -- python -m hrc_sim.evaluate ------------------------------------------------------------
    Case("evaluate-unknown-policy", "hrc_sim.evaluate",
         ("--policy", "greedy", "--out", "{d}/e1.json"), ("--policy", "'greedy'"),
         out="e1.json"),
    Case("evaluate-zero-episodes", "hrc_sim.evaluate",
         ("--policy", "oracle", "--episodes", "0", "--out", "{d}/e2.json"), ("--episodes",),
         out="e2.json"),
    Case("evaluate-missing-run", "hrc_sim.evaluate",
         ("--checkpoint", "{d}/norun", "--data", "{d}/sess", "--out", "{d}/e3.json"),
         ("norun", "no such run"), out="e3.json"),
    Case("evaluate-garbage-run-keeps-old", "hrc_sim.evaluate",
         ("--checkpoint", "{d}/run_garbage", "--reward", "fixed", "--data", "{d}/sess",
          "--allow-unfinished", "--out", "{d}/e4.json"),
         ("run_garbage/", "not a readable checkpoint"), out="e4.json", keep=True),
    Case("evaluate-unfinished-run", "hrc_sim.evaluate",
         ("--checkpoint", "{d}/run_garbage", "--out", "{d}/e4b.json"),
         ("run_garbage: an unfinished training run", "--resume", "--allow-unfinished"),
         out="e4b.json"),
    Case("evaluate-missing-data", "hrc_sim.evaluate",
         ("--policy", "oracle", "--data", "{d}/nodata", "--out", "{d}/e5.json"),
         ("nodata", "not a folder of sessions"), out="e5.json"),
    Case("evaluate-annotation-contradicts", "hrc_sim.evaluate",
         ("--policy", "oracle", "--reward", "fixed", "--data", "{d}/contra",
          "--out", "{d}/e6.json"), ("contra/session_", ".json", "after the clip's end"),
         out="e6.json"),
    Case("evaluate-out-under-a-file", "hrc_sim.evaluate",
         ("--policy", "oracle", "--reward", "fixed", "--data", "{d}/sess",
          "--out", "{d}/afile/e.json"), ("afile",)),
    # -- python -m hrc_sim.sweep ---------------------------------------------------------------
    Case("sweep-missing", "hrc_sim.sweep", ("{d}/missing.json",),
         ("missing.json", "cannot read")),
    Case("sweep-wrong-key", "hrc_sim.sweep", ("{d}/sweep_key.json",),
         ("sweep_key.json", "unknown key(s) seed")),
    Case("sweep-wrong-field", "hrc_sim.sweep", ("{d}/sweep_field.json",),
         ("sweep_field.json", "grid.latent is not a TrainConfig field")),
    Case("sweep-bad-toml", "hrc_sim.sweep", ("{d}/sweep_bad.toml",),
         ("sweep_bad.toml", "not valid TOML")),
    Case("sweep-unknown-executor", "hrc_sim.sweep", ("{d}/sweep_key.json", "--executor", "slurm"),
         ("--executor", "'slurm'")),
    # -- python -m hrc_sim.baselines -----------------------------------------------------------
    Case("baselines-missing-run", "hrc_sim.baselines", ("{d}/norun",),
         ("norun", "not a finished training run"), out="norun"),
    Case("baselines-config-wrong-key", "hrc_sim.baselines", ("{d}/run_badkey",),
         ("run_badkey/config.json", "unknown key(s) latnt_dim"),
         out="run_badkey/baselines.json"),
    Case("baselines-corrupt-config", "hrc_sim.baselines", ("{d}/run_badjson",),
         ("run_badjson/config.json", "not valid JSON"), out="run_badjson/baselines.json"),
    Case("baselines-unknown-method", "hrc_sim.baselines", ("{d}/run_badkey", "--methods", "svm"),
         ("--methods", "'svm'")),
    # -- python -m hrc_sim.task ----------------------------------------------------------------
    Case("task-unknown-flag", "hrc_sim.task", ("--show", "--tree", "1"), ("--tree",)),
]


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
    from hrc_sim.app.train import TrainConfig, config_json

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


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """A folder of good and bad inputs for every command."""
    d = tmp_path_factory.mktemp("reliability")
    generate_sessions(8, 3, d / "sess", workers=1)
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
    for case in CASES:
        if case.keep:
            (d / case.out).write_bytes(OLD)
    return d


def _run(case: Case, d: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HRC_SIM_CACHE": str(d / "cache")}
    argv = [a.replace("{d}", str(d)) for a in case.argv]
    cmd = [sys.executable, "-m", case.module, *argv]
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=d, env=env)
    except subprocess.TimeoutExpired:  # a bad input should fail fast: fail this row only
        return subprocess.CompletedProcess(cmd, -9, "", "did not stop within 60 s")


@pytest.fixture(scope="module")
def ran(work) -> dict[str, subprocess.CompletedProcess]:
    """Every case's subprocess, four at a time (most wait on interpreter start-up and imports)."""
    with cf.ThreadPoolExecutor(4) as pool:
        futures = {c.id: pool.submit(_run, c, work) for c in CASES}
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


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_gives_one_line_and_no_output(case: Case, ran, work) -> None:
    assert_one_line_error(ran[case.id], case.needles)
    if case.out is not None:
        out = work / case.out
        if case.keep:
            assert out.read_bytes() == OLD
        else:
            assert not out.exists(), f"{out} was written"
        leftovers = [p.name for p in out.parent.glob(f".{out.name}.*")] if out.parent.is_dir() \
            else []
        assert not leftovers, leftovers


def test_a_run_stopped_before_its_first_checkpoint_left_no_metrics(work) -> None:
    # train-annotation-contradicts and friends fail before the run folder is made at all
    for name in ("t5", "t6", "t7", "t8"):
        assert not (work / name).exists()


# -- failures that need the real simulation (in-process, through main) -------------------------

def _one_measure_episode(monkeypatch, init) -> None:
    from hrc_sim.robot import measure
    from hrc_sim.robot.episodes import EpisodeSpec

    monkeypatch.setattr(measure, "episode_specs",
                        lambda trials: [EpisodeSpec("pick_place", 1, "L", 0)])
    monkeypatch.setattr(measure, "_init_worker", init)


def _measure_error(tmp_path, capsys) -> str:
    from hrc_sim.app import measure as measure_cmd

    out = tmp_path / "durations.json"
    out.write_bytes(OLD)
    assert measure_cmd.main(["--trials", "1", "--out", str(out), "--no-progress"]) == 1
    assert out.read_bytes() == OLD
    assert not list(tmp_path.glob(".durations.json.*"))
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(err) == 1
    return err[0]


def test_measure_with_a_box_out_of_reach_reports_the_unreachable_waypoint(
        monkeypatch, tmp_path, capsys) -> None:
    from hrc_sim.cell.layout import DEFAULT_LAYOUT
    from hrc_sim.robot import measure
    from hrc_sim.robot.skills import SkillWorld

    far = dataclasses.replace(DEFAULT_LAYOUT, box_positions={"L": (0.7, 0.11),
                                                             "R": (0.7, -0.11)})

    def init(safety: str = "pfl") -> None:
        measure._WORLD = SkillWorld(far)

    _one_measure_episode(monkeypatch, init)
    err = _measure_error(tmp_path, capsys)
    assert "ready.hover" in err and "unreachable" in err and "0.7" in err


def test_measure_that_goes_unstable_stops_with_one_line(monkeypatch, tmp_path, capsys) -> None:
    from hrc_sim.robot import measure
    from hrc_sim.robot.skills import SkillWorld

    def init(safety: str = "pfl") -> None:
        measure._WORLD = SkillWorld()
        measure._WORLD.model.opt.gravity[:] = (0.0, 0.0, -1e12)  # accelerations blow up

    _one_measure_episode(monkeypatch, init)
    err = _measure_error(tmp_path, capsys)
    assert "simulation unstable" in err and "BADQACC" in err


def test_check_stable_catches_what_mujoco_silently_resets() -> None:
    import mujoco

    from hrc_sim.util.stability import SimulationUnstable, check_stable

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    check_stable(data, "ball")
    data.qvel[2] = np.inf
    mujoco.mj_step(model, data)
    assert np.isfinite(data.qvel).all()  # MuJoCo reset the state and went on
    with pytest.raises(SimulationUnstable, match="ball: simulation unstable.*BADQVEL"):
        check_stable(data, "ball")


def test_write_bvh_refuses_nan_and_keeps_the_old_file(tmp_path) -> None:
    from hrc_sim.human.mocap import MocapError
    from hrc_sim.human.mocap.generator import generate_session

    clip = generate_session(0, seed=1).clip
    out = tmp_path / "x.bvh"
    out.write_bytes(OLD)
    rot = clip.rotations.copy()
    rot[3, 2, 0, 0] = np.nan
    with pytest.raises(MocapError, match="non-finite"):
        write_bvh(dataclasses.replace(clip, rotations=rot), out)
    assert out.read_bytes() == OLD and [p.name for p in tmp_path.iterdir()] == ["x.bvh"]

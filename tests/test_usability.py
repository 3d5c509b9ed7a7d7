"""Off the happy path (issue 31 §3-§5): errors before work, in one line naming the user's path;
progress bars on long work; help that names the command typed, in plain text.

The "before work" tests replace each command's first costly step by one that fails the test
(``_no_work``), so they take no time and fail if the output is checked after it. A read-only
folder is a real one (mode 0555) where that refuses writes; as root, where it does not, the
folder's probe and temporary files are refused the way a read-only mount refuses them."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from hrc_sim.util.atomic import check_writable, write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
CLIP = ROOT / "tests" / "data" / "cmu" / "006_01.bvh"


@pytest.fixture
def make_read_only(monkeypatch):
    """``make_read_only(folder)``: the folder (made if missing) refuses new files."""
    refused: list[Path] = []
    real = tempfile.mkstemp

    def mkstemp(suffix=None, prefix=None, dir=None, text=False):
        if dir is not None and Path(dir).resolve() in refused:
            name = os.path.join(dir, f"{prefix or 'tmp'}x1y2z3{suffix or ''}")
            raise PermissionError(13, "Permission denied", name)
        return real(suffix, prefix, dir, text)

    def make(folder: Path) -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        folder.chmod(0o555)
        if os.access(folder, os.W_OK):  # root: refuse what a read-only mount refuses
            refused.append(folder.resolve())
            monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
        made.append(folder)
        return folder

    made: list[Path] = []
    yield make
    for folder in made:
        folder.chmod(0o755)


@pytest.fixture
def read_only(tmp_path, make_read_only) -> Path:
    """A folder that refuses new files."""
    return make_read_only(tmp_path / "ro")


def _no_work(monkeypatch, target: str) -> None:
    """Make ``module.attr`` fail the test if it is called: the work must not start."""
    def work(*args, **kwargs):
        raise AssertionError(f"{target} ran before the output was checked")

    monkeypatch.setattr(target, work)


def _one_error(capsys, code: int, *needles: str) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert code != 0 and len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert ".tmp" not in lines[0] and "x1y2z3" not in lines[0], lines[0]
    return lines[0]


# ---------------------------------------------------------------- §3 errors before work
def test_check_writable_names_the_path_and_why(tmp_path, read_only):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert check_writable(tmp_path / "new" / "deep" / "x.json") == tmp_path / "new/deep/x.json"
    assert not (tmp_path / "new").exists()  # checked, not made
    cases = [((afile / "x.json",), "Not a directory"), ((tmp_path,), "Is a directory"),
             ((afile, True), "Not a directory"), ((read_only / "x.json",), "cannot be written"),
             ((read_only / "sub" / "x.json",), f"cannot be written (in {read_only})")]
    for args, why in cases:
        with pytest.raises(OSError) as exc:
            check_writable(*args)
        assert exc.value.filename == str(args[0]) and why in exc.value.strerror


def test_a_failed_write_names_the_users_file_not_the_temporary_one(read_only):
    with pytest.raises(OSError) as exc:
        write_json_atomic(read_only / "x.json", {"a": 1})
    assert exc.value.filename == str(read_only / "x.json")


def test_measure_checks_out_first(read_only, monkeypatch, capsys):
    from hrc_sim.app import measure as measure_cmd

    _no_work(monkeypatch, "hrc_sim.app.measure.measure")
    code = measure_cmd.main(["--trials", "1", "--no-progress", "--out", str(read_only / "d.json")])
    _one_error(capsys, code, f"{read_only}/d.json", "cannot be written")


def test_evaluate_checks_out_first(read_only, tmp_path, monkeypatch, capsys):
    from hrc_sim.app import evaluate

    _no_work(monkeypatch, "hrc_sim.envs.packaging.PackagingEnv")
    code = evaluate.main(["--policy", "oracle", "--data", str(tmp_path / "sessions"),
                          "--out", str(read_only / "e.json")])
    _one_error(capsys, code, f"{read_only}/e.json")


def test_render_checks_out_before_gl_ffmpeg_and_physics(read_only, monkeypatch, capfd):
    from hrc_sim.app import render

    _no_work(monkeypatch, "hrc_sim.app.render.setup")
    _no_work(monkeypatch, "hrc_sim.app.render.load_gl")
    code = render.main(["--policy", "oracle", "--session", "0", "--gif",
                        "--out", str(read_only / "v.mp4")])
    line = _one_error(capfd, code, f"{read_only}/v.mp4", "cannot be written")
    assert "ffmpeg" not in line.lower() and "Broken pipe" not in line


def test_render_names_the_missing_run_not_its_parent(tmp_path):
    from hrc_sim.app.render import setup

    nope = tmp_path / "runs" / "nope"
    nope.parent.mkdir()
    with pytest.raises(ValueError, match=f"^{re.escape(str(nope))}: no such run folder"):
        setup(None, nope, 0)


def test_train_checks_out_and_the_sessions_first(read_only, tmp_path, monkeypatch, capsys):
    from hrc_sim.app import train

    _no_work(monkeypatch, "hrc_sim.app.train.config_envs")
    _no_work(monkeypatch, "hrc_sim.human.mocap.dataset.default_dataset")
    code = train.main(["--data", str(tmp_path), "--no-progress",
                       "--out", str(read_only / "run")])
    _one_error(capsys, code, f"{read_only}/run", "cannot be written")
    code = train.main(["--sessions", "2", "--out", str(tmp_path / "run")])
    _one_error(capsys, code, "--sessions 2", "at least 7", "p6, p7")


def test_evaluate_states_the_smallest_synthetic_set_first(tmp_path, monkeypatch, capsys):
    from hrc_sim.app import evaluate

    _no_work(monkeypatch, "hrc_sim.human.mocap.dataset.default_dataset")
    code = evaluate.main(["--policy", "oracle", "--sessions", "3", "--out", str(tmp_path / "e")])
    _one_error(capsys, code, "--sessions 3", "at least 7", "'test' split")


def test_the_smallest_synthetic_set_of_each_split():
    from hrc_sim.human.mocap import GeneratorConfig
    from hrc_sim.human.mocap.dataset import min_sessions

    assert (min_sessions("train"), min_sessions("test")) == (1, 7)
    assert min_sessions("test", GeneratorConfig(partners=("p6",))) == 1
    with pytest.raises(ValueError, match="no partner of the generator"):
        min_sessions("novel")


def _fake_finished_run(folder: Path) -> Path:
    from hrc_sim.app.config import TrainConfig, config_json

    folder.mkdir(parents=True, exist_ok=True)
    (folder / "config.json").write_text(json.dumps(config_json(TrainConfig(out=folder))))
    for name in ("vae.pt", "checkpoint.pt", "metrics.json"):
        (folder / name).write_text("{}")
    return folder


def test_baselines_check_the_run_folder_first(make_read_only, tmp_path, monkeypatch, capsys):
    from hrc_sim.app import baselines

    run = make_read_only(_fake_finished_run(tmp_path / "run"))
    _no_work(monkeypatch, "hrc_sim.app.baselines.run_envs")
    code = baselines.main([str(run), "--no-progress"])
    _one_error(capsys, code, f"{run}", "cannot be written")


def test_adapt_checks_out_first(read_only, tmp_path, monkeypatch, capsys):
    from hrc_sim.app import adapt

    _no_work(monkeypatch, "hrc_sim.app.adapt_data.prepare_partner")
    code = adapt.main(["--checkpoint", str(_fake_finished_run(tmp_path / "run")),
                       "--partner", "p6", "--out", str(read_only / "a")])
    _one_error(capsys, code, f"{read_only}/a", "cannot be written")


def test_sweep_checks_out_first(read_only, tmp_path, monkeypatch, capsys):
    from hrc_sim.app import sweep

    config = tmp_path / "s.json"
    config.write_text(json.dumps({"name": "s", "out": str(read_only / "jobs"),
                                  "grid": {"lstm_hidden": [8]}}))
    _no_work(monkeypatch, "hrc_sim.app.executors.run_in_processes")
    _one_error(capsys, sweep.main([str(config)]), f"{read_only}/jobs", "cannot be written")


def test_mocap_generate_and_annotate_check_out_first(read_only, monkeypatch, capsys):
    from hrc_sim.app.mocap import main

    _no_work(monkeypatch, "hrc_sim.app.mocap.generate_sessions")
    code = main(["generate", "--sessions", "1", "--out", str(read_only / "gen")])
    _one_error(capsys, code, f"{read_only}/gen", "cannot be written")
    _no_work(monkeypatch, "hrc_sim.human.mocap.annotate.annotate")
    code = main(["annotate", str(CLIP), "--out", str(read_only / "a.json")])
    _one_error(capsys, code, f"{read_only}/a.json", "cannot be written")


def test_retarget_checks_out_first(read_only, monkeypatch, capsys):
    from hrc_sim.app import retarget as retarget_cmd

    _no_work(monkeypatch, "hrc_sim.app.retarget.retarget")
    code = retarget_cmd.main([str(CLIP), "--out", str(read_only / "x.npz")])
    _one_error(capsys, code, f"{read_only}/x.npz", "cannot be written")


def test_clips_without_annotation_are_counted_and_named(tmp_path, capsys):
    from hrc_sim.envs import data

    for name in ("a.bvh", "a.json", "b.bvh", "c.bvh"):
        (tmp_path / name).write_text("")
    assert data.session_files(tmp_path) == [tmp_path / "a.bvh"]
    err = capsys.readouterr().err
    assert "skipped 2 of 3 .bvh files without a .json annotation" in err and "b.bvh" in err
    data.session_files(tmp_path)
    assert capsys.readouterr().err == ""  # once per folder
    (tmp_path / "a.json").unlink()
    with pytest.raises(data.DataError, match=r"\(3 \.bvh without one\)"):
        data.session_files(tmp_path)


def _script(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, **(env or {})}, timeout=600)


def test_retarget_speed_falls_back_to_the_shipped_clips_or_refuses(tmp_path):
    res = _script("benchmarks/speed/retarget_speed.py", "--bvh", "--out", str(tmp_path / "a"))
    assert res.returncode != 0 and "error: no BVH clip to time (--bvh gave none)" in res.stderr
    res = _script("benchmarks/speed/retarget_speed.py", "--fk-frames", "5", "--out",
                  str(tmp_path / "b"), env={"HRC_SHARED_DIR": str(tmp_path / "no_shared")})
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"timing the 5 clips of {ROOT / 'tests/data/cmu'}" in res.stderr
    assert "02_01.bvh" in res.stdout and "131_01.bvh" in res.stdout


# ---------------------------------------------------------------- §4 progress on long work
def test_progress_bar_shows_the_time_left_on_stderr_and_quiets(capsys):
    from hrc_sim.util.cli import progress_bar, progress_shown, run_cli

    with progress_bar(3, "work", unit="step", delay=0.0) as bar:
        bar.update(1)
        time.sleep(0.2)  # tqdm redraws at most every 0.1 s
        bar.update(1)
    err = capsys.readouterr().err
    assert re.search(r"work: +67%.* 2/3 \[00:00<00:0\d", err), err  # the time left: <00:0x

    def work() -> int:
        with progress_bar(3, "quiet", delay=0.0) as bar:
            bar.update(3)
        return 0

    with progress_shown(False):
        work()
    assert run_cli(work, progress=False) == 0  # a command's --no-progress
    assert capsys.readouterr().err == ""
    work()
    assert "quiet" in capsys.readouterr().err  # on again after the command


class _Bars:
    """Every progress bar made, as (description, total, count at close)."""

    def __init__(self):
        self.made: list[list] = []

    def __call__(self, total, desc, unit="it", enabled=True, delay=1.0):
        made = self.made
        row = [desc, total, 0]
        made.append(row)

        class Bar:
            def update(self, n=1):
                row[2] += n

            def set_postfix(self, *args, **kw):
                pass

            def close(self):
                pass

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                return False

            write = staticmethod(print)

        return Bar()


@pytest.fixture
def bars(monkeypatch) -> _Bars:
    """Record the bars of the modules that draw them."""
    rec = _Bars()
    for module in ("hrc_sim.human.mocap.generator", "hrc_sim.envs.data", "hrc_sim.envs.evaluation",
                   "hrc_sim.app.pipeline", "hrc_sim.app.adaptation", "hrc_sim.app.baselines",
                   "hrc_sim.app.sweep", "hrc_sim.app.render", "hrc_sim.app.vae_cache",
                   "hrc_sim.human.retarget", "hrc_sim.envs.episodes"):
        monkeypatch.setattr(f"{module}.progress_bar", rec)
    return rec


def test_generating_and_reading_sessions_count_them(bars, tmp_path, monkeypatch):
    from hrc_sim.envs.data import load_sessions
    from hrc_sim.human.mocap.generator import GeneratorConfig, generate_sessions

    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "cache"))
    cfg = GeneratorConfig(second_box_prob=0.0, max_bubbles=1, bubble_prob=0.0)
    generate_sessions(2, 0, tmp_path / "s", cfg, workers=1)
    load_sessions(tmp_path / "s", "all")
    assert bars.made == [["generating sessions", 2, 2], ["reading all sessions", 2, 2]]


def test_the_timing_rewards_count_their_sessions(bars, tmp_path, monkeypatch):
    """The per-session reward model's build (minutes on the default set) draws a bar; the
    table models build at once and draw none that shows."""
    from hrc_sim.envs.data import load_sessions
    from hrc_sim.envs.episodes import build_episodes
    from hrc_sim.envs.packaging import reward_model
    from hrc_sim.human.mocap.generator import GeneratorConfig, generate_sessions

    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "cache"))
    cfg = GeneratorConfig(second_box_prob=0.0, max_bubbles=1, bubble_prob=0.0)
    generate_sessions(1, 0, tmp_path / "s", cfg, workers=1)
    sessions = load_sessions(tmp_path / "s", "all")
    assert build_episodes(sessions, reward_model("timing"))
    assert bars.made[-1] == ["timing rewards", 1, 1]


def test_physics_evaluation_counts_its_episodes(bars, tmp_path, capsys):
    from hrc_sim.app.evaluate import main
    from hrc_sim.human.mocap import default_dataset
    from hrc_sim.human.mocap.generator import GeneratorConfig

    data = default_dataset(sessions=1, seed=0, cache_dir=tmp_path / "data", workers=1,
                           config=GeneratorConfig(second_box_prob=0.0, max_bubbles=1,
                                                  bubble_prob=0.0, partners=("p6",)))
    assert main(["--policy", "reactive", "--data", str(data), "--split", "test", "--mode",
                 "physics", "--episodes", "2", "--out", str(tmp_path / "e.json")]) == 0
    assert ["physics episodes", 2, 2] in bars.made


def test_filming_counts_its_frames(bars, tmp_path):
    from hrc_sim.app import render
    from hrc_sim.envs.data import load_sessions
    from hrc_sim.envs.packaging import PackagingEnv
    from hrc_sim.envs.policies import oracle
    from hrc_sim.human.mocap import generate_session, write_session
    from hrc_sim.util.gl import GLUnavailable, check_rendering

    try:
        check_rendering()
    except GLUnavailable as exc:
        pytest.skip(str(exc))
    from hrc_sim.closed_loop import ClosedLoopWorld

    bvh, _ = write_session(generate_session(0, 3), tmp_path, 0)
    env = PackagingEnv(session_list=load_sessions(data=str(tmp_path), split="all"))
    render.render_rollout(ClosedLoopWorld(bvh), env, oracle, tmp_path / "v.mp4",
                          render.VideoSpec(64, 48, 4.0, seconds=1.0), "oracle")
    assert ["filming", 4, 4] in bars.made


def test_sweep_vae_pretraining_and_retargeting_count_their_steps(bars, tmp_path, monkeypatch):
    import numpy as np

    from hrc_sim.agents import VAEConfig, VAETrainConfig
    from hrc_sim.app import executors, sweep
    from hrc_sim.app import retarget as retarget_cmd
    from hrc_sim.app.config import TrainConfig
    from hrc_sim.app.vae_cache import cached_or_pretrained_vae
    from hrc_sim.human.mocap import ROKOKO21

    config = tmp_path / "s.json"
    config.write_text(json.dumps({"name": "s", "out": str(tmp_path / "jobs"),
                                  "grid": {"lstm_hidden": [8, 16]}}))

    def run_in_processes(calls, jobs, on_done):  # every job done at once, nothing trained
        for i in range(len(calls)):
            on_done(i, {"heldout_mean_reward_s": 0.0, "wall_s": 1.0}, None)

    monkeypatch.setattr(executors, "run_in_processes", run_in_processes)
    assert sweep.main([str(config)]) == 0
    assert ["sweep jobs", 2, 2] in bars.made

    windows = np.random.default_rng(0).normal(size=(16, 3, 25, 21)).astype(np.float32)
    cached_or_pretrained_vae(windows, None, VAEConfig(parents=tuple(ROKOKO21.parents), center=0,
                                                      window=25, latent_dim=2),
                             VAETrainConfig(epochs=2, max_windows=16),
                             TrainConfig(vae_cache=False, threads=1))
    assert ["pretraining the VAE", 2, 2] in bars.made

    assert retarget_cmd.main([str(CLIP), "--out", str(tmp_path / "x.npz")]) == 0
    assert ["retargeting", 75, 75] in bars.made  # 006_01.bvh: 75 frames


def test_first_use_says_how_long_from_the_size(monkeypatch, capsys):
    from hrc_sim.app.config import TrainConfig
    from hrc_sim.app.train import _announce_first_use
    from hrc_sim.human.mocap import dataset

    monkeypatch.setattr(dataset, "dataset_cached", lambda *a, **k: False)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    for sessions, said in ((100, "about 34 s"), (8, "about 3 s"), (200, "about 68 s")):
        _announce_first_use(TrainConfig(sessions=sessions))
        err = capsys.readouterr().err
        assert said in err and "few minutes" not in err, err


def test_adapt_and_baselines_show_their_progress(tiny_run, bars, tmp_path):
    from hrc_sim.app.adapt import main
    from hrc_sim.app.baselines import BaselineConfig, run_baselines

    assert main(["--checkpoint", str(tiny_run), "--partner", "p6", "--out", str(tmp_path),
                 "--sessions", "2", "--eval-sessions", "2", "--updates", "2", "--batch-size",
                 "16", "--old-episodes", "4", "--old-eval-episodes", "4"]) == 0
    assert ["adapting to p6", 2, 2] in bars.made
    assert any(d == "encoding windows" and n == total > 0 for d, total, n in bars.made)
    run_baselines(tiny_run, BaselineConfig(methods=("dropout",), updates=50, n_samples=2,
                                           dense=8, thresholds=(0.5,)), write=False,
                  save=False)
    assert ["baseline updates", 50, 50] in bars.made


# ---------------------------------------------------------------- §5 help that helps
COMMANDS = ["train", "evaluate", "render", "sweep", "baselines", "adapt", "measure", "retarget",
            "scene", "playback", "task", "mocap", "mocap generate", "mocap default",
            "mocap info", "mocap annotate", "mocap prepare"]
MARKUP = re.compile(r":(mod|class|func|data|meth|attr):|``")


def _help(command: str, capsys) -> str:
    import importlib

    name, *sub = command.split()
    module = {"train": "hrc_sim.app.train", "evaluate": "hrc_sim.app.evaluate",
              "render": "hrc_sim.app.render", "sweep": "hrc_sim.app.sweep",
              "baselines": "hrc_sim.app.baselines", "adapt": "hrc_sim.app.adapt",
              "measure": "hrc_sim.app.measure", "retarget": "hrc_sim.app.retarget",
              "scene": "hrc_sim.app.scene", "playback": "hrc_sim.app.playback",
              "task": "hrc_sim.app.task", "mocap": "hrc_sim.app.mocap"}[name]
    main = importlib.import_module(module).main
    with pytest.raises(SystemExit) as exc:
        main([*sub, "--help"])
    assert exc.value.code in (0, None)
    return capsys.readouterr().out


@pytest.mark.parametrize("command", COMMANDS)
def test_help_names_the_command_typed_in_plain_text(command, capsys):
    text = _help(command, capsys)
    assert text.startswith(f"usage: python -m hrc_sim.{command} ")
    assert not MARKUP.search(text), MARKUP.search(text)


def test_adapt_documents_every_flag():
    from hrc_sim.app.adapt import build_parser

    bare = [a.option_strings for a in build_parser()._actions if not a.help]
    assert not bare


def test_render_documents_every_flag():
    from hrc_sim.app.render import build_parser

    bare = [a.option_strings for a in build_parser()._actions if not a.help]
    assert not bare


def test_retarget_help_names_the_rigs_not_an_internal_table(capsys):
    text = _help("retarget", capsys)
    assert "SOURCE_MAPPINGS" not in text and "Mixamo" in text and "Xsens MVN" in text


def test_mocap_help_lists_its_real_subcommands(capsys):
    text = _help("mocap", capsys)
    listed = re.search(r"\{([a-z,]+)\}", text)[1].split(",")
    assert listed == ["generate", "default", "info", "prepare", "annotate"]
    for name in listed:
        assert re.search(rf"^    {name} ", text, re.M), name


def test_sweep_help_documents_the_config_format(capsys):
    text = _help("sweep", capsys)
    for key in ("name", "out", "base", "grid", "seeds"):
        assert re.search(rf"^  {key} ", text, re.M), key
    assert "cartesian" in text


def test_adaptation_report_has_help_and_refuses_no_rows(tmp_path):
    res = _script("benchmarks/adaptation/adaptation_report.py", "--help")
    assert res.returncode == 0 and res.stdout.startswith(
        "usage: python benchmarks/adaptation/adaptation_report.py")
    assert not MARKUP.search(res.stdout)
    res = _script("benchmarks/adaptation/adaptation_report.py", "--out", str(tmp_path))
    assert res.returncode == 1 and "no rows to report" in res.stderr


def test_benchmark_usage_names_the_script_as_typed():
    res = _script("benchmarks/speed/retarget_speed.py", "--help")
    assert res.stdout.startswith("usage: python benchmarks/speed/retarget_speed.py")


def test_the_command_table_lists_annotate_and_the_sweep_format():
    """docs/usage.md's command table (the README links it) names annotate and the sweep's
    config format."""
    rows = [line for line in (ROOT / "docs" / "usage.md").read_text().splitlines()
            if line.startswith("| `python -m hrc_sim.")]
    assert any(r.startswith("| `python -m hrc_sim.mocap annotate") for r in rows)
    sweep = next(r for r in rows if r.startswith("| `python -m hrc_sim.sweep"))
    assert "--help" in sweep and "grid" in sweep

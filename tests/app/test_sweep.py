"""The sweep runner: tiny real training runs in local processes and on a local Ray instance,
reruns that skip finished jobs, and one-line errors for bad configs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from hrc_sim.app.sweep import SweepConfigError, job_name, load_sweep, main, parse_sweep, run_sweep
from hrc_sim.human.mocap import default_dataset
from hrc_sim.human.mocap.generator import GeneratorConfig

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory) -> Path:
    """8 short synthetic sessions (6 training partners, 2 test partners), generated in ~2 s."""
    cfg = GeneratorConfig(second_box_prob=0.0, max_bubbles=1, bubble_prob=0.3)
    return default_dataset(sessions=8, seed=0, config=cfg,
                           cache_dir=tmp_path_factory.mktemp("data"), workers=1)


def _tiny_base(data: Path) -> dict:
    return {"data": str(data), "reward": "fixed", "iterations": 1, "updates_per_iteration": 2,
            "batch_size": 16, "episodes_per_iteration": 4, "vae_epochs": 1, "vae_windows": 64,
            "latent_dim": 4, "lstm_hidden": 8, "curve_episodes": 4, "threads": 1}


def _check_run(folder: Path, iterations: int = 1) -> dict:
    metrics = json.loads((folder / "metrics.json").read_text())
    assert len(metrics["curve"]) == iterations
    assert metrics["heldout_episodes"] > 0
    assert (folder / "vae.pt").is_file() and (folder / "checkpoint.pt").is_file()
    assert json.loads((folder / "config.json").read_text())["out"] == str(folder)
    return metrics


def test_two_jobs_in_local_processes_then_rerun_skips_and_resumes(tiny_data, tmp_path):
    base = _tiny_base(tiny_data)
    del base["lstm_hidden"]
    sweep = parse_sweep({"name": "t", "out": str(tmp_path / "out"), "base": base,
                         "grid": {"lstm_hidden": [8, 12]}, "seeds": [3]})
    assert [j.name for j in sweep.jobs][0].endswith("seed-3")
    summary = run_sweep(sweep, jobs=2, log=lambda m: None)
    assert [j["status"] for j in summary["jobs"]] == ["done", "done"]
    assert not any(j["skipped"] for j in summary["jobs"])
    folders = [sweep.out / j.name for j in sweep.jobs]
    first = [_check_run(f) for f in folders]
    assert json.loads(sweep.summary_path.read_text())["jobs"][1]["heldout_mean_reward_s"] == \
        first[1]["heldout_mean_reward_s"]
    stamps = [(f / "metrics.json").stat().st_mtime_ns for f in folders]

    # A finished job is not run again.
    again = run_sweep(sweep, jobs=2, log=lambda m: None)
    assert all(j["skipped"] for j in again["jobs"])
    assert [(f / "metrics.json").stat().st_mtime_ns for f in folders] == stamps

    # An interrupted job (checkpoint, no metrics) is resumed, not restarted: same result.
    (folders[0] / "metrics.json").unlink()
    third = run_sweep(sweep, jobs=1, log=lambda m: None)
    assert [j["skipped"] for j in third["jobs"]] == [False, True]
    assert _check_run(folders[0])["heldout_mean_reward_s"] == first[0]["heldout_mean_reward_s"]

    # A job folder holding other settings is refused, not overwritten.
    cfg = json.loads((folders[1] / "config.json").read_text())
    cfg["lr"] = 0.5
    (folders[1] / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(SweepConfigError, match="other settings"):
        run_sweep(sweep, log=lambda m: None)
    # ... and so is a run made before a setting existed (its default may have changed since)
    del cfg["lr"]
    (folders[1] / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(SweepConfigError, match=r"other settings \(lr\)"):
        run_sweep(sweep, log=lambda m: None)


def test_two_jobs_on_a_local_ray_instance(tiny_data, tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        sweep = parse_sweep({"name": "r", "out": str(tmp_path / "out"),
                             "base": _tiny_base(tiny_data), "seeds": [0, 1]})
        summary = run_sweep(sweep, executor="ray", log=lambda m: None)
    finally:
        ray.shutdown()
    assert [j["status"] for j in summary["jobs"]] == ["done", "done"], summary
    for job in sweep.jobs:
        # Files came back from the workers' temporary folders; the config names the tmp folder
        # the job ran in, the metrics are the driver's copy.
        folder = sweep.out / job.name
        metrics = json.loads((folder / "metrics.json").read_text())
        assert len(metrics["curve"]) == 1
        assert (folder / "vae.pt").is_file() and (folder / "learning_curve.png").is_file()
    again = run_sweep(sweep, executor="ray", log=lambda m: None)  # nothing to run: no Ray needed
    assert all(j["skipped"] for j in again["jobs"])


def test_job_names_drop_defaults_so_sweeps_share_jobs():
    assert job_name({"latent_dim": 32, "lstm_hidden": 128, "seed": 2}) == "seed-2"
    assert job_name({"latent_dim": 16, "lstm_hidden": 64, "seed": 2}) == \
        "latent_dim-16_lstm_hidden-64_seed-2"
    assert job_name({"aux_weight": 0.0, "seed": 2}) == "seed-2"
    assert job_name({"aux_weight": 1, "reward": "fixed", "seed": 0}) == \
        "aux_weight-1_reward-fixed_seed-0"
    assert "/" not in job_name({"data": "/a/b", "seed": 0})


def test_tuple_fields_sweep_as_lists_and_the_default_keeps_its_name():
    sweep = parse_sweep({"out": "o", "grid": {"explore_act": [[0.05, 0.05], [0.833, 0.833]]},
                         "seeds": [3]})
    assert [j.name for j in sweep.jobs] == ["seed-3", "explore_act-0.833~0.833_seed-3"]
    cfg = sweep.jobs[1].train_config(Path("o"))
    assert cfg.explore_act == (0.833, 0.833) and isinstance(cfg.explore_act, tuple)
    assert parse_sweep({"base": {"explore_act": [1, 1]}}).jobs[0].train_config(
        Path("o")).explore_act == (1.0, 1.0)


def test_toml_configs_parse_like_json(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('out = "o"\nseeds = [0, 1]\n[base]\nreward = "fixed"\n'
                 '[grid]\nlatent_dim = [8, 32]\n')
    sweep = load_sweep(p)
    assert sweep.name == "s" and len(sweep.jobs) == 4
    assert sweep.jobs[0].overrides == {"reward": "fixed", "latent_dim": 8, "seed": 0}


@pytest.mark.parametrize("content, problem", [
    ('{"grid": {"latent": [8]}}', "grid.latent is not a TrainConfig field"),
    ('{"base": {"reward": "table"}}', "reward must be one of"),
    ('{"base": {"lr": "fast"}}', "lr must be a float"),
    ('{"grid": {"latent_dim": 8}}', "grid.latent_dim must be a non-empty list"),
    ('{"grid": {"latent_dim": [0]}}', "--latent-dim must be >= 1"),
    ('{"seeds": []}', "seeds must be a non-empty list"),
    ('{"base": {"seed": 1}}', "base.seed is set by the sweep itself"),
    ('{"jobs": 3}', "unknown key(s) jobs"),
    ('{"grid": {"seeds": [1]', "not valid JSON"),
    ('{"base": {"explore_act": 0.5}}', "explore_act must be a list of 2 values"),
    ('{"base": {"explore_act": [0.5, "x"]}}', "explore_act must be a list of 2 numbers"),
    ('{"base": {"explore_act": [0.5, 0.1]}}', "LO <= HI"),
])
def test_bad_configs_give_one_line_errors(tmp_path, capsys, content, problem):
    p = tmp_path / "bad.json"
    p.write_text(content)
    with pytest.raises(SweepConfigError) as info:
        load_sweep(p)
    msg = str(info.value)
    assert msg.startswith(str(p)) and problem in msg and "\n" not in msg
    assert main([str(p)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and problem in err and "\n" not in err


def test_dry_run_lists_the_jobs(tmp_path, capsys):
    p = tmp_path / "s.json"
    p.write_text(json.dumps({"out": str(tmp_path / "o"), "grid": {"beta": [0.5, 1.0]},
                             "seeds": [0, 1]}))
    assert main([str(p), "--dry-run"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 4 and all(line.startswith("new") for line in lines)
    assert lines[0].endswith("beta-0.5_seed-0") and lines[2].endswith("/seed-0")

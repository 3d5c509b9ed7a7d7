"""The benchmark scripts run as a user runs them, on tiny inputs, end to end.

``benchmarks/`` holds the paper's figures and the speed measurements; nothing else tests them, and
``learner_diagnosis.py`` once broke silently when ``new_learner``'s signature changed. Here each
script that can run tiny is started as ``python benchmarks/<group>/X.py ...`` (a subprocess, cwd
the repository, ``MUJOCO_GL=egl``) with the smallest arguments that still take its real code path,
and its output is checked (keys, finite numbers in a plausible range, exit code). Every script
also answers ``--help`` (imports and argparse), in one process for all of them.

Nothing is written outside pytest's temporary folders: ``HRC_SIM_CACHE`` points at a
session-wide temporary cache (the scripts share its generated data sets) and every script gets
``--out`` in a temporary folder (or runs from one, for its default ``runs/benchmarks/<script>``).
Every script run from the repository's ``benchmarks/`` runs without ``--publish``, and the
tracked files under ``benchmarks/`` and ``docs/results/`` (and README.md) are checked to be
untouched by it (git status and their bytes). ``--publish`` is run once, by ``learning.py`` from
a copy of ``benchmarks/`` and ``docs/results/`` in a temporary folder, whose page
``docs/results/learning.md`` is checked to change in the script's own block only. Scripts not
run tiny are listed in :data:`NOT_RUN` with the reason.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks"
CMU_CLIPS = ROOT / "tests" / "data" / "cmu"

NOT_RUN = {
    "adaptation": "adapts over 16 partner sessions (no flag shrinks AdaptSettings) on runs with "
                  "a saved baseline; needs partners with >= 16 + held-out sessions (the "
                  "200-session and novel data sets): minutes",
    "adaptation_report": "rewrites adaptation.py's table, figure and section from its measured "
                         "rows (tests/test_usability.py: its --help, its refusal without rows)",
    "adaptation_tune": "the partner data and specialist use the default 16 sessions whatever the "
                       "variants say; same data needs as adaptation.py",
    "annotate_accuracy": "reads the 200-session default data set (no flag for a smaller one): "
                         "generating it into the test cache takes ~50 s and 750 MB",
    "beta_sweep": "a fixed 3-value grid of VAEs (3 more trainings); its bench_sweep plumbing is "
                  "learning.py's",
    "end_to_end": "needs the finished frozen runs of the same seeds beside it, then trains "
                  "end-to-end runs; bench_sweep plumbing as learning.py",
    "leaderboard": "trains a DRQN run with its three baselines and an SB3 DQN, then runs 16 "
                   "evaluate commands per split (~6 min tiny on 2 cores); its arithmetic is "
                   "tests/test_leaderboard.py's, its commands' tests/app/test_policy_module.py's "
                   "and tests/app/test_compare.py's",
    "motion": "prints only; its realism half needs ../shared/mocap/cmu (realism.py is run on the "
              "shipped clips instead); its generation is the data sets the others generate",
    "motion_learning": "a v1 and a v2 run per seed (two data sets, two trainings); bench_sweep "
                       "plumbing as learning.py",
    "paper_fig5": "a 2-value grid of trainings; bench_sweep plumbing as learning.py",
    "trial_pool_speedup": "reruns physics_vs_fast per executor and worker count (a local Ray "
                          "instance among them); physics_vs_fast on process and Ray workers is "
                          "tests/app/test_trial_pool.py's",
    "reward_sources": "two reward models x seeds of trainings plus physics episodes; bench_sweep "
                      "plumbing as learning.py",
}
"""Scripts not run tiny here, and why (each still answers ``--help`` below)."""

MODULES: dict[str, str] = {
    "adaptation_page": "the text of adaptation_report.py's block (its tables and prose)",
    "realism_data": "realism.py's clips, measures and table (run through realism.py)",
    "realism_frechet": "realism.py's Fréchet distance in a VAE's latent space",
    "realism_report": "realism.py's block and figure",
}
"""Files of benchmarks/ that are imported by scripts, not run (the _-prefixed ones aside)."""

RUN = ("env_speed", "information", "learner_diagnosis", "learning", "measure_skills",
       "paper_fig4", "paper_fig6", "phase_diagnosis", "physics_vs_fast", "playback_speed",
       "realism", "referee_profile", "render_speed", "rescore_fast", "retarget_speed",
       "safe_rewards", "safety", "scene_speed", "soak", "style_probe")
"""Scripts run tiny by a test below."""

TINY_TRAINING = ["--set", "vae_windows=64", "--set", "vae_epochs=1", "--set", "latent_dim=4",
                 "--set", "lstm_hidden=8", "--set", "updates_per_iteration=2",
                 "--set", "batch_size=16", "--set", "episodes_per_iteration=8",
                 "--set", "curve_episodes=4", "--set", "threads=1"]
"""TrainConfig overrides that make a training run take seconds."""


GROUP = {p.stem: p.parent.name for p in BENCH.glob("*/*.py")}
"""Each file of benchmarks/ by name, and its group (the folder it sits in)."""


def _scripts() -> list[str]:
    return sorted(name for name in GROUP if not name.startswith("_"))


def script_path(script: str, folder: Path = BENCH) -> Path:
    """``folder/<group>/<script>.py``."""
    return folder / GROUP[script] / f"{script}.py"


def _finite(x, lo: float = -math.inf, hi: float = math.inf) -> bool:
    return isinstance(x, int | float) and math.isfinite(x) and lo <= x <= hi


def _is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="session")
def bench_env(tmp_path_factory) -> dict[str, str]:
    """The scripts' environment: headless GL and a session-wide temporary data cache."""
    return {**os.environ, "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1",
            "HRC_SIM_CACHE": str(tmp_path_factory.mktemp("bench_cache"))}


@pytest.fixture(scope="session")
def bench_copy(tmp_path_factory) -> Path:
    """A copy of benchmarks/ (scripts, sweeps; no results) and of the pages docs/results/ for
    the one run with ``--publish``, which publishes beside the script's own folder."""
    root = tmp_path_factory.mktemp("bench_copy")
    dest = root / "benchmarks"
    dest.mkdir()
    (root / "docs" / "results").mkdir(parents=True)
    for p in (ROOT / "docs" / "results").glob("*.md"):
        shutil.copy2(p, root / "docs" / "results" / p.name)
    for p in BENCH.glob("*/*.py"):
        (dest / p.parent.name).mkdir(exist_ok=True)
        shutil.copy2(p, dest / p.parent.name / p.name)
    shutil.copytree(BENCH / "sweeps", dest / "sweeps")
    return dest


def tracked(*paths: str) -> tuple[str, dict[str, str]]:
    """``git status --porcelain`` of ``paths`` and the sha256 of every tracked file there."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args, "--", *paths], cwd=ROOT, capture_output=True,
                              text=True, check=True).stdout

    files = git("ls-files").split("\n")
    return git("status", "--porcelain"), {
        f: hashlib.sha256((ROOT / f).read_bytes()).hexdigest() for f in files
        if f and (ROOT / f).is_file()}


@contextmanager
def tracked_untouched(*paths: str) -> Iterator[None]:
    """Assert that the block leaves the tracked files under ``paths`` as they were."""
    before = tracked(*paths)
    yield
    after = tracked(*paths)
    changed = sorted(f for f in before[1] if after[1].get(f) != before[1][f])
    assert after[0] == before[0] and not changed, f"a tracked file was written: {changed}"


@contextmanager
def untouched(*paths: Path) -> Iterator[None]:
    """Assert that the user's own (untracked) run folders are not written."""
    def state(p: Path):
        if p.is_dir():
            return sorted((q.name, q.stat().st_mtime_ns) for q in p.iterdir())
        return p.stat().st_mtime_ns if p.exists() else None

    before = {p: state(p) for p in paths}
    yield
    changed = [str(p.relative_to(ROOT)) for p in paths if state(p) != before[p]]
    assert not changed, f"the test wrote into the repository: {changed}"


def run_script(env: dict, script: str, *args, folder: Path = BENCH, cwd: Path = ROOT,
               timeout: float = 300) -> subprocess.CompletedProcess:
    """``python <folder>/<group>/<script>.py args`` from ``cwd`` (the repository root); exit code 0
    asserted, and, for a script of the repository's ``benchmarks/``, that no tracked file of
    ``benchmarks/`` changed (none runs with ``--publish`` here)."""
    assert folder != BENCH or "--publish" not in args
    with tracked_untouched("benchmarks", "docs/results") if folder == BENCH else nullcontext():
        res = subprocess.run([sys.executable, str(script_path(script, folder)), *map(str, args)],
                             cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, (f"{script}.py exited {res.returncode}\n--- stdout\n"
                                 f"{res.stdout[-3000:]}\n--- stderr\n{res.stderr[-3000:]}")
    return res


def sections(text: str) -> dict[str, str]:
    """A page's ``<!-- BEGIN name -->`` blocks by name."""
    return dict(re.findall(r"<!-- BEGIN (\S+) -->\n(.*?)<!-- END \1 -->", text, re.S))


@contextmanager
def only_section_changes(page: Path, name: str) -> Iterator[dict]:
    """Yield a dict that holds the new text of block ``name`` after the block; every other
    block and the prose around them on the (copied) page must be unchanged."""
    def prose(text: str) -> str:
        return re.sub(r"<!-- BEGIN (\S+) -->\n.*?<!-- END \1 -->\n?", "", text, flags=re.S)

    text = page.read_text() if page.is_file() else ""
    before = sections(text)
    out: dict = {}
    yield out
    after = sections(page.read_text())
    if text:
        assert prose(page.read_text()).rstrip() == prose(text).rstrip()
    assert set(after) == set(before) | {name}
    assert {k: v for k, v in after.items() if k != name} == \
        {k: v for k, v in before.items() if k != name}
    out["text"] = after[name]


# --- every script: listed, and answers --help -------------------------------------------------

def test_every_script_is_run_or_listed_with_a_reason():
    """A new script is either run tiny below or named in NOT_RUN with its reason."""
    listed = set(RUN) | set(NOT_RUN) | set(MODULES)
    assert len(listed) == len(RUN) + len(NOT_RUN) + len(MODULES), "a script is listed twice"
    assert set(_scripts()) == listed
    assert all(len(why) > 20 for why in NOT_RUN.values())


HELP_BATCH = r"""
import contextlib, io, json, runpy, sys, traceback
out_path, paths = sys.argv[1], sys.argv[2:]
out = {}
for path in paths:
    name, folder = path.rsplit("/", 1)[1][:-3], path.rsplit("/", 1)[0]
    sys.path.insert(0, folder)
    buf, code, err = io.StringIO(), None, ""
    sys.argv = [path, "--help"]
    try:
        with contextlib.redirect_stdout(buf):
            runpy.run_path(sys.argv[0], run_name="__main__")
    except SystemExit as exc:
        code = exc.code
    except BaseException:
        err = traceback.format_exc()
    out[name] = {"code": code, "stdout": buf.getvalue(), "error": err}
    sys.path.remove(folder)
open(out_path, "w").write(json.dumps(out))
"""


@pytest.fixture(scope="session")
def help_pages(bench_env, tmp_path_factory) -> dict[str, dict]:
    """``X.py --help`` of every script, run as ``__main__`` one after the other in one process
    (a process each would cost ~20 s of imports)."""
    out = tmp_path_factory.mktemp("help") / "help.json"
    res = subprocess.run([sys.executable, "-c", HELP_BATCH, str(out),
                          *(str(script_path(s)) for s in _scripts())],
                         cwd=ROOT, env=bench_env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(out.read_text())


@pytest.mark.parametrize("script", _scripts())
def test_help(help_pages, script):
    page = help_pages[script]
    assert page["error"] == "", page["error"]
    if script in MODULES:
        assert page["code"] is None and page["stdout"] == ""  # imports cleanly, runs nothing
    else:
        assert page["code"] == 0 and "usage:" in page["stdout"]
        assert not re.search(r":(mod|func|class|data|meth):|``", page["stdout"])  # plain text
        assert page["stdout"].count("\n") > 3  # the description and the flags
        # where it writes, the same two flags everywhere (hrc_sim/app/bench_outputs.py)
        assert "--out DIR" in page["stdout"] and "--publish" in page["stdout"]
        assert "(default: runs/" in " ".join(page["stdout"].split())


# --- the sweep plumbing (bench_sweep): learning.py, then Fig. 4 and 6 on its run -------------

PAPER = ["--seeds", "1", "--iterations", "2", "--sessions", "8", "--jobs", "1", *TINY_TRAINING]
"""The shrink flags of a paper script: one seed, a 2-iteration run on 8 sessions."""


@pytest.fixture(scope="session")
def paper_runs(bench_env, bench_copy, tmp_path_factory) -> dict:
    """learning.py shrunk to one 2-iteration run (``--only-default``), published (``--publish``)
    from the copy of benchmarks/: its job folder (shared by the Fig. 4 and Fig. 6 scripts, as
    runs/paper is) and its new block of the copy's page docs/results/learning.md."""
    runs = tmp_path_factory.mktemp("paper") / "runs"
    with untouched(ROOT / "runs" / "paper" / "summary-learning.json"), \
            only_section_changes(bench_copy.parent / "docs" / "results" / "learning.md",
                                 "learning") as section:
        run_script(bench_env, "learning", *PAPER, "--only-default", "--out", runs, "--publish",
                   folder=bench_copy)
    return {"runs": runs, "section": section["text"]}


def section_of(folder: Path, name: str, page: str | None = None) -> str:
    """Block ``name`` of ``folder/<page>.md`` (the script's page, by default ``<name>.md``,
    where a script writes it without --publish)."""
    return sections((folder / f"{page or name}.md").read_text())[name]


def test_learning_trains_a_sweep_and_writes_its_figure_json_and_section(bench_env, bench_copy,
                                                                        paper_runs):
    """The sweep, the metrics, the JSON, the PNG and the page's block of learning.py,
    published: into the copy's results/ and docs/results/learning.md, not beside the jobs."""
    runs = paper_runs["runs"]
    doc = json.loads((bench_copy / "results" / "learning.json").read_text())
    assert _is_png(bench_copy / "results" / "learning.png")
    assert not any(runs.glob("learning.*"))
    assert "![learning](../../benchmarks/results/learning.png)" in paper_runs["section"]
    assert "1 seed(s), 2 iterations (paper: 100), 8 sessions" in doc["protocol"]
    assert "REDUCED" in doc["protocol"]
    assert doc["seeds"] == 1 and len(doc["per_seed"]) == 1
    held, oracle, rand = doc["heldout_mean_s"], doc["oracle_mean_s"], doc["random_mean_s"]
    assert _finite(held, -10, 10) and _finite(rand, -10, 10) and _finite(oracle, 0.5, 10)
    assert held <= oracle and rand < oracle  # the oracle knows the truth at the first decision
    assert doc["fraction_of_oracle_mean"] == pytest.approx(held / oracle)
    (job,) = (d for d in runs.iterdir() if d.is_dir())  # the sweep's one job, a finished run
    assert (runs / "summary-learning.json").is_file()
    metrics = json.loads((job / "metrics.json").read_text())
    assert doc["per_seed"][0]["heldout_s"] == pytest.approx(metrics["heldout_mean_reward_s"])
    assert len(metrics["curve"]) == 2
    (scheme,) = doc["exploration_schemes"]
    assert scheme["explore_act"] == [0.05, 0.05] and scheme["mean_s"] == pytest.approx(held)
    assert "REDUCED" in paper_runs["section"] and "| 0 |" in paper_runs["section"]
    assert any((Path(bench_env["HRC_SIM_CACHE"]) / "sessions").iterdir())  # not the user's cache


def test_paper_fig4_reuses_the_finished_job_of_learning(bench_env, bench_copy, paper_runs):
    """Fig. 4's 1 x 1 grid (latent 4 x hidden 8, learning.py's job once ``--reward timing``
    replaces the grid's own reward model) trains nothing: the figure scripts share finished jobs
    through their folder."""
    learning = json.loads((bench_copy / "results" / "learning.json").read_text())
    runs = paper_runs["runs"]
    res = run_script(bench_env, "paper_fig4", *PAPER, "--latent", "4", "--hidden", "8",
                     "--reward", "timing", "--set", "explore_act=[0.05, 0.05]", "--out", runs)
    assert "1 finished, 0 to run" in res.stdout + res.stderr
    doc = json.loads((runs / "paper_fig4.json").read_text())
    assert _is_png(runs / "paper_fig4.png")
    assert doc["full_protocol"] is False and doc["reward_model"] == "timing"
    (cfg,) = doc["configs"]
    assert (cfg["latent_dim"], cfg["lstm_hidden"], cfg["seeds"]) == (4, 8, 1)
    assert cfg["heldout_mean_s"] == pytest.approx(learning["heldout_mean_s"])
    assert cfg["oracle_s"] == pytest.approx(learning["oracle_mean_s"])
    assert len(cfg["curve_mean"]) == 2 and cfg["curve_mean"][-1] == pytest.approx(
        cfg["heldout_mean_s"], abs=1e-5)
    assert "| 4 | 8 | 1 |" in section_of(runs, "paper_fig4")
    assert "![fig4](paper_fig4.png)" in section_of(runs, "paper_fig4")  # beside it


def test_paper_fig6_trains_the_baselines_of_learnings_run(bench_env, bench_copy, paper_runs):
    """Fig. 6 on learning.py's run: the three supervised baselines (10 Adam steps each) at every
    threshold, against RL's held-out score."""
    learning = json.loads((bench_copy / "results" / "learning.json").read_text())
    runs = paper_runs["runs"]
    run_script(bench_env, "paper_fig6", *PAPER, "--only-default", "--baseline-updates", "10",
               "--n-samples", "3", "--out", runs)
    doc = json.loads((runs / "paper_fig6.json").read_text())
    assert _is_png(runs / "paper_fig6.png")
    assert doc["baseline_config"]["updates"] == 10 and doc["frozen_encoder"] is True
    assert doc["rl_mean_s"] == pytest.approx(learning["heldout_mean_s"])
    thresholds = doc["baseline_config"]["thresholds"]
    assert set(doc["methods"]) == {"bootstrap", "dropout", "both"}
    for name, m in doc["methods"].items():
        assert len(m["mean_s"]) == len(thresholds) > 5, name
        assert all(_finite(y, -10, 10) for y in m["mean_s"]), name
        assert all(_finite(w, 0, 1) for w in m["wrong_action_rate"]), name
        assert m["best_threshold"] in thresholds and m["best_mean_s"] == max(m["mean_s"])
        assert m["margin_rl_minus_best_s"] == pytest.approx(doc["rl_mean_s"] - m["best_mean_s"])
    assert doc["best_method"] == max(doc["methods"], key=lambda k: doc["methods"][k]["best_mean_s"])
    (scheme,) = doc["exploration_schemes"]
    assert scheme["target_holds"] is False  # one seed: no interval, so the target cannot hold
    (job,) = (d for d in paper_runs["runs"].iterdir() if d.is_dir())
    assert (job / "baselines.json").is_file()  # kept in the run for a rerun
    assert doc["best_method"] in section_of(runs, "paper_fig6")


# --- the diagnosis scripts on the shared tiny run --------------------------------------------

def test_learner_diagnosis_runs_the_trainers_q_learning_on_a_runs_latents(
        bench_env, tiny_run, tmp_path):
    """Two variants (truth features, taken action only) of one seed, 2 iterations each; the
    runs, the JSON and the section beside them in ``--out``."""
    out = tmp_path / "diagnosis"
    with untouched(ROOT / "runs" / "diagnosis"):
        run_script(bench_env, "learner_diagnosis", "--vae-run", tiny_run, "--variants",
                   "truth-all", "latent-taken", "--seeds", "1", "--out", out,
                   "--set", "iterations=2", "--set", "updates_per_iteration=2",
                   "--set", "batch_size=16", "--set", "episodes_per_iteration=8",
                   "--set", "curve_episodes=4", "--set", "lstm_hidden=8", "--set", "threads=1")
    doc = json.loads((out / "learner_diagnosis.json").read_text())
    assert doc["vae_run"] == str(tiny_run) and doc["overrides"]["iterations"] == 2
    assert [(r["variant"], r["seed"]) for r in doc["rows"]] == [("truth-all", 0),
                                                                ("latent-taken", 0)]
    for r in doc["rows"]:
        assert _finite(r["heldout_s"], -10, 10)
        assert set(r["by_phase_s"]) == {"box", "bubble", "wrap"}
        assert all(_finite(v, -10, 10) for v in r["by_phase_s"].values())
        assert _finite(r["box_type_accuracy_t_b_4"], 0, 1)
        assert (out / f"{r['variant']}_seed-0" / "checkpoint.pt").is_file()
    section = section_of(out, "learner_diagnosis")
    assert "REDUCED" in section and "| truth-all | 0 |" in section

    bad = subprocess.run([sys.executable, str(script_path("learner_diagnosis")), "--set",
                          "seed=3", "--vae-run", str(tiny_run)], cwd=ROOT, env=bench_env,
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 1 and bad.stderr.startswith("error: --set 'seed=3'")
    assert bad.stderr.count("\n") == 1


def test_phase_diagnosis_reads_a_finished_run(bench_env, tiny_run, tmp_path):
    """Probe, Q-net and a 5-step full-information fit on the tiny run; its held-out figures are
    the run's own metrics."""
    run_script(bench_env, "phase_diagnosis", tiny_run, "--fit-updates", "5", "--label",
               "the tiny test run", "--out", tmp_path)
    doc = json.loads((tmp_path / "phase_diagnosis.json").read_text())
    metrics = json.loads((tiny_run / "metrics.json").read_text())
    (row,) = doc["runs"]
    assert row["heldout_by_phase_s"] == pytest.approx(
        {k: v["mean_reward_s"] for k, v in metrics["heldout_by_phase"].items()})
    assert doc["heldout_by_phase_mean_s"] == pytest.approx(row["heldout_by_phase_s"])
    assert set(row["box_type_probe_accuracy"]) == {"8", "6", "5", "4", "3", "2", "1"}
    accs = [*row["box_type_probe_accuracy"].values(),
            *(a for split in row["qnet_type_accuracy"].values() for a in split.values()),
            *row["full_information_fit"]["heldout_type_accuracy"].values()]
    assert all(_finite(a, 0, 1) for a in accs)
    assert set(row["qnet_type_accuracy"]) == {"train", "test"}
    assert row["full_information_fit"]["updates"] == 5
    assert _finite(row["full_information_fit"]["heldout_box_reward_s"], -10, 10)
    assert "Runs: the tiny test run." in section_of(tmp_path, "phase_diagnosis")


def test_style_probe_reads_the_box_type_from_a_vae(bench_env, tiny_run, tmp_path):
    run_script(bench_env, "style_probe", "--vae", tiny_run / "vae.pt", "--sessions", "8",
               "--motion", "v2", "--out", tmp_path)
    doc = json.loads((tmp_path / "style_probe.json").read_text())
    assert doc["sessions"] == 8 and list(doc["styles"]) == ["v2"]
    v2 = doc["styles"]["v2"]
    assert v2["box_episodes_train"] > 0 and v2["box_episodes_test"] > 0
    probes = {k: v for k, v in v2.items() if isinstance(v, dict)}
    assert len(probes) >= 3
    assert all(_finite(p[kind], 0, 1) for p in probes.values() for kind in ("latent", "raw"))


# --- data, motion and learning signals --------------------------------------------------------

def test_information_curve(bench_env, tmp_path):
    with tracked_untouched("README.md"):  # its figure is benchmarks/results/information.png
        run_script(bench_env, "information", "--sessions", "8", "--out", tmp_path)
    assert _is_png(tmp_path / "information.png")
    curve = json.loads((tmp_path / "information.json").read_text())
    assert curve["t_b_s"] == pytest.approx([0.25 + 0.5 * k for k in range(16)])
    values = [a for kind in ("box", "bubble", "wrap") for a in curve[kind]]
    assert len(values) == 48 and all(a is None or _finite(a, 0, 1) for a in values)
    assert sum(a is not None for a in values) >= 5  # bins with >= 5 held-out decisions


def test_realism_measures_synthetic_against_the_shipped_real_clips(bench_env, tiny_run,
                                                                     tmp_path):
    """8 v2 sessions against the five shipped CMU clips (not ../shared), Fréchet distance in the
    tiny run's VAE latent space."""
    run_script(bench_env, "realism", "--sessions", "8", "--motion", "v2", "--no-cmu",
               "--real", CMU_CLIPS, "--run", tiny_run, "--out", tmp_path)
    assert _is_png(tmp_path / "realism.png")
    assert "Motion realism" in section_of(tmp_path, "realism")
    doc = json.loads((tmp_path / "realism.json").read_text())
    clips = sorted(p.stem for p in CMU_CLIPS.glob("*.bvh"))
    assert sorted(doc["real_clips"]) == clips and sorted(doc["per_clip"]) == clips
    v2 = doc["versions"]["v2"]
    assert len(v2["synthetic_sessions"]) == 8 and len(v2["per_session"]) == 8
    rows = {r["key"]: r for r in v2["rows"]}
    assert {"walk_speed_median", "cadence", "foot_sliding_cm_s"} <= set(rows)
    assert _finite(rows["walk_speed_median"]["synthetic"], 0.3, 2.5)  # m/s, a walking person
    assert _finite(rows["cadence"]["synthetic"], 50, 150)  # steps/min
    lo, hi = rows["cadence"]["real"]
    assert 50 < lo <= hi < 150
    fd = v2["frechet"]
    assert fd["latent_dim"] == 4 and fd["synthetic_windows"] > 0 and fd["real_windows"] > 0
    assert all(_finite(fd[k], 0) for k in ("synthetic_median", "all_synthetic_vs_all_real",
                                           "train_vs_test_partners"))


def test_env_speed_fast_mode(bench_env, tmp_path):
    res = run_script(bench_env, "env_speed", "--steps", "2000", "--sessions", "8", "--runs", "2",
                     "--out", tmp_path)
    m = re.search(r"fast mode: median ([\d,]+) steps/s over 2 runs \(min ([\d,]+), max "
                  r"([\d,]+)\); (\d+) episodes", res.stdout)
    assert m, res.stdout
    med, lo, hi = (float(g.replace(",", "")) for g in m.groups()[:3])
    assert 0 < lo <= med <= hi and int(m.group(4)) >= 8  # a few phases per session
    doc = json.loads((tmp_path / "env_speed.json").read_text())
    assert doc["fast_steps_per_s_median"] == pytest.approx(med, abs=0.5)


def test_scene_speed_writes_its_default_folder_and_no_tracked_file(bench_env, tmp_path):
    """Run as a user runs it, without --out or --publish (from a working folder of its own):
    the figures land in the default ``runs/benchmarks/scene_speed/`` there, and the repository's
    tracked results, pages and README are as they were."""
    with tracked_untouched("benchmarks", "docs/results", "README.md"):
        res = run_script(bench_env, "scene_speed", "--steps", "200", "--runs", "2", cwd=tmp_path)
    m = re.search(r"median ([\d,]+) mj_step/s over 2 runs of 200 steps .*real-time factor "
                  r"([\d.]+)x; nq=(\d+), ngeom=(\d+)", res.stdout)
    assert m, res.stdout
    rate, rtf = float(m.group(1).replace(",", "")), float(m.group(2))
    assert rtf == pytest.approx(rate * 0.002, abs=0.06)  # the scene's 2 ms step (1 decimal)
    assert int(m.group(3)) > 14 and int(m.group(4)) > 20  # the YuMi's joints and the props
    doc = json.loads((tmp_path / "runs" / "benchmarks" / "scene_speed" / "scene_speed.json")
                     .read_text())
    assert doc["steps_per_s_median"] == pytest.approx(rate, abs=0.5) and doc["nq"] > 14
    assert "written to runs/benchmarks/scene_speed (nothing published" in res.stdout


# --- robot, retargeting, physics and rendering -----------------------------------------------

def test_measure_skills_meets_its_targets_on_one_trial(bench_env, tmp_path):
    """One trial per skill variant through the real planner and physics; the script exits 1
    when a target (IK tolerance, success, speed ratio, lower bounds) is missed."""
    res = run_script(bench_env, "measure_skills", "--trials", "1", "--out", tmp_path)
    assert "[FAIL]" not in res.stdout and res.stdout.count("[PASS]") >= 4
    doc = json.loads((tmp_path / "measure_skills.json").read_text())  # the durations file
    assert doc["trials"] == 1 and len(doc["skills"]) >= 10
    for name, s in doc["skills"].items():
        assert s["successes"] == s["trials"] == 1, name
        assert s["lower_bound_s"] <= s["mean_s"] < 30, name
        assert _finite(s["max_speed_ratio"], 0.1, 1.05), name


def test_retarget_speed_errors_on_a_real_clip(bench_env, tmp_path):
    """The retargeter on one shipped CMU clip and a humanoid-FK motion: the issue's error
    targets (mean <= 1 cm, max <= 6 cm) hold."""
    res = run_script(bench_env, "retarget_speed", "--bvh", CMU_CLIPS / "006_01.bvh",
                     "--fk-frames", "50", "--out", tmp_path)
    rows = {ln.split()[0]: ln.split() for ln in res.stdout.splitlines()
            if ln.startswith(("006_01.bvh", "humanoid-FK"))}
    assert set(rows) == {"006_01.bvh", "humanoid-FK"}, res.stdout
    frames, _, mean_cm, max_cm, cpu_fs, wall_fs = map(float, rows["006_01.bvh"][1:7])
    assert frames > 10 and mean_cm <= 1.0 and max_cm <= 6.0 and cpu_fs > 0 and wall_fs > 0
    assert int(rows["humanoid-FK"][1]) == 50 and float(rows["humanoid-FK"][3]) <= 1.0


def test_soak_one_physics_episode_and_twenty_fast_ones(bench_env, tmp_path):
    """Fast and physics mode under the random policies: finite, no warning, memory sampled."""
    run_script(bench_env, "soak", "--fast-episodes", "20", "--physics-episodes", "1",
               "--workers", "1", "--sessions", "1", "--out", tmp_path)
    doc = json.loads((tmp_path / "soak.json").read_text())
    assert doc["fast"]["episodes"] == 20 and doc["fast"]["steps"] >= 20
    assert _finite(doc["fast"]["mean_reward_s"], -20, 20)
    phys = doc["physics"]
    assert phys["episodes"] == phys["planned"] == 1 and phys["sessions"] == 1
    assert doc["retarget_fill"]["computed"] == 1 and doc["retarget_fill"]["frames"] > 100
    (worker,) = phys["workers"]
    assert worker["steps"] >= 1 and _finite(worker["mean_reward_s"], -20, 20)
    assert _finite(phys["sim_s"], 0.5, 60) and _finite(phys["real_time_factor_cpu"], 0.01)
    for mode in (doc["fast"], phys, worker):
        assert mode["nonfinite"] == [] and mode["python_warnings"] == []
        assert mode["mujoco_warnings"] == []
    for mode in (doc["fast"], worker):
        assert _finite(mode["memory_mib"]["end"]["VmRSS"], 20, 8000)


def test_physics_vs_fast_plays_random_actions_in_physics(bench_env, tmp_path):
    """Two random proactive plays of an 8-session set's test split, the safety layer off: the
    referee's saved time agrees with the reward model (the skills' durations with nobody near)
    within the benchmark's target, and the factors are reported.
    Run without --out (from a working folder of its own): the JSON lands in the default
    folder, not over the published one."""
    with tracked_untouched("benchmarks", "README.md"):
        run_script(bench_env, "physics_vs_fast", "--sessions", "8", "--episodes", "2",
                   "--reward", "nominal-timing", "--safety", "off", cwd=tmp_path)
    out = (tmp_path / "runs" / "benchmarks" / "physics_vs_fast"
           / "physics_vs_fast_nominal-timing.json")
    doc = json.loads(out.read_text())
    s = doc["summary"]
    assert s["episodes"] == 2 and s["failures"] == 0 and s["sessions"] == 8
    assert s["physics_options"] == {}
    assert len(doc["trials"]) == 2 and len({r["episode"] for r in doc["trials"]}) == 2
    for r in doc["trials"]:
        assert r["action"] != "wait"
        assert _finite(r["fast_s"], -10, 10) and _finite(r["physics_s"], -10, 10)
        assert r["abs_err_s"] == pytest.approx(abs(r["fast_s"] - r["physics_s"]))
    assert s["abs_err_mean_s"] <= s["target_mean_err_s"] == 0.3
    for key in ("real_time_factor", "real_time_factor_runs_only_cpu", "real_time_factor_cpu"):
        assert _finite(s[key], 0.1)
    assert s["real_time_factor_runs_only_cpu"] >= s["real_time_factor_cpu"]  # builds excluded


def test_physics_vs_fast_compares_the_contact_verdicts(bench_env, tmp_path):
    """The (safe) timing rewards against the layer on: every trial carries the referee's
    contact verdict and the fast model's, and the summary's agreement is their share of equal
    verdicts."""
    run_script(bench_env, "physics_vs_fast", "--sessions", "8", "--episodes", "3",
               "--safety", "pfl", "--out", tmp_path)
    doc = json.loads((tmp_path / "physics_vs_fast.json").read_text())
    s, rows = doc["summary"], doc["trials"]
    assert s["reward"] == "timing" and s["safety"] == "pfl" and len(rows) == 3
    for r in rows:
        assert isinstance(r["predicted_contact"], bool) and r["contact"] == (r["contacts"] > 0)
        assert 0 <= r["still_contacts"] <= r["contacts"]
    same = sum(r["predicted_contact"] == r["contact"] for r in rows)
    assert s["contact_agreement"] == pytest.approx(same / 3)
    assert s["contact_missed"] + s["contact_false"] == 3 - same
    assert s["target_contact_agreement"] == 0.95


def test_rescore_fast_finds_an_unchanged_model_and_the_recorded_figures(bench_env, tmp_path,
                                                                       monkeypatch):
    """Three trials whose fast side is the env's own (the referee 0.5 s slower, one contact
    verdict the other way round): rescored, the model gives the same tables (no trial
    changed), |fast - physics| 0.5 s and 2 of 3 verdicts equal, recorded and now; a file that
    is not such a JSON is refused in one line."""
    from hrc_sim.envs.packaging import PackagingEnv
    from hrc_sim.work.task import ACTION_NAMES

    monkeypatch.setenv("HRC_SIM_CACHE", bench_env["HRC_SIM_CACHE"])
    env = PackagingEnv(split="test", sessions=8)
    trials = []
    for k in range(3):
        ep = env.episodes[k]
        fast, forecast = float(ep.rewards[1, 2]), bool(ep.contacts[1, 2])
        trials.append({"episode": k, "t_b": float(ep.t_b[1]), "action": ACTION_NAMES[2],
                       "fast_s": fast, "physics_s": fast - 0.5, "predicted_contact": forecast,
                       "contact": forecast != (k == 2)})
    summary = {"sessions": 8, "reward": "timing", "safety": "pfl", "seed": 0}
    (tmp_path / "t.json").write_text(json.dumps({"summary": summary, "trials": trials}))
    out = run_script(bench_env, "rescore_fast", tmp_path / "t.json").stdout
    assert "3 trials: |fast - physics| 0.500 s recorded, 0.500 s now" in out
    assert "contact verdicts 66.7% recorded, 66.7% now; 0 trials changed" in out
    (tmp_path / "bad.json").write_text(json.dumps({"trials": []}))
    res = subprocess.run([sys.executable, str(script_path("rescore_fast")), tmp_path / "bad.json"],
                         env=bench_env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"rescore_fast.py: {tmp_path / 'bad.json'}: not a physics_vs_fast.json (no summary "
        "and trials)"]


def test_referee_profile_splits_the_cpu_into_its_parts(bench_env, tmp_path):
    """Warm plays of one test session (the safety layer on): the parts add up to the CPU the
    plays took, the layer's among them, and the share of the mj_step bound is reported."""
    run_script(bench_env, "referee_profile", "--sessions", "8", "--episodes", "0", "--plays",
               "1", "--out", tmp_path)
    doc = json.loads((tmp_path / "referee_profile.json").read_text())
    parts = doc["cpu_ms_per_sim_s"]
    assert set(parts) == {"mj_step", "safety monitor", "safety layer", "IK planning",
                          "person + props", "rest"}
    assert all(_finite(v, 0.0) for k, v in parts.items() if k != "rest")
    assert parts["mj_step"] > 1.0 and parts["safety monitor"] > 0.1
    counted = doc["counters"]["cpu_s"]  # the counted pass; the bare warm pass is ``cpu_s``
    assert sum(parts.values()) * doc["sim_s"] / 1e3 == pytest.approx(counted, rel=1e-6)
    assert doc["real_time_factor_cpu"] == pytest.approx(doc["sim_s"] / doc["cpu_s"])
    assert doc["mj_step_cpu_s"] < parts["mj_step"] * doc["sim_s"] / 1e3  # less its counter
    assert doc["mj_step_bound"] == pytest.approx(doc["sim_s"] / doc["mj_step_cpu_s"])
    assert doc["safety"] == "pfl" and parts["safety layer"] > 0.0
    assert doc["share_of_bound"] == pytest.approx(doc["real_time_factor_cpu"]
                                                  / doc["mj_step_bound"])
    first = doc["first_plays"]  # the same plays, before their plans were cached
    assert first["share_of_bound"] == pytest.approx(doc["mj_step_cpu_s"] / first["cpu_s"])
    assert 0.0 < first["share_of_bound"] < 1.0 and 0.0 < doc["share_of_bound"] < 1.0
    assert _finite(doc["sim_s"], 5.0) and doc["physics_options"] == {}


def test_safety_compares_the_policies_in_physics(bench_env, tmp_path):
    """Reactive, oracle and random on two episodes, the safety layer on and off: the reactive
    plan paired with itself moves nothing, the oracle saves time over it without the layer, the
    monitor's and the layer's shares are reported; the JSON and the
    section go to --out (the published ones are not touched: run_script checks), and
    --section-only rewrites the section from the JSON there."""
    from hrc_sim.robot import safety as S

    run_script(bench_env, "safety", "--sessions", "8", "--episodes", "2", "--out", tmp_path)
    doc = json.loads((tmp_path / "safety.json").read_text())
    section = section_of(tmp_path, "safety")
    assert "| reactive |" in section and "--episodes 2" in section
    (tmp_path / "safety.md").unlink()
    run_script(bench_env, "safety", "--section-only", "--episodes", "2", "--sessions", "8",
               "--out", tmp_path)
    assert section_of(tmp_path, "safety") == section
    assert set(doc["layers"]) == {"pfl", "off"} and "| oracle | pfl |" in section
    pol = doc["layers"]["off"]["policies"]
    assert set(pol) == {"reactive", "oracle", "random"} and len(doc["episodes"]) == 2
    on = doc["layers"]["pfl"]["policies"]
    assert on["reactive"]["vs_reactive"]["min_separation_change_m"] == 0.0
    assert all(p["safety"]["contacts_over_speed_limit"] == 0 for p in on.values())
    same = pol["reactive"]["vs_reactive"]
    assert same["min_separation_change_m"] == 0.0 and same["below_0_5_change_s"] == 0.0
    assert pol["reactive"]["mean_reward_s"] == pytest.approx(0.0, abs=1e-9)
    assert pol["oracle"]["mean_reward_s"] > pol["reactive"]["mean_reward_s"] + 0.5
    for p in pol.values():
        s = p["safety"]
        assert _finite(s["min_separation_m"], -0.5, S.HORIZON_M)
        assert 0 <= s["episodes_with_contact"] <= 2 and s["peak_contact_force_n"] >= 0.0
    ov = doc["overhead"]
    assert 0.0 < ov["share"] < 1.0 and ov["updates"] > 1000 and _finite(ov["us_per_step"], 0.1)
    assert 0.0 < ov["layer_share"] < ov["share"] + 0.5 and ov["layer_calls"] > 100
    assert doc["constants"]["human_speed_m_s"] == S.HUMAN_SPEED


TINY_TRAIN_FLAGS = ("--iterations 1 --sessions 8 --vae-windows 64 --vae-epochs 1 --latent-dim 4 "
                    "--lstm-hidden 8 --updates-per-iteration 2 --batch-size 16 "
                    "--episodes-per-iteration 8 --curve-episodes 4 --threads 1")
"""``python -m hrc_sim.train`` flags that make a run take seconds."""


def test_safe_rewards_judges_every_row_in_physics(bench_env, tmp_path):
    """One seed of each learner (trained here, tiny), its supervised baselines, the reactive
    robot and the safe oracle, on two episodes with the layer on: every row has its figures,
    the reactive robot saves nothing; a rerun reuses the finished runs and gives the same
    figures."""
    work = tmp_path / "work"
    args = ("--seeds", "1", "--episodes", "2", "--safety", "pfl", "--work", work,
            "--train-args", TINY_TRAIN_FLAGS, "--baseline-args", "--updates 5 --n-samples 2",
            "--compare-size", "2", "4", "--out", tmp_path)
    first = run_script(bench_env, "safe_rewards", *args, timeout=600)
    assert "train timing_s0" in first.stdout and "train nominal-timing_s0" in first.stdout
    assert "train timing_l2h4_s0" in first.stdout
    doc = json.loads((tmp_path / "safe_rewards.json").read_text())
    rows = doc["modes"]["pfl"]
    assert set(doc["modes"]) == {"pfl"} and doc["baseline_method"] in ("bootstrap", "dropout",
                                                                         "both")
    assert list(rows)[:4] == ["reactive", "safe oracle (best)", "learner, timing rewards",
                              "learner, nominal-timing rewards"] and len(rows) == 5
    assert rows["reactive"]["time_saved_s"] == pytest.approx(0.0, abs=1e-9)
    for r in rows.values():
        assert r["plays"] == 2 and 0 <= r["episodes_moving_contact"] <= 2
        assert _finite(r["time_saved_s"], -15, 10) and _finite(r["h_idle"], 0.0, 1.0)
        assert _finite(r["hold_s_per_episode"], 0.0, 30.0) and r["peak_force_ratio"] >= 0.0
    assert set(doc["verdicts"]) == {"of_best", "of_best_met", "over_nominal_s",
                                    "over_nominal_met"}
    sizes = doc["sizes"]
    assert (sizes["other"]["latent_dim"], sizes["other"]["lstm_hidden"]) == (2, 4)
    assert (sizes["default"]["latent_dim"], sizes["default"]["lstm_hidden"]) == (4, 8)
    assert all(len(s["heldout_s"]) == 1 and _finite(s["mean_s"], -15, 10)
               for s in sizes.values())
    section = section_of(tmp_path, "safe_rewards")
    assert "| safe oracle (best) |" in section and "| 2 x 4 |" in section
    assert _is_png(tmp_path / "safe_rewards.png")
    again = run_script(bench_env, "safe_rewards", *args, timeout=600)
    assert "$ " not in again.stdout  # nothing trained twice
    assert json.loads((tmp_path / "safe_rewards.json").read_text())["modes"] == doc["modes"]


def test_playback_speed_reports_every_annotated_event(bench_env, tmp_path):
    """One session played with and without YuMi, and a slice around each annotated event: both
    real-time factors printed, every event reported by the scene, the barcode and the sheet at
    their annotated times (within a suit frame or so), the tape once it has left its table."""
    out = run_script(bench_env, "playback_speed", "--sessions", "1", "--seconds", "2",
                     "--out", tmp_path).stdout
    rtf = re.findall(r"real-time factor (with|without) YuMi: ([\d.]+)", out)
    assert [w for w, _ in rtf] == ["with", "without"] and all(float(x) > 0 for _, x in rtf)
    events = {m[0]: (int(m[1]), float(m[2]), int(m[3])) for m in re.findall(
        r"(\w+)\s+n=\s*(\d+)\s+reported - annotated: mean\s+([-+\d.]+) ms.*missing (\d+)",
        out)}
    assert set(events) == {"barcode_read", "sheet_placed", "tape_picked"}
    assert all(n >= 1 and missing == 0 for n, _, missing in events.values())
    assert abs(events["barcode_read"][1]) <= 20 and abs(events["sheet_placed"][1]) <= 20
    assert 0 <= events["tape_picked"][1] <= 200
    doc = json.loads((tmp_path / "playback_speed.json").read_text())
    assert {e["kind"] for e in doc["events"]} == set(events)


def test_render_speed_films_the_first_phase(bench_env, tmp_path):
    """64 x 48 frames through EGL: every rate measured, the filmed phase's frame count."""
    from hrc_sim.util.gl import GLUnavailable, check_rendering

    try:
        check_rendering()
    except GLUnavailable as exc:
        pytest.skip(str(exc))
    run_script(bench_env, "render_speed", "--frames", "2", "--width", "64", "--height", "48",
               "--fps", "2", "--out", tmp_path)
    doc = json.loads((tmp_path / "render_speed.json").read_text())
    assert doc["backend"] == "egl" and doc["size"] == "64x48"
    for key in ("video_settings", "scene_settings", "pipeline", "trivial_scene",
                "trivial_scene_floor_grid"):
        assert _finite(doc[f"fps_{key}"], 0.1) and _finite(doc[f"cpu_ms_{key}"], 0.01), key
    assert _finite(doc["episode_sim_s"], 1, 60)
    assert abs(doc["rendered_frames"] - 2 * doc["episode_sim_s"]) <= 2  # filmed at 2 fps
    assert _finite(doc["render_share"], 0, 1) and _finite(doc["unrendered_wall_s"], 0.01)

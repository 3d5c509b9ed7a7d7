"""benchmarks/studies/leaderboard.py's own arithmetic (issue 29 §4): rows over seeds and the setting
the page states.

The script itself trains runs and starts dozens of ``python -m hrc_sim.evaluate`` commands
(tests/test_benchmark_smoke.py lists it in NOT_RUN with the reason); what it adds to those
commands is checked here: a row over seeds is the mean of the seeds' figures with a Student-t
interval over them, its episodes and contacts summed; one seed is that run's result as it is;
a reduced setting says so.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "studies"))
import leaderboard as L  # noqa: E402


def _doc(mean: float, box: float, contacts: int) -> dict:
    return {"policy": "learner:runs/x", "mean_reward_s": mean, "ci95_s": 0.1, "episodes": 10,
            "by_phase": {"box": {"mean_reward_s": box, "ci95_s": 0.2, "episodes": 4}},
            "safety": {"summary": {"policy": {"episodes": 10, "contacts": contacts,
                                              "person_into_still_robot": 1,
                                              "episodes_with_contact": contacts}}},
            "protocol": {"split": "test"}}


def test_a_row_over_seeds_is_the_mean_with_a_t_interval():
    docs = [_doc(2.0, 3.0, 1), _doc(3.0, 3.5, 2), _doc(4.0, 2.5, 0)]
    row = L.aggregate(docs)
    assert row["mean_reward_s"] == pytest.approx(3.0) and row["seeds"] == 3
    assert row["ci95_s"] == pytest.approx(4.3027 * 1.0 / 3 ** 0.5, rel=1e-4)  # std 1, 3 seeds
    assert row["by_phase"]["box"]["mean_reward_s"] == pytest.approx(3.0)
    assert row["episodes"] == 30 and row["by_phase"]["box"]["episodes"] == 12
    assert row["safety"]["summary"]["policy"] == {"episodes": 30, "contacts": 3,
                                                  "person_into_still_robot": 3,
                                                  "episodes_with_contact": 3}
    assert row["policy"] == "learner:runs/x and 2 more seed(s)"
    assert row["protocol"] == {"split": "test"}
    one = _doc(2.0, 3.0, 1)
    assert L.aggregate([one]) is one


def test_the_page_says_when_the_setting_is_reduced():
    args = L.argparse.Namespace(**L.FULL, splits=list(L.SPLITS))
    full, note = L.setting(args)
    assert full and "REDUCED" not in note and note.startswith("5 DRQN seed(s), every episode")
    args.physics_episodes = 4
    full, note = L.setting(args)
    assert not full and ", 4 in physics," in note and "REDUCED" in note


def test_the_page_names_its_command_without_where_it_wrote():
    assert L.command_line(["--seeds", "1", "--out", "x", "--publish", "--train-args",
                           "--iterations 20"]) == (
        "python benchmarks/studies/leaderboard.py --seeds 1 --train-args '--iterations 20'")


def test_the_work_folder_follows_the_defaults(monkeypatch):
    """Runs and evaluations of another default learner (or reward model) are not reused."""
    args = L.argparse.Namespace(sessions=200, train_args="", baseline_args="")
    tag = L.work_tag(args)
    assert tag == f"sessions200_{L.defaults_digest()}"
    import hrc_sim.app.config as C

    default = C.TrainConfig
    monkeypatch.setattr(C, "TrainConfig", lambda: default(lstm_hidden=64))  # another default
    assert L.work_tag(args) != tag
    args.train_args = "--iterations 20"
    assert L.work_tag(args).startswith(f"sessions200_{L.defaults_digest()}_")

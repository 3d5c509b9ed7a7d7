"""The adapt command (``python -m hrc_sim.adapt``) on a tiny real training run: real updates and
the curve's points, the supervised baseline adapting the same way, one-line errors for bad input
(the adaptation itself: test_adaptation.py)."""

from __future__ import annotations

import json

import pytest
import torch

from hrc_sim.app.adapt import main

torch.set_num_threads(1)

TINY = ["--sessions", "2", "--eval-sessions", "2", "--updates", "6", "--batch-size", "16",
        "--old-episodes", "6", "--old-eval-episodes", "6"]


def test_rl_adaptation_updates_and_reports_the_curve(tiny_run, tmp_path, capsys):
    out = tmp_path / "rl"
    assert main(["--checkpoint", str(tiny_run), "--partner", "p6", "--out", str(out),
                 *TINY]) == 0
    assert "rl -> p6" in capsys.readouterr().out
    res = json.loads((out / "adaptation.json").read_text())
    assert (out / "adaptation.png").stat().st_size > 10_000
    assert res["points"] == [0, 1, 2] and [r["sessions"] for r in res["curve"]] == [0, 1, 2]
    assert res["split"] == "test" and res["partner_sessions"] == 4
    assert res["weights_moved"] > 1e-3  # real updates: the Q-network changed
    for row in res["curve"]:
        for key in ("partner", "training_partners"):
            assert row[key]["ci95_s"] >= 0 and row[key]["episodes"] > 0
    assert res["scored_on"]["training_episodes"] == row["training_partners"]["episodes"]
    c0, ck = res["curve"][0], res["curve"][-1]
    assert res["forgetting_s"]["mean_s"] == pytest.approx(
        c0["training_partners"]["mean_reward_s"] - ck["training_partners"]["mean_reward_s"],
        abs=1e-6)
    assert res["gain_s"]["mean_s"] == pytest.approx(
        ck["partner"]["mean_reward_s"] - c0["partner"]["mean_reward_s"], abs=1e-6)
    assert res["wall_s"]["total"] >= res["wall_s"]["prepare"] > 0
    assert res["settings"]["updates"] == 6


def test_supervised_adapts_the_same_way(tiny_run, tmp_path):
    from hrc_sim.app.supervised_run import load_supervised

    before = load_supervised(tiny_run, "dropout")
    out = tmp_path / "sup"
    assert main(["--checkpoint", str(tiny_run), "--partner", "p6", "--method", "supervised",
                 "--out", str(out), *TINY]) == 0
    res = json.loads((out / "adaptation.json").read_text())
    assert res["method"] == "supervised:dropout" and res["threshold"] == before.threshold
    assert res["weights_moved"] > 1e-3
    assert [r["sessions"] for r in res["curve"]] == [0, 1, 2]
    assert "forgetting_s" in res
    assert res["curve"][0]["training_partners"]["episodes"] == res["scored_on"]["training_episodes"]


@pytest.mark.parametrize("extra, message", [
    (["--partner", "p42"], "unknown partner 'p42'; this run can adapt to p6"),
    (["--partner", "p0"], "partner 'p0' is a training partner of this run"),
    (["--partner", "p6", "--sessions", "3"], "partner 'p6' has 4 sessions: --sessions 3 leaves"),
    (["--partner", "p6", "--updates", "0"], "--updates must be >= 1"),
    (["--partner", "p6", "--guard-mode", "half"], "--guard-mode must be one of undo, scale"),
    (["--partner", "p6", "--guard-episodes", "6"], "--guard-episodes must be >= 0 and below"),
])
def test_bad_input_is_one_line(tiny_run, tmp_path, capsys, extra, message):
    out = tmp_path / "bad"
    args = ["--checkpoint", str(tiny_run), "--out", str(out), *TINY]
    assert main(args + extra) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and message in err and "\n" not in err
    assert not out.exists()  # nothing half-written


def test_a_checkpoint_of_another_kind_is_refused(tiny_run, tmp_path, capsys):
    for path, message in ((tiny_run / "supervised_dropout.pt", "expected 'TrainRun'"),
                          (tmp_path, "not a finished training run"),
                          (tmp_path / "nope", "no such run folder")):
        assert main(["--checkpoint", str(path), "--partner", "p6", "--out",
                     str(tmp_path / "o"), *TINY]) == 1
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err, err


def test_supervised_needs_its_saved_baseline(tiny_run, tmp_path, capsys):
    (tiny_run / "supervised_dropout.pt").rename(tmp_path / "kept.pt")
    try:
        assert main(["--checkpoint", str(tiny_run), "--partner", "p6", "--method", "supervised",
                     "--out", str(tmp_path / "o"), *TINY]) == 1
        err = capsys.readouterr().err.strip()
        assert "no saved dropout baseline" in err and "--checkpoints-only" in err
    finally:
        (tmp_path / "kept.pt").rename(tiny_run / "supervised_dropout.pt")

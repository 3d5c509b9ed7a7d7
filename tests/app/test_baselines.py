"""The supervised baselines: they learn a cue, the threshold rule trades acting early against
acting wrongly, the episode policy reproduces the threshold sweep, and the run-level study
writes a consistent baselines.json for a tiny real training run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from hrc_sim.app.baselines import (
    THRESHOLDS,
    BaselineConfig,
    BaselinePolicy,
    main,
    predict_episodes,
    run_baselines,
    sweep_thresholds,
    threshold_choice,
    train_baseline,
)
from hrc_sim.envs.episodes import Episode
from hrc_sim.envs.evaluation import evaluate_episodes, score_choices
from hrc_sim.work.behavior import BT_DIM
from hrc_sim.work.task import ACTION_NAMES, N_ACTIONS, WAIT, Truth, correct_action
from hrc_sim.work.timing import FixedTableReward

torch.set_num_threads(1)


def _cue_episodes(n: int, seed: int, cue_at: int = 4, length: int = 10):
    """Box phases whose latents show the right action (one-hot + noise) from ``cue_at`` on."""
    rng = np.random.default_rng(seed)
    reward = FixedTableReward()
    eps, lats = [], []
    for k in range(n):
        truth = Truth(int(rng.integers(1, 3)), str(rng.choice(["L", "R"])), "bubble")
        t_b = 0.25 * np.arange(length, 0, -1)
        rewards = np.array([[reward.reward("box", truth, a, tb) for a in range(N_ACTIONS)]
                            for tb in t_b], dtype=np.float32)
        eps.append(Episode(k, 0, "box", truth, 0.0, float(t_b[0]), np.arange(length) + 25,
                           t_b, rewards, np.zeros((length, BT_DIM), dtype=np.float32)))
        lat = rng.normal(0, 0.3, (length, 8)).astype(np.float32)
        lat[cue_at:, correct_action("box", truth)] += 2.0
        lats.append(lat)
    return eps, lats


def _phase_episode(kind: str, truth: Truth, length: int = 4) -> Episode:
    reward = FixedTableReward()
    t_b = 0.25 * np.arange(length, 0, -1)
    rewards = np.array([[reward.reward(kind, truth, a, tb) for a in range(N_ACTIONS)]
                        for tb in t_b], dtype=np.float32)
    return Episode(0, 0, kind, truth, 0.0, float(t_b[0]), np.arange(length) + 25, t_b, rewards,
                   np.zeros((length, BT_DIM), dtype=np.float32))


def test_wrong_actions_are_the_costly_rows_and_wrong_positions_are_counted_apart():
    truth = Truth(1, "L", "wrap")
    a = {name: ACTION_NAMES.index(name) for name in ACTION_NAMES}
    cases = [  # (phase, action, wrong, wrong position)
        ("box", a["item1_L"], 0, 0), ("box", a["item1_R"], 0, 1), ("box", a["item2_L"], 1, 0),
        ("box", a["lift"], 0, 0),  # cannot start without a box: a no-op
        ("bubble", a["item1_R"], 0, 0),  # item 1 goes to the box's known position anyway
        ("bubble", a["item2_L"], 1, 0), ("bubble", a["lift"], 1, 0),
        ("wrap", a["lift"], 0, 0), ("wrap", a["item1_L"], 1, 0), ("wrap", WAIT, 0, 0)]
    for phase, action, wrong, wrong_pos in cases:
        ep = _phase_episode(phase, truth)
        out = score_choices([ep], [(1, action)])
        assert (out["wrong_action_rate"], out["wrong_position_rate"]) == (wrong, wrong_pos), \
            (phase, ACTION_NAMES[action])
        assert out["acting_rate"] == (action != WAIT)
    eps = [_phase_episode(p, truth) for p, *_ in cases]
    out = score_choices(eps, [(1, c[1]) for c in cases])
    assert out["wrong_action_rate"] == pytest.approx(4 / 10)
    assert out["wrong_position_rate"] == pytest.approx(1 / 10)


class _Env:
    def __init__(self, episodes):
        self.episodes = episodes


def test_baseline_learns_the_cue_and_the_threshold_trades_earliness_for_errors():
    train_eps, train_lat = _cue_episodes(60, seed=0)
    test_eps, test_lat = _cue_episodes(40, seed=1)
    cfg = BaselineConfig(updates=200, n_heads=3, n_samples=8, dense=16)
    net, losses = train_baseline("both", train_lat, [e.bt for e in train_eps], train_eps, cfg,
                                 hidden=16, seed=0)
    # From log 5 (uniform) towards the floor: the 4 pre-cue steps stay a 4-way guess (0.4 log 4).
    assert np.mean(losses[-20:]) < 0.6 * np.mean(losses[:20])
    pred = predict_episodes(net, test_lat, [e.bt for e in test_eps], 8, seed=0)
    # Before the cue the classes are a coin toss: more uncertain than after it.
    before = np.mean([u[:3].mean() for u in pred.uncertainty])
    after = np.mean([u[5:].mean() for u in pred.uncertainty])
    assert after < before - 0.2
    rows = sweep_thresholds(pred, test_eps, THRESHOLDS)
    acting = [r["acting_rate"] for r in rows]
    assert acting == sorted(acting)  # a higher threshold never acts less often
    best = max(rows, key=lambda r: r["mean_reward_s"])
    oracle = np.mean([e.rewards[0, correct_action(e.kind, e.truth)] for e in test_eps])
    assert best["mean_reward_s"] > 0.4 * oracle  # acts once the cue shows, mostly rightly
    assert best["wrong_action_rate"] < 0.3
    assert rows[0]["acting_rate"] == 0.0 and rows[0]["mean_reward_s"] == 0.0  # never sure
    # Some threshold acts in half the episodes and never wrongly: the cue was learnt.
    assert any(r["acting_rate"] >= 0.5 and r["wrong_action_rate"] == 0 for r in rows)
    # The most permissive threshold acts at once, before the cue: a guess among 4 items.
    assert rows[-1]["wrong_action_rate"] > 0.5 > best["wrong_action_rate"]

    # The episode policy for hrc_sim.evaluate reproduces the sweep exactly.
    th = best["threshold"]
    policy = BaselinePolicy(net, th, _Env(test_eps), test_lat, n_samples=8, seed=0)
    ev = evaluate_episodes(_Env(test_eps), policy, np.arange(len(test_eps)))
    assert ev["mean_reward_s"] == pytest.approx(best["mean_reward_s"], abs=1e-9)


def test_threshold_choice():
    probs = np.array([[0, .5, .5, 0, 0, 0], [0, .1, .8, .1, 0, 0], [0, 0, 0, 0, 0, 1.]])
    u = np.array([0.9, 0.4, 0.1])
    assert threshold_choice(probs, u, 0.5) == (1, 2)
    assert threshold_choice(probs, u, 0.05) == (2, WAIT)
    assert threshold_choice(probs, u, 0.95) == (0, 1)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    from hrc_sim.app.train import TrainConfig, train
    from hrc_sim.human.mocap import default_dataset
    from hrc_sim.human.mocap.generator import GeneratorConfig

    data = default_dataset(sessions=8, seed=0, cache_dir=tmp_path_factory.mktemp("data"),
                           config=GeneratorConfig(second_box_prob=0.0, max_bubbles=1,
                                                  bubble_prob=0.3), workers=1)
    out = tmp_path_factory.mktemp("runs") / "tiny"
    train(TrainConfig(out=out, data=data, reward="fixed", iterations=2, updates_per_iteration=3,
                      batch_size=16, episodes_per_iteration=8, vae_epochs=1, vae_windows=64,
                      latent_dim=4, lstm_hidden=8, curve_episodes=4, threads=1,
                      progress=False, aux_weight=1.0))
    return out


def test_run_baselines_on_a_tiny_training_run(tiny_run):
    from hrc_sim.agents import AuxBetaVAE, load_vae

    assert isinstance(load_vae(str(tiny_run / "vae.pt")), AuxBetaVAE)  # Fig. 5's encoder
    cfg = BaselineConfig(methods=("bootstrap", "dropout"), updates=15, n_samples=3, dense=8,
                         thresholds=(0.1, 0.5, 0.9))
    res = run_baselines(tiny_run, cfg)
    saved = json.loads((tiny_run / "baselines.json").read_text())
    assert saved["methods"].keys() == {"bootstrap", "dropout"}
    metrics = json.loads((tiny_run / "metrics.json").read_text())
    # RL scored on the same latents and episodes as in training's own held-out evaluation.
    assert res["rl"]["mean_reward_s"] == pytest.approx(metrics["heldout_mean_reward_s"], abs=1e-6)
    for m in saved["methods"].values():
        assert [r["threshold"] for r in m["thresholds"]] == [0.1, 0.5, 0.9]
        assert m["best"]["mean_reward_s"] == max(r["mean_reward_s"] for r in m["thresholds"])
        assert m["margin_rl_minus_best"]["mean_s"] == pytest.approx(
            res["rl"]["mean_reward_s"] - m["best"]["mean_reward_s"], abs=1e-6)
        assert 0 <= m["best"]["wrong_action_rate"] <= m["best"]["acting_rate"] <= 1
    assert saved["frozen_encoder"] is True


def test_bad_runs_and_settings_give_one_line_errors(tmp_path, capsys):
    assert main([str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {tmp_path}: not a finished training run") and "\n" not in err
    with pytest.raises(ValueError, match="methods must be among"):
        BaselineConfig(methods=("ensemble",)).validate()

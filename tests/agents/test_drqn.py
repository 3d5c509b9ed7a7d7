"""The DRQN agent of ``hrc_sim.agents.drqn``: it learns tiny cue tasks, seeded and incrementally."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_sim.agents import (
    DRQNAgent,
    DRQNConfig,
    EpisodeReplay,
    EpsilonSchedule,
    ShapeError,
    fit_iteration,
)
from tests.agents.agent_data import BT, CAP, CUE, DT, LAT, T, cue_episode, train_cue_agent

torch.set_num_threads(1)


def test_epsilon_schedules():
    lin = EpsilonSchedule(1.0, 0.1, duration=10, kind="linear")
    assert [lin(0), lin(5), lin(10), lin(99)] == pytest.approx([1.0, 0.55, 0.1, 0.1])
    exp = EpsilonSchedule(1.0, 0.01, duration=10, kind="exponential")
    assert [exp(0), exp(5), exp(10), exp(50)] == pytest.approx([1.0, 0.1, 0.01, 0.01])
    with pytest.raises(ValueError):
        EpsilonSchedule(1.0, 0.0, 10, kind="exponential")


def test_drqn_learns_to_act_on_the_cue():
    agent, _ = train_cue_agent(seed=0, iters=25)  # 300 updates
    assert agent.n_updates == 300
    rng = np.random.default_rng(99)
    greedy = [cue_episode(agent, rng, 0.0)[-1] for _ in range(200)]
    optimal = min((T - CUE) * DT, CAP)  # 3.0 s: act right at the cue; always-wait earns 0
    assert np.mean(greedy) > 0.6 * optimal
    assert np.mean(np.array(greedy) < 0) < 0.1  # rarely wrong


def test_same_seed_gives_bit_identical_training():
    a, la = train_cue_agent(seed=1, iters=3)
    b, lb = train_cue_agent(seed=1, iters=3)
    assert la == lb
    for (ka, va), (kb, vb) in zip(a.online.state_dict().items(), b.online.state_dict().items(),
                                  strict=True):
        assert ka == kb and torch.equal(va, vb)


def test_act_keeps_lstm_state_incrementally():
    agent = DRQNAgent(DRQNConfig(latent_dim=3, bt_dim=2, n_actions=4), seed=0)
    lat = np.random.default_rng(0).normal(size=(6, 3)).astype(np.float32)
    bt = np.ones(2, np.float32)
    agent.reset()
    step_q = [agent.q_values(lat[: t + 1], bt) for t in range(6)]
    full, _ = agent.online(torch.from_numpy(np.c_[lat, np.ones((6, 2), np.float32)])[None])
    np.testing.assert_allclose(np.stack(step_q), full[0].detach().numpy(), atol=1e-6)
    with pytest.raises(ShapeError, match="reset"):
        agent.q_values(lat[:2], bt)


# The box phase in small: a long phase whose right item (1 or 2) shows in latent[0] only over
# its last third; before that item 2 is right 60% of the time, so acting blind looks good to a
# net that never learns what waiting is worth. Acting at step t earns +-3 while t_b > 1 s.
LT, LCUE, LDT = 24, 16, 0.25


def _late_cue_table(rng) -> tuple[np.ndarray, np.ndarray, int]:
    right = 2 if rng.random() < 0.6 else 1
    lat = rng.normal(0, 0.1, (LT, LAT)).astype(np.float32)
    lat[LCUE:, 0] += 1.0 if right == 1 else -1.0
    t_b = (LT - np.arange(LT)) * LDT
    gain = 3.0 - np.maximum(1.0 - t_b, 0.0)
    table = np.zeros((LT, 3), np.float32)
    table[:, right] = gain
    table[:, 3 - right] = -3.0
    return lat, table, right


def _late_cue_agent(all_actions: bool, seed: int = 0):
    from hrc_sim.app.pipeline import epsilon_greedy_walk

    rng = np.random.default_rng(seed)
    agent = DRQNAgent(DRQNConfig(latent_dim=LAT, bt_dim=BT, n_actions=3, hidden=16, dense=16,
                                 lr=3e-3, all_actions=all_actions), seed=seed)
    rep = EpisodeReplay(LAT, BT)
    bt = np.array([1.0, 0.0], np.float32)
    sched = EpsilonSchedule(1.0, 0.05, duration=12)
    for it in range(30):
        for _ in range(16):
            lat, table, _ = _late_cue_table(rng)
            agent.reset()
            q = np.stack([agent.q_values(lat[: t + 1], bt) for t in range(LT)])
            i, a = epsilon_greedy_walk(q, sched(it), rng, explore_act=0.1)
            acts = np.zeros(i + 1, np.int64)
            acts[i] = a
            rew = np.zeros(i + 1, np.float32)
            rew[i] = table[i, a]
            rep.add_episode(lat[: i + 1], bt, acts, rew,
                            table=table[: i + 1] if all_actions else None,
                            at_event=i == LT - 1)
        fit_iteration(agent, rep, updates=10, batch_size=64, rng=rng, sync_every=5)
    return agent


def test_all_action_targets_learn_to_wait_for_a_late_cue():
    from hrc_sim.app.pipeline import greedy_choice

    # same seed and budget with only the taken action trained: +1.83 (measured), i.e. this
    # catches a regression of the all-action path, not only a broken learner
    agent = _late_cue_agent(all_actions=True, seed=1)
    rng = np.random.default_rng(7)
    got, when = [], []
    for _ in range(100):
        lat, table, _ = _late_cue_table(rng)
        agent.reset()
        q = np.stack([agent.q_values(lat[: t + 1], np.array([1.0, 0.0])) for t in range(LT)])
        i, a = greedy_choice(q)
        got.append(table[i, a])
        when.append(i)
    # the optimum: wait for the cue (step 16), then act right: +3; acting blind earns ~+0.6
    assert np.mean(got) > 2.7
    assert np.median(when) >= LCUE


def test_the_default_tree_state_size_is_the_behavior_trees():
    from py_trees.common import Status

    from hrc_sim.work.behavior import BT_DIM, bt_state

    assert DRQNConfig().bt_dim == BT_DIM  # agents may not import it: the default is kept equal
    agent = DRQNAgent(DRQNConfig(latent_dim=3), seed=0)
    q = agent.q_values(np.zeros((1, 3), np.float32), bt_state("box", 1, "L", Status.RUNNING))
    assert q.shape == (DRQNConfig().n_actions,) and np.isfinite(q).all()

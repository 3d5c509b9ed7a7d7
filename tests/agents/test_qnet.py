"""The eq. 2 targets and losses of ``hrc_sim.agents.qnet``, by hand on constant Q-nets."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_sim.agents import DRQNAgent, DRQNConfig, EpisodeReplay, ShapeError, dqn_targets
from hrc_sim.agents.qnet import all_action_targets
from tests.agents.agent_data import constant_net

torch.set_num_threads(1)


def test_q_targets_and_loss_match_eq2_by_hand():
    gamma = 0.9
    agent = DRQNAgent(DRQNConfig(latent_dim=2, bt_dim=1, n_actions=3, hidden=4, dense=4,
                                 gamma=gamma))
    constant_net(agent.target, [1.0, 5.0, 2.0])   # max_a' Q_target = 5 everywhere
    constant_net(agent.online, [0.5, 1.0, 1.5])
    rep = EpisodeReplay(2, 1)
    rep.add_episode(np.zeros((3, 2)), np.zeros((3, 1)), [0, 0, 2], [0.0, 0.0, 2.0])
    rep.add_episode(np.ones((2, 2)), np.ones((2, 1)), [0, 1], [0.0, -1.0])
    batch = rep._batch(np.array([0, 1]))
    target_q, _ = agent.target(batch.obs)
    y = dqn_targets(target_q, batch.rewards, batch.dones, gamma)
    expected = torch.tensor([[gamma * 5, gamma * 5, 2.0], [gamma * 5, -1.0, 0.0]])
    torch.testing.assert_close(y * batch.mask, expected * batch.mask)
    # online Q(a_t): [0.5, 0.5, 1.5] and [0.5, 1.0]; mean squared error over the 5 valid steps
    g5 = gamma * 5
    errs = [(0.5 - g5) ** 2, (0.5 - g5) ** 2, (1.5 - 2.0) ** 2, (0.5 - g5) ** 2, (1.0 + 1.0) ** 2]
    assert agent.loss(batch).item() == pytest.approx(np.mean(errs), rel=1e-6)


def test_double_dqn_targets_value_the_online_choice_with_the_target_net():
    gamma = 0.9
    # target values [1, 5, 2]; the online net prefers action 2, so Double DQN bootstraps from
    # Q_target(., 2) = 2 where eq. 2 takes the max, 5.
    target_q = torch.tensor([[[1.0, 5.0, 2.0]] * 3])
    online_q = torch.tensor([[[0.5, 1.0, 1.5]] * 3])
    rewards = torch.tensor([[0.0, 0.0, 3.0]])
    dones = torch.tensor([[0.0, 0.0, 1.0]])
    plain = dqn_targets(target_q, rewards, dones, gamma)
    double = dqn_targets(target_q, rewards, dones, gamma, online_q)
    torch.testing.assert_close(plain, torch.tensor([[gamma * 5, gamma * 5, 3.0]]))
    torch.testing.assert_close(double, torch.tensor([[gamma * 2, gamma * 2, 3.0]]))
    agent = DRQNAgent(DRQNConfig(latent_dim=2, bt_dim=1, n_actions=3, hidden=4, dense=4,
                                 gamma=gamma, double=True))
    constant_net(agent.target, [1.0, 5.0, 2.0])
    constant_net(agent.online, [0.5, 1.0, 1.5])
    rep = EpisodeReplay(2, 1)
    rep.add_episode(np.zeros((2, 2)), np.zeros((2, 1)), [0, 1], [0.0, -1.0])
    # online Q(a_t) = [0.5, 1.0]; targets [gamma * 2, -1]
    errs = [(0.5 - gamma * 2) ** 2, (1.0 + 1.0) ** 2]
    assert agent.loss(rep._batch(np.array([0]))).item() == pytest.approx(np.mean(errs), rel=1e-6)


def test_all_action_targets_train_every_action_on_its_tabled_outcome():
    gamma = 0.9
    agent = DRQNAgent(DRQNConfig(latent_dim=2, bt_dim=1, n_actions=3, hidden=4, dense=4,
                                 gamma=gamma, all_actions=True))
    constant_net(agent.target, [1.0, 5.0, 2.0])   # max_a' Q_target = 5 everywhere
    constant_net(agent.online, [0.5, 1.0, 1.5])
    rep = EpisodeReplay(2, 1)
    # episode 0 acted at its last stored step (no next observation: wait there is not trained);
    # episode 1 waited through its last decision (the event: wait is terminal, 0)
    rep.add_episode(np.zeros((2, 2)), np.zeros((2, 1)), [0, 2], [0.0, 2.0],
                    table=[[0.0, -3.0, 1.0], [0.0, -3.0, 2.0]])
    rep.add_episode(np.ones((2, 2)), np.ones((2, 1)), [0, 0], [0.0, 0.0],
                    table=[[0.0, 4.0, -1.0], [0.0, 4.0, -2.0]], at_event=True)
    batch = rep._batch(np.array([0, 1]))
    g5 = gamma * 5
    want_y = torch.tensor([[[g5, -3.0, 1.0], [0.0, -3.0, 2.0]],
                           [[g5, 4.0, -1.0], [0.0, 4.0, -2.0]]])
    want_m = torch.tensor([[[1.0, 1, 1], [0, 1, 1]], [[1, 1, 1], [1, 1, 1]]])
    torch.testing.assert_close(batch.action_mask, want_m)
    target_q, _ = agent.target(batch.obs)
    y = all_action_targets(target_q, batch.table, batch.wait_terminal, gamma)
    torch.testing.assert_close(y * want_m, want_y * want_m)
    q = torch.tensor([0.5, 1.0, 1.5])
    errs = ((q - want_y).pow(2) * want_m).sum() / want_m.sum()
    assert agent.loss(batch).item() == pytest.approx(errs.item(), rel=1e-6)
    # the replay keeps the tables through a checkpoint, and refuses a mix
    back = EpisodeReplay.from_state_dict(rep.state_dict())
    torch.testing.assert_close(back._batch(np.array([0, 1])).table, batch.table)
    assert back._at_event == [False, True]
    with pytest.raises(ShapeError, match="reward table"):
        rep.add_episode(np.zeros((1, 2)), np.zeros((1, 1)), [1], [1.0])
    plain = EpisodeReplay(2, 1)
    plain.add_episode(np.zeros((1, 2)), np.zeros((1, 1)), [1], [1.0])
    with pytest.raises(ShapeError, match="reward tables"):
        agent.loss(plain._batch(np.array([0])))

"""Tests of the learning components in ``agents``: real (tiny) networks and training runs."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_sim.agents import (
    AuxBetaVAE,
    BetaVAE,
    CheckpointError,
    ClassifierConfig,
    DRQNAgent,
    DRQNConfig,
    EpisodeReplay,
    EpsilonSchedule,
    GraphError,
    LabelledEpisodes,
    ShapeError,
    STGCNBlock,
    SupervisedPolicyNet,
    UncertaintyPolicy,
    VAEConfig,
    VAETrainConfig,
    dqn_targets,
    encode_windows,
    fit_classifier,
    fit_iteration,
    load_vae,
    predict_with_uncertainty,
    pretrain_vae,
    spatial_adjacency,
    window_from_frames,
)
from hrc_sim.agents.drqn import all_action_targets
from hrc_sim.agents.graph import normalized_graph

torch.set_num_threads(1)

# A 21-joint tree shaped like a Rokoko-style skeleton (hips = 0): spine/head, two arms, two legs.
SKELETON = (-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19)
TINY = (-1, 0, 1, 0, 3)  # 5 joints: hips, two 2-bone limbs
TINY_CFG = dict(parents=TINY, center=0, window=25, latent_dim=4, channels=(8, 8, 8, 8))


def synthetic_windows(m: int, parents=TINY, seed: int = 0) -> np.ndarray:
    """Smooth motions: each joint oscillates around a rest pose with a per-window phase."""
    rng = np.random.default_rng(seed)
    j = len(parents)
    rest = rng.normal(0, 0.3, (3, 1, j))
    t = np.linspace(0, 1, 25)[None, :, None]
    phase = rng.uniform(0, 2 * np.pi, (m, 1, 1, 1))
    amp = rng.uniform(0.05, 0.2, (m, 3, 1, j))
    x = rest[None] + amp * np.sin(2 * np.pi * t[None] + phase)
    return x.astype(np.float32)


# -- graph --------------------------------------------------------------------------------------
def test_adjacency_partitions_of_a_three_joint_chain():
    a = spatial_adjacency([-1, 0, 1], center=0)  # 0 - 1 - 2, distances 0, 1, 2
    assert a.shape == (3, 3, 3) and a.dtype == np.float32
    np.testing.assert_allclose(a[0], np.diag([1 / 2, 1 / 3, 1 / 2]), rtol=1e-6)
    # centripetal: out joint i gathers from its neighbour nearer the centre
    np.testing.assert_allclose(a[1], [[0, 0, 0], [1 / 3, 0, 0], [0, 1 / 2, 0]], rtol=1e-6)
    # centrifugal: from the neighbour farther from the centre
    np.testing.assert_allclose(a[2], [[0, 1 / 2, 0], [0, 0, 1 / 3], [0, 0, 0]], rtol=1e-6)
    np.testing.assert_allclose(a.sum(0).sum(1), 1.0, rtol=1e-6)  # rows of the sum sum to 1

    mid = spatial_adjacency([-1, 0, 1], center=1)  # distances 1, 0, 1
    np.testing.assert_allclose(mid[1], [[0, 1 / 2, 0], [0, 0, 0], [0, 1 / 2, 0]], rtol=1e-6)
    np.testing.assert_allclose(mid[2], [[0, 0, 0], [1 / 3, 0, 1 / 3], [0, 0, 0]], rtol=1e-6)

    sym = spatial_adjacency([-1, 0, 1], center=0, normalization="symmetric")
    np.testing.assert_allclose(sym.sum(0), normalized_graph([-1, 0, 1], "symmetric"), rtol=1e-6)
    assert sym[1, 1, 0] == pytest.approx(1 / np.sqrt(3 * 2))  # 1 / sqrt(d_1 d_0)


def test_adjacency_of_the_skeleton_is_a_consistent_partition():
    a = spatial_adjacency(SKELETON, center=0)
    ahat = normalized_graph(SKELETON)
    np.testing.assert_allclose(a.sum(0), ahat, rtol=1e-6)
    assert np.count_nonzero(a[0]) == len(SKELETON)  # a tree: only self loops are "root"
    # every bone is centripetal one way and centrifugal the other; partitions never overlap
    np.testing.assert_array_equal(a[1] > 0, (a[2] > 0).T)
    assert np.all((a > 0).sum(0) == (ahat > 0))
    assert np.count_nonzero(a[1]) == len(SKELETON) - 1  # one parent per non-root joint


@pytest.mark.parametrize("parents, msg", [
    ([-1, 2, 1], "cycle"), ([-1, -1, 0], "exactly one root"), ([-1, 5], "not a valid parent"),
])
def test_bad_skeletons_give_a_clear_error(parents, msg):
    with pytest.raises(GraphError, match=msg):
        spatial_adjacency(parents, center=0)
    with pytest.raises(GraphError, match="out of range"):
        spatial_adjacency([-1, 0], center=7)


# -- ST-GCN / VAE -------------------------------------------------------------------------------
def test_stgcn_shapes_are_generic_in_joints_and_strides():
    adj = torch.from_numpy(spatial_adjacency(SKELETON, 0))
    blk = STGCNBlock(3, 16, adj, temporal_kernel=3, stride=2)
    assert blk(torch.randn(2, 3, 25, 21)).shape == (2, 16, 13, 21)
    for parents in (SKELETON, TINY):
        vae = BetaVAE(VAEConfig(parents=parents, center=0, latent_dim=7)).eval()
        x = torch.randn(3, 3, 25, len(parents))
        mu, logvar = vae.encode(x)
        assert mu.shape == logvar.shape == (3, 7)
        assert vae.decode(mu).shape == x.shape
    vae = BetaVAE(VAEConfig(**{**TINY_CFG, "strides": (2, 2, 2, 1)}))
    assert vae.decode(torch.zeros(1, 4)).shape == (1, 3, 25, 5)
    with pytest.raises(ShapeError, match=r"windows must be \(B, 3, 25, 5\)"):
        vae.encode(torch.zeros(2, 3, 24, 5))


def test_window_from_frames_layout_and_centering():
    frames = np.arange(25 * 5 * 3, dtype=np.float32).reshape(25, 5, 3)
    w = window_from_frames(frames)
    assert w.shape == (3, 25, 5) and w[2, 4, 1] == frames[4, 1, 2]
    c = window_from_frames(frames, center=0)
    assert c[0, 0, 0] == 0 and c[1, 0, 0] == 0 and c[2, 0, 0] == frames[0, 0, 2]


def test_vae_adam_steps_lower_the_loss_on_a_fixed_batch():
    torch.manual_seed(0)
    x = torch.from_numpy(synthetic_windows(32))
    vae = BetaVAE(VAEConfig(**TINY_CFG), seed=0)
    vae.set_normalization(x)
    opt = torch.optim.Adam(vae.parameters(), lr=3e-3)

    def fixed_noise_loss() -> float:
        return vae.loss(x, torch.Generator().manual_seed(123))[0].item()

    before = fixed_noise_loss()
    gen = torch.Generator().manual_seed(0)
    losses = []
    for _ in range(12):
        total, recon, kl = vae.loss(x, gen)
        assert total.item() == pytest.approx(recon.item() + vae.cfg.beta * kl.item(), rel=1e-5)
        opt.zero_grad()
        total.backward()
        opt.step()
        losses.append(total.item())
    assert np.mean(losses[-4:]) < 0.8 * np.mean(losses[:4])
    assert fixed_noise_loss() < 0.8 * before


def test_pretrain_and_encode_are_seeded_and_batch_invariant():
    w = synthetic_windows(40)
    tc = VAETrainConfig(epochs=1, batch_size=16)
    a = pretrain_vae(w, VAEConfig(**TINY_CFG), tc, seed=3, progress=False)
    b = pretrain_vae(w, VAEConfig(**TINY_CFG), tc, seed=3, progress=False)
    c = pretrain_vae(w, VAEConfig(**TINY_CFG), tc, seed=4, progress=False)
    za, zb, zc = (encode_windows(v, w) for v in (a, b, c))
    assert za.shape == (40, 4) and za.dtype == np.float32
    np.testing.assert_array_equal(za, zb)  # same seed: bit-identical
    assert not np.allclose(za, zc)
    np.testing.assert_allclose(encode_windows(a, w, batch_size=7), za, atol=1e-5)


def test_aux_vae_learns_the_activity_labels():
    w = synthetic_windows(64)
    labels = (w[:, 0, 0, 1] > np.median(w[:, 0, 0, 1])).astype(np.int64)  # a readable class
    labels[::8] = -1  # some windows unlabelled
    tc = VAETrainConfig(epochs=0, aux_weight=5.0)
    vae = pretrain_vae(w, VAEConfig(**TINY_CFG), tc, labels=labels, progress=False)
    assert isinstance(vae, AuxBetaVAE) and vae.n_classes == 2
    x, y = torch.from_numpy(w), torch.from_numpy(labels)
    opt = torch.optim.Adam(vae.parameters(), lr=3e-3)
    vae.train()
    aux_first = None
    for _ in range(25):
        total, recon, kl, aux = vae.loss_with_labels(x, y, torch.Generator().manual_seed(0))
        assert total.item() == pytest.approx(recon.item() + kl.item() + 5.0 * aux.item(),
                                             rel=1e-4)
        aux_first = aux.item() if aux_first is None else aux_first
        opt.zero_grad()
        total.backward()
        opt.step()
    assert aux.item() < 0.5 * aux_first
    with pytest.raises(ShapeError, match="needs labels"):
        pretrain_vae(w, VAEConfig(**TINY_CFG), tc, progress=False)


# -- DQN ----------------------------------------------------------------------------------------
def _constant_net(net: torch.nn.Module, values) -> None:
    """Make a Q-net output ``values`` everywhere: zero all weights, set the last bias."""
    with torch.no_grad():
        for p in net.parameters():
            p.zero_()
        net.head[-1].bias.copy_(torch.tensor(values))


def test_q_targets_and_loss_match_eq2_by_hand():
    gamma = 0.9
    agent = DRQNAgent(DRQNConfig(latent_dim=2, bt_dim=1, n_actions=3, hidden=4, dense=4,
                                 gamma=gamma))
    _constant_net(agent.target, [1.0, 5.0, 2.0])   # max_a' Q_target = 5 everywhere
    _constant_net(agent.online, [0.5, 1.0, 1.5])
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
    _constant_net(agent.target, [1.0, 5.0, 2.0])
    _constant_net(agent.online, [0.5, 1.0, 1.5])
    rep = EpisodeReplay(2, 1)
    rep.add_episode(np.zeros((2, 2)), np.zeros((2, 1)), [0, 1], [0.0, -1.0])
    # online Q(a_t) = [0.5, 1.0]; targets [gamma * 2, -1]
    errs = [(0.5 - gamma * 2) ** 2, (1.0 + 1.0) ** 2]
    assert agent.loss(rep._batch(np.array([0]))).item() == pytest.approx(np.mean(errs), rel=1e-6)


def test_fit_iteration_syncs_the_target_every_k_updates():
    agent = DRQNAgent(DRQNConfig(latent_dim=2, bt_dim=1, n_actions=3, hidden=4, dense=4))
    rep = EpisodeReplay(2, 1)
    rep.add_episode(np.zeros((3, 2)), np.zeros((3, 1)), [0, 0, 2], [0.0, 0.0, 2.0])
    syncs = []
    original = agent.sync_target
    agent.sync_target = lambda: (syncs.append(agent.n_updates), original())[1]
    fit_iteration(agent, rep, updates=10, batch_size=4, sync_every=4)
    assert syncs == [0, 4, 8]
    syncs.clear()
    fit_iteration(agent, rep, updates=10, batch_size=4)
    assert syncs == [10]
    # the target holds the parameters the iteration started from, not the updated ones
    pairs = zip(agent.online.state_dict().values(), agent.target.state_dict().values(),
                strict=True)
    assert not all(torch.equal(a, b) for a, b in pairs)


def test_replay_samples_whole_episodes_with_correct_masks():
    rep = EpisodeReplay(latent_dim=2, bt_dim=1, capacity_steps=1000)
    lengths = [3, 7, 1, 5, 4, 6]
    for e, n in enumerate(lengths):
        lat = np.stack([np.full(n, e), np.arange(n)], axis=1)
        rew = np.zeros(n)
        rew[-1] = e
        rep.add_episode(lat, np.full((n, 1), 0.5), np.ones(n), rew, terminal=e != 3)
    assert len(rep) == 6 and rep.n_steps == sum(lengths)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(30):
        b = rep.sample(rng, batch_steps=10)
        ids = b.obs[:, 0, 0].long().tolist()
        assert len(set(ids)) == len(ids)  # without replacement within a batch
        real = [lengths[i] for i in ids]
        assert sum(real) >= 10 and sum(real[:-1]) < 10  # stop as soon as 128-style quota is met
        for row, e in enumerate(ids):
            n = lengths[e]
            np.testing.assert_array_equal(b.obs[row, :n, 0].numpy(), e)  # one episode per row
            np.testing.assert_array_equal(b.obs[row, :n, 1].numpy(), np.arange(n))  # from t=0
            assert b.obs[row, n:].abs().sum() == 0
            want_mask = np.r_[np.ones(n), np.zeros(b.obs.shape[1] - n)]
            if e == 3:  # truncated: last step cannot bootstrap and is left out
                want_mask[n - 1] = 0
            np.testing.assert_array_equal(b.mask[row].numpy(), want_mask)
            assert b.dones[row].sum() == (0 if e == 3 else 1)
            assert b.rewards[row, n - 1] == e and b.rewards[row].sum() == e
        seen.update(ids)
    assert seen == set(range(6))
    back = EpisodeReplay.from_state_dict(rep.state_dict())
    b1, b2 = rep.sample(np.random.default_rng(5), 12), back.sample(np.random.default_rng(5), 12)
    for f in ("obs", "actions", "rewards", "dones", "mask"):
        torch.testing.assert_close(getattr(b1, f), getattr(b2, f))
    small = EpisodeReplay(2, 1, capacity_steps=10)
    for n in (4, 4, 4):
        small.add_episode(np.zeros((n, 2)), np.zeros(1), np.zeros(n), np.zeros(n))
    assert len(small) == 2 and small.n_steps == 8  # oldest episode evicted


def test_epsilon_schedules():
    lin = EpsilonSchedule(1.0, 0.1, duration=10, kind="linear")
    assert [lin(0), lin(5), lin(10), lin(99)] == pytest.approx([1.0, 0.55, 0.1, 0.1])
    exp = EpsilonSchedule(1.0, 0.01, duration=10, kind="exponential")
    assert [exp(0), exp(5), exp(10), exp(50)] == pytest.approx([1.0, 0.1, 0.01, 0.01])
    with pytest.raises(ValueError):
        EpsilonSchedule(1.0, 0.0, 10, kind="exponential")


# A tiny POMDP: the right action (1 or 2) is revealed by latent[0] from step CUE on; acting at
# step t earns +-min(t_b, CAP) with t_b = (T - t) * DT; waiting to the end earns 0.
T, CUE, CAP, DT, LAT, BT = 8, 2, 4.0, 0.5, 4, 2


def _cue_episode(agent, rng, eps):
    right = int(rng.integers(1, 3))
    lat = rng.normal(0, 0.1, (T, LAT)).astype(np.float32)
    lat[CUE:, 0] += 1.0 if right == 1 else -1.0
    bt = np.array([1.0, 0.0], np.float32)
    agent.reset()
    acts, r = [], 0.0
    for t in range(T):
        a = agent.act(lat[: t + 1], bt, eps, rng)
        acts.append(a)
        if a != 0:
            r = min((T - t) * DT, CAP) * (1 if a == right else -1)
            break
    rew = np.zeros(len(acts), np.float32)
    rew[-1] = r
    return lat[: len(acts)], bt, np.array(acts), rew, r


def _train_cue_agent(seed: int, iters: int):
    rng = np.random.default_rng(seed)
    agent = DRQNAgent(DRQNConfig(latent_dim=LAT, bt_dim=BT, n_actions=3, hidden=16, dense=16,
                                 lr=3e-3), seed=seed)
    rep = EpisodeReplay(LAT, BT)
    sched = EpsilonSchedule(1.0, 0.05, duration=0.6 * iters)
    losses = []
    for it in range(iters):
        for _ in range(16):
            rep.add_episode(*_cue_episode(agent, rng, sched(it))[:4])
        losses.append(fit_iteration(agent, rep, updates=12, batch_size=64, rng=rng))
    return agent, losses


def test_drqn_learns_to_act_on_the_cue():
    agent, _ = _train_cue_agent(seed=0, iters=25)  # 300 updates
    assert agent.n_updates == 300
    rng = np.random.default_rng(99)
    greedy = [_cue_episode(agent, rng, 0.0)[-1] for _ in range(200)]
    optimal = min((T - CUE) * DT, CAP)  # 3.0 s: act right at the cue; always-wait earns 0
    assert np.mean(greedy) > 0.6 * optimal
    assert np.mean(np.array(greedy) < 0) < 0.1  # rarely wrong


def test_same_seed_gives_bit_identical_training():
    a, la = _train_cue_agent(seed=1, iters=3)
    b, lb = _train_cue_agent(seed=1, iters=3)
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


def test_checkpoints_round_trip_with_weights_only(tmp_path):
    agent, _ = _train_cue_agent(seed=2, iters=2)
    agent.save(tmp_path / "q.pt")
    raw = torch.load(tmp_path / "q.pt", weights_only=True)
    assert raw["kind"] == "DRQNAgent" and raw["n_updates"] == agent.n_updates
    back = DRQNAgent.load(tmp_path / "q.pt")
    lat, bt = np.ones((3, LAT), np.float32), np.zeros(BT, np.float32)
    agent.reset()
    np.testing.assert_array_equal(agent.q_values(lat, bt), back.q_values(lat, bt))
    assert back.rng.random() == agent.rng.random()  # sampling RNG resumes where it was
    for (k, va), vb in zip(agent.optimizer.state_dict()["state"].items(),
                           back.optimizer.state_dict()["state"].values(), strict=True):
        assert torch.equal(va["exp_avg"], vb["exp_avg"]), k
    assert len(EpisodeReplay.from_state_dict(EpisodeReplay(LAT, BT).state_dict())) == 0

    vae = pretrain_vae(synthetic_windows(16), VAEConfig(**TINY_CFG),
                       VAETrainConfig(epochs=1, batch_size=8), progress=False)
    vae.save(tmp_path / "vae.pt")
    w = torch.from_numpy(synthetic_windows(4, seed=1))
    torch.testing.assert_close(load_vae(tmp_path / "vae.pt").encode(w)[0], vae.encode(w)[0])
    aux = AuxBetaVAE(VAEConfig(**TINY_CFG), n_classes=3).eval()
    aux.save(tmp_path / "aux.pt")
    aux2 = load_vae(tmp_path / "aux.pt")
    assert isinstance(aux2, AuxBetaVAE)
    torch.testing.assert_close(aux2.eval().classify(w), aux.classify(w))

    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="bad.pt: not a readable checkpoint") as err:
        DRQNAgent.load(tmp_path / "bad.pt")
    assert "\n" not in str(err.value)
    with pytest.raises(CheckpointError, match="expected 'DRQNAgent'"):
        DRQNAgent.load(tmp_path / "vae.pt")


# -- supervised baselines -----------------------------------------------------------------------
def test_bootstrap_dropout_uncertainty_is_higher_on_ambiguous_inputs(tmp_path):
    """Clear inputs (latent[0] = +-1) always carry their label; ambiguous ones (latent[0] = 0)
    carry a random one. The combined baseline must be confident only on the clear ones."""
    rng = np.random.default_rng(0)
    cfg = ClassifierConfig.for_method("both", n_heads=4, dropout=0.2, latent_dim=3, bt_dim=1,
                                      n_actions=3, hidden=16, dense=16)
    assert cfg.method == "both"
    net = SupervisedPolicyNet(cfg, seed=0)
    data = LabelledEpisodes(3, 1, n_heads=cfg.n_heads, rng=rng)

    def episode(kind: str):
        lat = rng.normal(0, 0.05, (5, 3)).astype(np.float32)
        if kind == "ambiguous":
            label = int(rng.integers(1, 3))
        else:
            label = int(rng.integers(1, 3))
            lat[:, 0] += 1.0 if label == 1 else -1.0
        return lat, label

    for i in range(200):
        lat, label = episode("ambiguous" if i % 2 else "clear")
        data.add_episode(lat, np.zeros(1), label)
    losses = fit_classifier(net, data, updates=150, batch_size=64, lr=5e-3, seed=0)
    assert np.mean(losses[-20:]) < np.mean(losses[:20])

    gen = torch.Generator().manual_seed(0)
    clear = np.stack([episode("clear")[0] for _ in range(20)])
    amb = np.stack([episode("ambiguous")[0] for _ in range(20)])
    zeros = np.zeros((20, 5, 1), np.float32)
    p_clear, u_clear = predict_with_uncertainty(net, clear, zeros, 16, generator=gen)
    _, u_amb = predict_with_uncertainty(net, amb, zeros, 16, generator=gen)
    assert p_clear.shape == (20, 5, 3) and np.all(p_clear[..., 0] == 0)  # wait: never a class
    np.testing.assert_allclose(p_clear.sum(-1), 1.0, rtol=1e-5)
    assert u_clear.max() <= 1 and u_amb.min() >= 0
    assert u_amb.mean() > 0.8 and u_clear.mean() < 0.3
    _, var_amb = predict_with_uncertainty(net, amb, zeros, 16, "variance", gen)
    _, var_clear = predict_with_uncertainty(net, clear, zeros, 16, "variance", gen)
    assert 0 <= var_clear.mean() < var_amb.mean() <= 1  # the samples disagree more, too

    policy = UncertaintyPolicy(net, threshold=0.5, n_samples=16, seed=0)
    right = 1 if clear[0, 0, 0] > 0 else 2
    policy.reset()
    assert policy.act(clear[0, :3], np.zeros(1)) == right
    policy.reset()
    assert policy.act(amb[0, :3], np.zeros(1)) == 0  # too uncertain: wait

    net.save(tmp_path / "clf.pt")
    back = SupervisedPolicyNet.load(tmp_path / "clf.pt")
    g1, g2 = torch.Generator().manual_seed(7), torch.Generator().manual_seed(7)
    np.testing.assert_array_equal(predict_with_uncertainty(net, amb, zeros, 4, generator=g1)[1],
                                  predict_with_uncertainty(back, amb, zeros, 4, generator=g2)[1])


def test_classifier_methods_and_bootstrap_weights():
    assert ClassifierConfig.for_method("bootstrap").method == "bootstrap"
    assert ClassifierConfig.for_method("dropout").method == "dropout"
    data = LabelledEpisodes(2, 1, n_heads=50, rng=np.random.default_rng(0))
    for _ in range(40):
        data.add_episode(np.zeros((3, 2)), np.zeros(1), 2)
    w = np.stack(data._weights)
    assert w.shape == (40, 50) and abs(w.mean() - 1.0) < 0.1 and (w == 0).mean() > 0.25
    with pytest.raises(ShapeError, match="wait"):
        data.add_episode(np.zeros((3, 2)), np.zeros(1), 0)


def test_all_action_targets_train_every_action_on_its_tabled_outcome():
    gamma = 0.9
    agent = DRQNAgent(DRQNConfig(latent_dim=2, bt_dim=1, n_actions=3, hidden=4, dense=4,
                                 gamma=gamma, all_actions=True))
    _constant_net(agent.target, [1.0, 5.0, 2.0])   # max_a' Q_target = 5 everywhere
    _constant_net(agent.online, [0.5, 1.0, 1.5])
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

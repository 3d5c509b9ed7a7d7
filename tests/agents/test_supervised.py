"""The classifier baselines of ``hrc_sim.agents.supervised``: bootstrap / MC-dropout uncertainty."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_sim.agents import (
    ClassifierConfig,
    LabelledEpisodes,
    ShapeError,
    SupervisedPolicyNet,
    UncertaintyPolicy,
    fit_classifier,
    predict_with_uncertainty,
)

torch.set_num_threads(1)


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


def test_the_default_tree_state_size_is_the_behavior_trees():
    from hrc_sim.work.behavior import BT_DIM

    assert ClassifierConfig().bt_dim == BT_DIM  # agents may not import it: the default is kept
    assert ClassifierConfig.for_method("dropout").bt_dim == BT_DIM

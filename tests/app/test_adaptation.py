"""hrc_sim.app.adaptation on a tiny real training run: the zero-session adaptation is the run
itself, a specialist, the partner's share of the replay, and what holds the training partners'
skill (the anchor, distillation, the guard)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_sim.app.adaptation import AdaptSettings, Split, choices_rl, mixed_steps
from hrc_sim.app.run import load_run_agent

torch.set_num_threads(1)


def _replayed_score(agent, data) -> float:
    """The guard's score: the greedy policy's mean reward on the replayed training episodes."""
    from hrc_sim.envs.evaluation import score_choices

    return score_choices(data.old_replay.eps, choices_rl(agent, data.old_replay))["mean_reward_s"]


def test_zero_sessions_is_the_run_itself(tiny_run):
    """The curve's first point scores the unadapted run on the partner's held-out sessions."""
    from hrc_sim.app.adapt_data import prepare_partner
    from hrc_sim.app.adaptation import adapt_rl
    from hrc_sim.envs.evaluation import score_choices

    st = AdaptSettings(sessions=1, eval_sessions=2, updates=4, batch_size=16, old_episodes=4,
                       old_eval_episodes=4)
    data = prepare_partner(tiny_run, "p6", st)
    assert len(data.adapt) == 1 and {e.session for e in data.adapt[0].eps} == {0}
    assert {e.session for e in data.eval.eps} == {2, 3}  # the partner's last two sessions
    agent = load_run_agent(tiny_run)
    zero = score_choices(data.eval.eps, choices_rl(agent, data.eval))["mean_reward_s"]
    res = adapt_rl(agent, data, st)
    assert res["curve"][0]["partner"]["mean_reward_s"] == pytest.approx(zero, abs=1e-9)
    assert not set(map(id, data.old_eval.eps)) & set(map(id, data.old_replay.eps))


def test_specialist_trains_from_scratch(tiny_run):
    from hrc_sim.app.adapt_data import prepare_partner
    from hrc_sim.app.adaptation import train_specialist

    st = AdaptSettings(sessions=2, eval_sessions=2, batch_size=16, old_episodes=0,
                       old_eval_episodes=2, specialist_updates=30)
    data = prepare_partner(tiny_run, "p6", st)
    res = train_specialist(load_run_agent(tiny_run).cfg, data, st)
    assert res["episodes"] == len(data.eval) and len(res["rewards"]) == len(data.eval)
    assert np.isfinite(res["mean_reward_s"])


def test_partner_share_of_the_replay():
    class E:
        def __init__(self, n):
            self.t_b = np.zeros(n)

    seen, old = Split([E(10)] * 2, [None] * 2), Split([E(30)] * 4, [None] * 4)
    s, o = mixed_steps(seen, old, 0.5)
    assert s == [6, 6] and o == [1] * 4  # 2 x 10 x 6 = 120 steps = the old ones' 120
    assert mixed_steps(seen, old, 1.0) == ([1, 1], [0] * 4)


def test_share_ramp_grows_the_partner_share():
    st = AdaptSettings(partner_share=0.5, share_ramp=4)
    assert [st.share(k) for k in (1, 2, 4, 8)] == [0.125, 0.25, 0.5, 0.5]
    assert AdaptSettings(partner_share=0.5, share_ramp=0).share(1) == 0.5  # the full share at once

    class E:
        def __init__(self, n):
            self.t_b = np.zeros(n)

    seen, old = Split([E(10)] * 2, [None] * 2), Split([E(30)] * 4, [None] * 4)
    assert mixed_steps(seen, old, st.share(1)) == ([1, 1], [1] * 4)  # 20 of 140 steps
    assert mixed_steps(seen, old, st.share(4)) == ([6, 6], [1] * 4)


def test_the_anchor_holds_the_weights_near_the_run(tiny_run):
    """Real updates on the same data and minibatches: an L2 anchor to the unadapted weights
    moves them less; the anchored step's returned loss is the plain eq. 2 loss."""
    from hrc_sim.app.adapt import _moved
    from hrc_sim.app.adapt_data import prepare_partner
    from hrc_sim.app.adaptation import adapt_rl, regularised_update

    st = AdaptSettings(sessions=2, eval_sessions=2, updates=15, batch_size=16, old_episodes=4,
                       old_eval_episodes=4, lr=3e-3, distill=0.0)
    data = prepare_partner(tiny_run, "p6", st)
    moved = {}
    for anchor in (0.0, 1000.0):
        agent = load_run_agent(tiny_run)
        adapt_rl(agent, data, AdaptSettings(**{**st.__dict__, "anchor": anchor}))
        moved[anchor] = _moved(load_run_agent(tiny_run).online, agent.online)
    assert moved[0.0] > 1e-3
    assert moved[1000.0] < 0.5 * moved[0.0]

    from hrc_sim.agents import EpisodeReplay
    from hrc_sim.app.adaptation import fill_replay

    agent = load_run_agent(tiny_run)
    agent.cfg.all_actions = True
    replay = EpisodeReplay(agent.cfg.latent_dim, agent.cfg.bt_dim)
    fill_replay(replay, data.adapt[0], [1] * len(data.adapt[0]))
    batch = replay.sample(np.random.default_rng(0), 16)
    with torch.no_grad():
        plain = float(agent.loss(batch))
    step = regularised_update(agent, anchor=1.0)
    assert step(batch) == pytest.approx(plain, rel=1e-5)
    assert agent.n_updates == load_run_agent(tiny_run).n_updates + 1


def _old_q(agent, split) -> np.ndarray:
    """Every Q-value of the greedy network on the episodes of ``split`` (wait to the event)."""
    from hrc_sim.agents.drqn import make_observations

    out = []
    with torch.no_grad():
        for lat, ep in zip(split.lat, split.eps, strict=True):
            x = torch.from_numpy(make_observations(lat, ep.bt)).unsqueeze(0)
            out.append(agent.online(x)[0][0].numpy())
    return np.concatenate(out)


def test_distillation_holds_the_training_partners_q_values(tiny_run):
    """Real updates on the same data and minibatches: distillation to the unadapted network
    keeps the training partners' Q-values near the run's (where the plain update moves them),
    while the partner's still move; its step returns the plain eq. 2 loss; it is refused with
    the anchor."""
    from hrc_sim.agents import EpisodeReplay
    from hrc_sim.app.adapt_data import prepare_partner
    from hrc_sim.app.adaptation import OLD_SOURCE, adapt_rl, fill_replay, regularised_update

    st = AdaptSettings(sessions=2, eval_sessions=2, updates=30, batch_size=32, old_episodes=8,
                       old_eval_episodes=1, lr=1e-2, partner_share=0.5, share_ramp=0)
    data = prepare_partner(tiny_run, "p6", st)
    q0_old = _old_q(load_run_agent(tiny_run), data.old_replay)
    seen = Split([e for a in data.adapt for e in a.eps], [x for a in data.adapt for x in a.lat])
    assert len(seen) > 0 and len(data.old_replay) > 0
    q0_new = _old_q(load_run_agent(tiny_run), seen)
    moved_old, moved_new = {}, {}
    for distill in (0.0, 100.0):
        agent = load_run_agent(tiny_run)
        adapt_rl(agent, data, AdaptSettings(**{**st.__dict__, "distill": distill}))
        moved_old[distill] = float(np.abs(_old_q(agent, data.old_replay) - q0_old).mean())
        moved_new[distill] = float(np.abs(_old_q(agent, seen) - q0_new).mean())
    assert moved_old[0.0] > 1e-2
    assert moved_old[100.0] < 0.3 * moved_old[0.0]
    assert moved_new[100.0] > 2 * moved_old[100.0]

    agent = load_run_agent(tiny_run)
    agent.cfg.all_actions = True
    replay = EpisodeReplay(agent.cfg.latent_dim, agent.cfg.bt_dim)
    fill_replay(replay, seen, [1] * len(seen))
    fill_replay(replay, data.old_replay, [1] * len(data.old_replay), source=OLD_SOURCE)
    batch = replay.sample(np.random.default_rng(0), 10**6)  # every episode
    assert (batch.sources == OLD_SOURCE).any() and (batch.sources == 0).any()
    with torch.no_grad():
        plain = float(agent.loss(batch))
    assert regularised_update(agent, distill=1.0)(batch) == pytest.approx(plain, rel=1e-5)


def test_the_guard_undoes_sessions_that_forget(tiny_run):
    """With a guard, the training partners' replayed episodes never score more than ``guard``
    below the unadapted run at the end; undone sessions leave the weights as they were."""
    from hrc_sim.app.adapt import _moved
    from hrc_sim.app.adapt_data import prepare_partner
    from hrc_sim.app.adaptation import adapt_rl

    st = AdaptSettings(sessions=2, eval_sessions=2, updates=20, batch_size=16, old_episodes=6,
                       old_eval_episodes=4, lr=3e-2, guard=1e-6)
    data = prepare_partner(tiny_run, "p6", st)

    agent = load_run_agent(tiny_run)
    ref = _replayed_score(agent, data)
    res = adapt_rl(agent, data, st)
    assert set(res["undone_sessions"]) <= {1, 2}
    assert _replayed_score(agent, data) >= ref - 1e-6
    if res["undone_sessions"] == [1, 2]:
        assert _moved(load_run_agent(tiny_run).online, agent.online) == 0.0


def test_the_forgetting_sample_does_not_depend_on_the_replay_size(tiny_run):
    from hrc_sim.app.adapt_data import prepare_old

    small = prepare_old(tiny_run, AdaptSettings(old_episodes=1, old_eval_episodes=2))
    large = prepare_old(tiny_run, AdaptSettings(old_episodes=9, old_eval_episodes=2))
    assert len(small[1]) == 2 and len(large[0]) > len(small[0]) == 1  # the split has 4

    def key(eps):
        return [(e.session, e.phase_index) for e in eps]

    assert key(small[1].eps) == key(large[1].eps)  # the same forgetting score
    assert key(small[0].eps) == key(large[0].eps)[:1]  # the replay grows at its end
    assert not set(key(large[0].eps)) & set(key(large[1].eps))


def test_the_scaled_guard_steps_back_between_the_two_weights(tiny_run):
    """``--guard-mode scale``: after a real training step, the weights set to a fraction of it
    lie on the line between the step's start and end (each parameter between the two, at that
    fraction of the way); through :func:`adapt_rl`, every session keeps 1, 1/2, 1/4 or 0 of its
    step and the replayed training episodes end within the guard."""
    import copy

    from hrc_sim.agents import EpisodeReplay, fit_iteration
    from hrc_sim.app.adapt import _moved_state
    from hrc_sim.app.adapt_data import prepare_partner
    from hrc_sim.app.adaptation import adapt_rl, fill_replay, interpolate_weights

    st = AdaptSettings(sessions=2, eval_sessions=2, updates=20, batch_size=16, old_episodes=6,
                       old_eval_episodes=4, lr=3e-2, guard=1e-6, guard_mode="scale")
    data = prepare_partner(tiny_run, "p6", st)
    agent = load_run_agent(tiny_run)
    agent.cfg.all_actions = True
    for group in agent.optimizer.param_groups:
        group["lr"] = st.lr
    replay = EpisodeReplay(agent.cfg.latent_dim, agent.cfg.bt_dim)
    fill_replay(replay, data.adapt[0], [1] * len(data.adapt[0]))
    start = copy.deepcopy(agent.state_dict())
    fit_iteration(agent, replay, updates=10, batch_size=16, rng=np.random.default_rng(0),
                  sync_every=3)
    end = copy.deepcopy(agent.state_dict())
    full = _moved_state(start["online"], end["online"])
    assert full > 1e-3 and _moved_state(start["target"], end["target"]) > 1e-3
    interpolate_weights(agent, start, end, 0.25)
    for net in ("online", "target"):
        now = getattr(agent, net).state_dict()
        for k, a in start[net].items():
            b = end[net][k]
            assert torch.all(now[k] >= torch.minimum(a, b) - 1e-7), k
            assert torch.all(now[k] <= torch.maximum(a, b) + 1e-7), k
            assert torch.allclose(now[k] - a, 0.25 * (b - a), atol=1e-6), k
    # a quarter of the way in every parameter: a quarter of the distance (relative to start)
    assert _moved_state(start["online"], agent.online.state_dict()) == pytest.approx(
        0.25 * full, rel=1e-4)

    agent = load_run_agent(tiny_run)
    ref = _replayed_score(agent, data)
    res = adapt_rl(agent, data, st)
    assert len(res["guard_fractions"]) == 2 and set(res["guard_fractions"]) <= {1, 0.5, 0.25, 0}
    assert res["undone_sessions"] == [k for k, f in enumerate(res["guard_fractions"], 1) if f == 0]
    assert _replayed_score(agent, data) >= ref - 1e-6
    off = adapt_rl(load_run_agent(tiny_run), data, AdaptSettings(**{**st.__dict__, "guard": 0}))
    assert off["guard_fractions"] == [1.0, 1.0] and off["undone_sessions"] == []


def test_the_guard_can_score_episodes_kept_out_of_the_replay():
    from hrc_sim.app.adaptation import _guard_split

    old = Split(list(range(10)), [np.zeros((1, 1))] * 10)
    replayed, guard = _guard_split(old, 3)
    assert replayed.eps == list(range(7)) and guard.eps == [7, 8, 9]  # disjoint, all of them
    assert len(replayed.lat) == 7 and len(guard.lat) == 3
    same = _guard_split(old, 0)
    assert same[0] is old and same[1] is old  # 0: the guard scores the replayed ones

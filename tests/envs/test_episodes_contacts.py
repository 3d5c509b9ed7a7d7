"""hrc_sim.envs.episodes: the contact forecast rides with the safe timing rewards, cached."""

from __future__ import annotations

import numpy as np

from hrc_sim.envs.episodes import build_episodes
from hrc_sim.work.timing import FixedTableReward
from tests.envs.sessions import _session


def test_episodes_carry_the_contact_forecast_and_its_cache(tmp_path, monkeypatch):
    from hrc_sim.robot.holds import SafeTimingReward
    from hrc_sim.robot.sweep import load_sweeps
    from hrc_sim.work.timing import TimingReward

    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path))
    model = SafeTimingReward(TimingReward.default(), load_sweeps())
    calls = []
    compute = model.episode_contacts

    def counted(*args):
        calls.append(args[2])
        return compute(*args)

    model.episode_contacts = counted
    s = _session(0)
    first = build_episodes([s], model)
    assert calls == ["box", "bubble", "wrap"]
    for e in first:
        assert e.contacts is not None and e.contacts.dtype == bool
        assert e.contacts.shape == e.rewards.shape and not e.contacts[:, 0].any()
    # the random person stands in the robot's reach: some actions end in a contact
    assert any(e.contacts.any() for e in first)
    again = build_episodes([s], model)
    assert calls == ["box", "bubble", "wrap"]  # from the cache
    assert all(np.array_equal(a.contacts, b.contacts) for a, b in zip(first, again, strict=True))
    assert all(e.contacts is None for e in build_episodes([s], FixedTableReward()))
    assert all(e.contacts is None for e in build_episodes([s], model, forecast=False))
    assert calls == ["box", "bubble", "wrap"]  # not asked when not wanted

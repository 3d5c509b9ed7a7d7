"""hrc_sim.envs.episodes: the decision episodes built from sessions."""

from __future__ import annotations

import numpy as np

from hrc_sim.envs.episodes import build_episodes
from hrc_sim.work.timing import FixedTableReward
from tests.envs.sessions import _session


def test_build_episodes_skips_too_short_phases():
    s = _session(0)
    s.phases[1]["event_s"] = 8.1
    s.phases[1]["end_s"] = 8.1
    eps = build_episodes([s], FixedTableReward())
    assert [e.kind for e in eps] == ["box", "wrap"]


def test_session_dependent_rewards_are_cached_per_session(tmp_path, monkeypatch):
    """A model with ``episode_rewards`` (the safe timing rewards) is asked once per phase; a
    second build of the same sessions reads the cache, and other frames are not read from it."""
    from hrc_sim.robot.holds import SafeTimingReward
    from hrc_sim.robot.sweep import load_sweeps
    from hrc_sim.work.timing import TimingReward

    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path))
    model = SafeTimingReward(TimingReward.default(), load_sweeps())
    calls = []
    compute = model.episode_rewards

    def counted(*args):
        calls.append(args[2])  # the phase kind
        return compute(*args)

    model.episode_rewards = counted
    s = _session(0)
    first = build_episodes([s], model)
    assert calls == ["box", "bubble", "wrap"]
    again = build_episodes([s], model)
    assert calls == ["box", "bubble", "wrap"]  # from the cache
    assert all(np.array_equal(a.rewards, b.rewards) for a, b in zip(first, again, strict=True))
    moved = _session(0)
    moved.frames = moved.frames + np.float32(0.5)
    build_episodes([moved], model)
    assert len(calls) == 6
    # the random person stands in the robot's reach: the holds cost the early actions time
    timing = build_episodes([s], TimingReward.default())
    assert any(np.any(a.rewards < b.rewards - 0.1) for a, b in zip(first, timing, strict=True))
    assert all(np.all(a.rewards[:, 0] == 0.0) for a in first)  # waiting earns 0 all the same


def test_new_session_rewards_are_built_on_worker_processes_as_in_this_one(tmp_path, monkeypatch):
    """Many new sessions: their rewards and contact forecasts are built on spawned workers
    into the cache, equal to the ones this process builds alone; a cached set starts none."""
    from hrc_sim.envs import episodes as E
    from hrc_sim.robot.holds import SafeTimingReward
    from hrc_sim.robot.sweep import load_sweeps
    from hrc_sim.work.timing import TimingReward

    model = SafeTimingReward(TimingReward.default(), load_sweeps())
    sessions = [_session(i) for i in range(3)]
    monkeypatch.setattr(E, "PARALLEL_FROM", 2)
    monkeypatch.setattr("hrc_sim.util.pool.os.cpu_count", lambda: 2)
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "alone"))
    alone = [build_episodes([s], model) for s in sessions]  # one new session: no workers
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path / "pool"))
    assert E.fill_session_rewards(model, sessions)
    assert all(E.session_rewards_path(model, s).is_file() for s in sessions)
    assert not E.fill_session_rewards(model, sessions)  # all cached
    pooled = build_episodes(sessions, model)
    flat = [e for eps in alone for e in eps]
    assert len(pooled) == len(flat)
    for a, b in zip(flat, pooled, strict=True):
        assert np.array_equal(a.rewards, b.rewards) and np.array_equal(a.contacts, b.contacts)

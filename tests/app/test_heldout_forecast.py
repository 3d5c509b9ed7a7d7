"""hrc_sim.app.heldout_forecast: the test split's contact forecast computed beside training."""

from __future__ import annotations

import numpy as np

from hrc_sim.app import heldout_forecast as H
from hrc_sim.envs.episodes import SessionRewards
from hrc_sim.envs.packaging import PackagingEnv
from tests.envs.sessions import _session


def _model():
    from hrc_sim.robot.holds import SafeTimingReward
    from hrc_sim.robot.sweep import load_sweeps
    from hrc_sim.work.timing import TimingReward

    return SafeTimingReward(TimingReward.default(), load_sweeps())


def test_the_worker_fills_the_forecast_an_env_with_it_reads(tmp_path, monkeypatch):
    """An env built without the forecast: the spawned worker fills its cache, and the contacts
    read at the end are the ones an env built with the forecast holds, episode by episode."""
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path))
    monkeypatch.setattr(H, "BACKGROUND_FROM", 2)
    monkeypatch.setattr("hrc_sim.util.pool.os.cpu_count", lambda: 2)
    model = _model()
    sessions = [_session(i) for i in range(3)]
    env = PackagingEnv(reward=model, session_list=sessions, forecast=False)
    assert all(e.contacts is None for e in env.episodes)
    assert not any(SessionRewards(model, s).forecast_cached() for s in sessions)
    with H.HeldoutForecast(env) as forecast:
        assert forecast._pool is not None  # started on a worker
        contacts = forecast.contacts()
    assert all(SessionRewards(model, s).forecast_cached() for s in sessions)
    full = PackagingEnv(reward=model, session_list=sessions)
    assert len(contacts) == len(full.episodes)
    assert all(np.array_equal(c, e.contacts) for c, e in zip(contacts, full.episodes, strict=True))
    assert any(c.any() for c in contacts)  # the random person is struck somewhere


def test_few_sessions_or_no_forecast_start_no_worker(tmp_path, monkeypatch):
    """Fewer sessions than BACKGROUND_FROM lacking it: computed in line at the end; a reward
    model without a forecast has no contacts at all."""
    monkeypatch.setenv("HRC_SIM_CACHE", str(tmp_path))
    model = _model()
    env = PackagingEnv(reward=model, session_list=[_session(0)], forecast=False)
    with H.HeldoutForecast(env) as forecast:
        assert forecast._pool is None
        contacts = forecast.contacts()
    assert [c.shape for c in contacts] == [e.rewards.shape for e in env.episodes]
    fixed = PackagingEnv(reward="fixed", session_list=[_session(0)], forecast=False)
    assert H.HeldoutForecast(fixed).contacts() is None

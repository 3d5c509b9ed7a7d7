"""hrc_sim.envs.episodes: the decision episodes built from sessions."""

from __future__ import annotations

from hrc_sim.envs.episodes import build_episodes
from hrc_sim.work.timing import FixedTableReward
from tests.envs.sessions import _session


def test_build_episodes_skips_too_short_phases():
    s = _session(0)
    s.phases[1]["event_s"] = 8.1
    s.phases[1]["end_s"] = 8.1
    eps = build_episodes([s], FixedTableReward())
    assert [e.kind for e in eps] == ["box", "wrap"]

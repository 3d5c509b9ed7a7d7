"""hrc_sim.robot.episodes: the same seed gives the same trial, whatever ran before."""

from __future__ import annotations

import dataclasses

from hrc_sim.robot.episodes import EpisodeSpec, run_episode
from hrc_sim.robot.skills import SkillWorld


def test_same_seed_same_trial(world):
    spec = EpisodeSpec("pick_reroute_return", 2, "R", 4)
    first = run_episode(world, spec, seed=11)
    again = run_episode(world, spec, seed=11)
    assert {v: r.duration_s for v, r in first.items()} == {v: r.duration_s for v, r in
                                                             again.items()}
    assert all(r.success for r in first.values())


def test_a_skill_trial_does_not_depend_on_what_ran_before() -> None:
    spec = EpisodeSpec("lift_unlift", 2, "L", 1)
    fresh = run_episode(SkillWorld(), spec, seed=5)
    used = SkillWorld()
    run_episode(used, EpisodeSpec("pick_place", 1, "R", 0), seed=5)
    again = run_episode(used, spec, seed=5)
    assert {k: dataclasses.asdict(v) for k, v in fresh.items()} == \
        {k: dataclasses.asdict(v) for k, v in again.items()}
    assert all(r.success for r in fresh.values())

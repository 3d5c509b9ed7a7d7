"""The gymnasium env in fast mode, on hand-made sessions (no data set needed)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from hrc_sim import envs  # noqa: F401  (registers hrc_sim/Packaging-v0)
from hrc_sim.envs.episodes import DECISION_FRAMES, Session, build_episodes
from hrc_sim.envs.packaging import PackagingEnv
from hrc_sim.envs.policies import oracle, random_policy, reactive, run_episode
from hrc_sim.work.task import ACTION_NAMES, WAIT, correct_action
from hrc_sim.work.timing import FixedTableReward


def _session(seed: int, partner: str = "p0") -> Session:
    rng = np.random.default_rng(seed)
    fps = 100.0
    frames = rng.normal(size=(2400, 21, 3)).astype(np.float32)
    t = {"box_type": 2, "position": "L", "next": "bubble"}
    phases = [
        {"kind": "box", "start_s": 0.0, "end_s": 8.0, "event_s": 8.0, "truth": t},
        {"kind": "bubble", "start_s": 8.0, "end_s": 13.1, "event_s": 13.1,
         "truth": dict(t, next="wrap")},
        {"kind": "wrap", "start_s": 13.1, "end_s": 20.0, "event_s": 20.0,
         "truth": dict(t, next="wrap")},
    ]
    return Session(f"s{seed}", partner, fps, frames, phases)


@pytest.fixture()
def env() -> PackagingEnv:
    return PackagingEnv(reward="fixed", session_list=[_session(0), _session(1)])


def test_check_env(env):
    check_env(env, skip_render_check=True)


def test_episode_structure(env):
    ep = env.episodes[0]
    assert ep.kind == "box"
    assert ep.decision_frames[0] == DECISION_FRAMES
    assert np.all(np.diff(ep.decision_frames) == DECISION_FRAMES)
    assert ep.decision_frames[-1] / 100.0 < 8.0 <= (ep.decision_frames[-1] + 25) / 100.0
    assert ep.t_b[0] == pytest.approx(8.0 - 0.25)
    # the bubble phase knows the box from the barcode of the box phase
    bubble = env.episodes[1]
    assert bubble.kind == "bubble" and bubble.bt[0][1] == 1.0 and bubble.bt[0][3] == 1.0
    assert env.episodes[0].bt[0][2:6].sum() == 0


def test_observation_is_the_last_window(env):
    obs, info = env.reset(seed=3, options={"episode": 1})
    ep = env.episodes[1]
    end = ep.decision_frames[0]
    np.testing.assert_array_equal(obs["frames"], env.sessions[0].frames[end - 25:end])
    assert info["t_b"] == pytest.approx(ep.t_b[0])
    np.testing.assert_allclose(info["rewards_now"], ep.rewards[0])


def test_reactive_scores_zero_and_oracle_the_caps(env):
    rng = np.random.default_rng(0)
    fixed = FixedTableReward()
    total_oracle = 0.0
    for ep in env.episodes:
        assert run_episode(ep, reactive, rng)[0] == 0.0
        total_oracle += run_episode(ep, oracle, rng)[0]
    expected = sum(min(ep.t_b[0], fixed.cap(ep.kind, ep.truth, correct_action(ep.kind,
                                                                              ep.truth))[1])
                   for ep in env.episodes)
    assert total_oracle == pytest.approx(expected)
    assert total_oracle == pytest.approx(2 * (4.0 + 3.5 + 4.5))


def test_env_steps_match_the_table(env):
    obs, info = env.reset(options={"episode": 0})
    steps = 0
    while True:
        obs, r, term, trunc, info = env.step(WAIT)
        steps += 1
        if term:
            break
    assert r == 0.0 and steps == env.episodes[0].n_decisions
    env.reset(options={"episode": 2})
    _, r, term, _, info = env.step(ACTION_NAMES.index("lift"))
    assert term and r == pytest.approx(min(info["t_b"], 4.5)) and info["action"] == "lift"
    with pytest.raises(RuntimeError):
        env.step(WAIT)


def test_random_policy_is_worse_than_oracle(env):
    rng = np.random.default_rng(1)
    rand = np.mean([run_episode(ep, random_policy, rng)[0] for ep in env.episodes * 20])
    orc = np.mean([run_episode(ep, oracle, rng)[0] for ep in env.episodes])
    assert rand < orc - 2.0


def test_bad_arguments():
    with pytest.raises(ValueError, match="unknown mode"):
        PackagingEnv(mode="warp", session_list=[_session(0)])
    with pytest.raises(ValueError, match="unknown reward model"):
        PackagingEnv(reward="table", session_list=[_session(0)])
    env = PackagingEnv(reward="fixed", session_list=[_session(0)])
    env.reset()
    with pytest.raises(ValueError, match="out of range"):
        env.step(9)


@pytest.mark.parametrize("bad", [2.5, 2.0, np.float32(1.0), np.array(2.5), True, np.bool_(False),
                                 -1, 6, "2", np.array([2])])
def test_step_refuses_what_is_not_an_action(env, bad):
    """2.5 was taken as action 2: only integers of the action space are actions."""
    env.reset(seed=0, options={"episode": 0})
    with pytest.raises(ValueError, match="not an integer index|out of range"):
        env.step(bad)
    assert env.step(WAIT)[4]["decision"] == 1  # the refused step did not move the episode


@pytest.mark.parametrize("action", [1, np.int64(1), np.uint8(1), np.array(1),
                                    np.array(1, dtype=np.int32)])
def test_step_takes_python_and_numpy_integers(env, action):
    env.reset(seed=0, options={"episode": 0})
    _, reward, terminated, _, info = env.step(action)
    assert terminated and info["action"] == ACTION_NAMES[1]
    assert reward == pytest.approx(env.episodes[0].rewards[0, 1])


def test_vector_env():
    sessions = [_session(0), _session(1)]
    vec = gym.vector.SyncVectorEnv([
        lambda: PackagingEnv(reward="fixed", session_list=sessions) for _ in range(3)])
    obs, _ = vec.reset(seed=0)
    assert obs["frames"].shape == (3, 25, 21, 3)
    for _ in range(5):
        obs, r, term, trunc, info = vec.step(np.zeros(3, dtype=np.int64))
    vec.close()


def test_build_episodes_skips_too_short_phases():
    s = _session(0)
    s.phases[1]["event_s"] = 8.1
    s.phases[1]["end_s"] = 8.1
    eps = build_episodes([s], FixedTableReward())
    assert [e.kind for e in eps] == ["box", "wrap"]

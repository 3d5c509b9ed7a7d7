"""hrc_sim.envs.packaging: the gymnasium env in fast mode, on hand-made sessions."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from hrc_sim import envs  # noqa: F401  (registers hrc_sim/Packaging-v0)
from hrc_sim.envs.episodes import DECISION_FRAMES
from hrc_sim.envs.packaging import PackagingEnv
from hrc_sim.work.task import ACTION_NAMES, WAIT
from tests.envs.sessions import _session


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

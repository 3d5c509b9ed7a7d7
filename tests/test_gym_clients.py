"""The env as an outside client uses it: ``gym.make``, Gymnasium's own wrappers, vector envs,
seeding, and a stable-baselines3 agent trained on it unmodified.

The data is a small default synthetic data set (4 sessions, about 1 s to generate) passed to the
env through its public ``data`` argument, the way a user points it at a folder of sessions.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from hrc_sim import envs  # noqa: F401  (registers hrc_sim/Packaging-v0)
from hrc_sim.work.task import ACTION_NAMES, WAIT

ENV_ID = "hrc_sim/Packaging-v0"
# Keys that Gymnasium's wrappers and vector envs, and the RL libraries' monitors, write themselves.
RESERVED_INFO_KEYS = {"episode", "_episode", "final_obs", "_final_obs", "final_info",
                      "_final_info", "final_observation", "_final_observation",
                      "TimeLimit.truncated", "terminal_observation", "is_success"}
LIFT = ACTION_NAMES.index("lift")


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> str:
    from hrc_sim.human.mocap import default_dataset

    return str(default_dataset(sessions=4, seed=0, cache_dir=tmp_path_factory.mktemp("data"),
                               workers=1))


def _make(data: str, **kw: Any) -> gym.Env:
    return gym.make(ENV_ID, data=data, split="all", **kw)


def _act_after(k: int) -> Any:
    """A policy: wait ``k`` decisions, then lift the box."""
    return lambda step: WAIT if step < k else LIFT


def _play(env: gym.Env, policy: Any, seed: int | None = None) -> tuple[list[float], dict]:
    """One episode; its rewards and the last info."""
    _, info = env.reset(seed=seed)
    rewards, done, step = [], False, 0
    while not done:
        _, r, term, trunc, info = env.step(policy(step))
        rewards.append(float(r))
        done, step = term or trunc, step + 1
    return rewards, info


def test_info_keys_are_none_of_the_reserved(data):
    env = _make(data)
    keys: set[str] = set()
    for seed in range(5):
        _, info = env.reset(seed=seed)
        keys |= set(info)
        done = False
        while not done:
            _, _, term, trunc, info = env.step(WAIT)
            keys |= set(info)
            done = term or trunc
    assert {"t_b", "phase", "episode_index", "truth", "rewards_now", "decision",
            "action"} <= keys
    assert not keys & RESERVED_INFO_KEYS
    assert not [k for k in keys if k.startswith("_")]


def test_record_episode_statistics(data):
    env = gym.wrappers.RecordEpisodeStatistics(_make(data), buffer_length=10)
    for k in range(6):
        rewards, info = _play(env, _act_after(k), seed=k)
        stats = info["episode"]
        assert stats["l"] == len(rewards) == k + 1
        assert stats["r"] == pytest.approx(sum(rewards))
        ep = env.unwrapped.episodes[info["episode_index"]]  # the env's own keys survive
        assert rewards[-1] == pytest.approx(float(ep.rewards[k, LIFT]))
    assert len(env.return_queue) == 6 and np.all(np.isfinite(env.return_queue))


def test_time_limit_truncates_and_the_stats_see_it(data):
    env = gym.wrappers.RecordEpisodeStatistics(_make(data, max_episode_steps=3))
    assert any(isinstance(w, gym.wrappers.TimeLimit) for w in _wrappers(env))
    for seed in range(4):  # every phase has more than 3 decisions
        env.reset(seed=seed)
        for step in range(3):
            _, r, term, trunc, info = env.step(WAIT)
            assert not term and r == 0.0 and trunc == (step == 2)
        assert info["episode"]["l"] == 3 and info["decision"] == 3
    # an action before the limit still terminates (not truncates)
    env.reset(seed=0)
    _, _, term, trunc, _ = env.step(LIFT)
    assert term and not trunc


def _wrappers(env: gym.Env) -> list[gym.Env]:
    out = [env]
    while isinstance(out[-1], gym.Wrapper):
        out.append(out[-1].env)
    return out


def test_flatten_observation_of_the_dict_space(data):
    env = _make(data)
    flat_env = gym.wrappers.FlattenObservation(_make(data))
    frames_shape = env.observation_space["frames"].shape
    n = int(np.prod(frames_shape)) + env.observation_space["bt"].shape[0]
    assert flat_env.observation_space.shape == (n,) and n == 25 * 21 * 3 + 10
    obs, _ = env.reset(seed=5)
    flat, _ = flat_env.reset(seed=5)
    for _ in range(3):
        assert flat in flat_env.observation_space and flat.dtype == np.float32
        # Gymnasium flattens a Dict in key order: "bt" first, then "frames"
        np.testing.assert_array_equal(flat[:10], obs["bt"])
        np.testing.assert_array_equal(flat[10:].reshape(frames_shape), obs["frames"])
        np.testing.assert_array_equal(flat, spaces.flatten(env.observation_space, obs))
        obs, *_ = env.step(WAIT)
        flat, *_ = flat_env.step(WAIT)


def _trajectory(env: gym.Env, seed: int, n_episodes: int) -> list[tuple]:
    """Episodes after one ``reset(seed=seed)``: (episode_index, actions, rewards, first obs)."""
    rng = np.random.default_rng(0)
    out = []
    for k in range(n_episodes):
        obs, info = env.reset(seed=seed if k == 0 else None)
        first, actions, rewards, done = obs["frames"].copy(), [], [], False
        while not done:
            a = WAIT if rng.random() < 0.9 else int(rng.integers(1, 6))
            obs, r, term, trunc, _ = env.step(a)
            actions.append(a)
            rewards.append(r)
            done = term or trunc
        out.append((info["episode_index"], actions, rewards, first))
    return out


def test_reset_seed_reproduces_the_episodes(data):
    a = _trajectory(_make(data), seed=11, n_episodes=8)
    b = _trajectory(_make(data), seed=11, n_episodes=8)
    for (ia, aa, ra, fa), (ib, ab, rb, fb) in zip(a, b, strict=True):
        assert ia == ib and aa == ab and ra == rb
        np.testing.assert_array_equal(fa, fb)
    c = _trajectory(_make(data), seed=12, n_episodes=8)
    assert [t[0] for t in a] != [t[0] for t in c]  # 22 episodes: 8 draws differ by chance 1e-10


def _vec_rollout(vec: gym.vector.VectorEnv, n_steps: int) -> tuple[list, list, dict]:
    rng = np.random.default_rng(1)
    obs, info = vec.reset(seed=3)
    frames, rewards, finished = [obs["frames"].copy()], [], {"r": [], "l": [], "index": []}
    for _ in range(n_steps):
        actions = np.where(rng.random(vec.num_envs) < 0.85, WAIT,
                           rng.integers(1, 6, vec.num_envs))
        obs, r, term, trunc, info = vec.step(actions)
        frames.append(obs["frames"].copy())
        rewards.append(r.copy())
        assert info["_episode_index"].all() and info["episode_index"].shape == (vec.num_envs,)
        if "episode" in info:
            done = info["_episode"]
            finished["r"] += list(info["episode"]["r"][done])
            finished["l"] += list(info["episode"]["l"][done])
            finished["index"] += list(info["episode_index"][done])
    return frames, rewards, finished


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_with_episode_statistics(data, mode):
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, data=data, split="all")
    vec = gym.wrappers.vector.RecordEpisodeStatistics(vec)
    assert vec.observation_space["frames"].shape == (2, 25, 21, 3)
    try:
        frames, rewards, finished = _vec_rollout(vec, n_steps=60)
    finally:
        vec.close()
    assert len(finished["r"]) >= 4 and np.all(np.isfinite(finished["r"]))
    assert all(1 <= n <= 100 for n in finished["l"])
    reference = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", data=data,
                             split="all")
    try:
        ref_frames, ref_rewards, _ = _vec_rollout(
            gym.wrappers.vector.RecordEpisodeStatistics(reference), n_steps=60)
    finally:
        reference.close()
    np.testing.assert_array_equal(np.array(frames), np.array(ref_frames))
    np.testing.assert_array_equal(np.array(rewards), np.array(ref_rewards))


def _sb3() -> Any:
    """stable-baselines3 (the ``sb3`` extra): required in CI, skipped elsewhere when absent."""
    if os.environ.get("CI"):
        import stable_baselines3

        return stable_baselines3
    return pytest.importorskip("stable_baselines3", reason="the sb3 extra is not installed")


def test_stable_baselines3_dqn_trains_on_the_env(data, tmp_path: Path):
    sb3 = _sb3()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a small MLP: more threads only contend (10x slower on 2 busy cores)
    try:
        _train_and_play(sb3, _make(data), _make(data), tmp_path)
    finally:
        torch.set_num_threads(threads)


def _train_and_play(sb3: Any, env: gym.Env, play_env: gym.Env, tmp_path: Path) -> None:
    from stable_baselines3.common.env_checker import check_env

    # SB3's own checker; warn=False: it would call the float32 frames an image, which its
    # MultiInputPolicy does not (it flattens them)
    check_env(env.unwrapped, warn=False)
    model = sb3.DQN("MultiInputPolicy", env, buffer_size=2000, learning_starts=100,
                    train_freq=4, batch_size=32, target_update_interval=100,
                    policy_kwargs={"net_arch": [32]}, seed=0, device="cpu", verbose=0)
    before = [p.detach().clone() for p in model.q_net.parameters()]
    model.learn(total_timesteps=400, log_interval=1)  # logs every episode: reads info["episode"]
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 5
    assert np.all(np.isfinite([e["r"] for e in episodes])) and all(e["l"] >= 1 for e in episodes)
    assert any(not torch.equal(a, b) for a, b in zip(before, model.q_net.parameters(),
                                                     strict=True))
    model.save(tmp_path / "dqn")
    loaded = sb3.DQN.load(tmp_path / "dqn", device="cpu")
    play = gym.wrappers.RecordEpisodeStatistics(play_env)
    obs, _ = play.reset(seed=0)
    returns = []
    while len(returns) < 3:
        action, _ = loaded.predict(obs, deterministic=True)
        obs, _, term, trunc, info = play.step(int(action))
        if term or trunc:
            returns.append(info["episode"]["r"])
            obs, _ = play.reset()
    assert np.all(np.isfinite(returns))

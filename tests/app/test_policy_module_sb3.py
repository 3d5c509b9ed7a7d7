"""examples/sb3_policy.py: a saved stable-baselines3 model through ``python -m hrc_sim.evaluate
--policy-module`` scores what the model does in the env itself (issue 29 §1).

A tiny DQN (tests/test_gym_clients.py's settings) is trained, saved, scored by the command, and
played episode by episode through ``gym.make`` with ``model.predict``: the same actions, so the
same time saved.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch

from hrc_sim import envs  # noqa: F401  (registers hrc_sim/Packaging-v0)
from hrc_sim.app.evaluate import main
from hrc_sim.app.policy_module import load_policy
from hrc_sim.envs.policies import run_episode
from hrc_sim.envs.user_policy import EpisodePolicyAdapter

ADAPTER = Path(__file__).resolve().parents[2] / "examples" / "sb3_policy.py"


def _sb3() -> Any:
    """stable-baselines3 (the ``sb3`` extra): required in CI, skipped elsewhere when absent."""
    if os.environ.get("CI"):
        import stable_baselines3

        return stable_baselines3
    return pytest.importorskip("stable_baselines3", reason="the sb3 extra is not installed")


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> str:
    """Four short sessions: p0 trains, p6 is the test partner."""
    from hrc_sim.human.mocap import default_dataset
    from hrc_sim.human.mocap.generator import GeneratorConfig

    return str(default_dataset(sessions=4, seed=0, cache_dir=tmp_path_factory.mktemp("data"),
                               config=GeneratorConfig(second_box_prob=0.0, max_bubbles=1,
                                                      partners=("p0", "p6")), workers=1))


def test_a_saved_dqn_goes_through_evaluate(data, tmp_path, capsys):
    sb3 = _sb3()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        env = gym.make("hrc_sim/Packaging-v0", data=data, split="train")
        model = sb3.DQN("MultiInputPolicy", env, buffer_size=2000, learning_starts=100,
                        train_freq=4, batch_size=32, target_update_interval=100,
                        policy_kwargs={"net_arch": [32]}, seed=0, device="cpu", verbose=0)
        model.learn(total_timesteps=400)
        model.save(tmp_path / "dqn.zip")
        out = tmp_path / "dqn.json"
        code = main(["--policy-module", f"{ADAPTER}:load", "--policy-arg",
                     str(tmp_path / "dqn.zip"), "--data", data, "--split", "test",
                     "--out", str(out), "--no-progress"])
        assert code == 0, capsys.readouterr().err
        res = json.loads(out.read_text())
        loaded = sb3.DQN.load(tmp_path / "dqn.zip", device="cpu")
        play = gym.make("hrc_sim/Packaging-v0", data=data, split="test")
        rewards, ends = [], []
        for i in range(len(play.unwrapped.episodes)):
            obs, _ = play.reset(options={"episode": i})
            done, decision = False, -1
            while not done:
                action, _ = loaded.predict(obs, deterministic=True)
                obs, r, term, trunc, _ = play.step(int(action))
                done, decision = term or trunc, decision + 1
            rewards.append(r)
            ends.append((decision, int(action)))
        # the adapter the command played: the same decision and action in every episode
        adapter = EpisodePolicyAdapter(load_policy(f"{ADAPTER}:load", [str(tmp_path / "dqn.zip")]),
                                       play.unwrapped, "dqn")
        rng = np.random.default_rng(0)
        assert [run_episode(ep, adapter, rng)[1:] for ep in play.unwrapped.episodes] == ends
    finally:
        torch.set_num_threads(threads)
    assert res["episodes"] == len(rewards) and res["policy_args"] == [str(tmp_path / "dqn.zip")]
    assert res["mean_reward_s"] == pytest.approx(float(np.mean(rewards)), abs=1e-12)
    assert set(res["by_phase"]) <= {"box", "bubble", "wrap"} and res["protocol"]["split"] == "test"

"""Train stable-baselines3's DQN on hrc_sim/Packaging-v0 and score it on the test partners.

Needs the ``sb3`` extra: ``pip install -e ".[sb3]"``. The reactive robot scores 0 s per phase.
``--save PATH`` keeps the model, for the benchmark's own scoring (per phase kind, physics, the
safety figures): ``python -m hrc_sim.evaluate --policy-module examples/sb3_policy.py:load
--policy-arg PATH --split test --out sb3.json``.
"""

import argparse

import gymnasium as gym
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from hrc_sim import envs  # noqa: F401  (registers hrc_sim/Packaging-v0)

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--steps", type=int, default=30_000, help="environment steps to train for")
parser.add_argument("--sessions", type=int, default=200, help="sessions of the default data set")
parser.add_argument("--save", default=None, help="save the trained model there (a .zip)")
args = parser.parse_args()

torch.set_num_threads(1)  # a small MLP: more threads only contend
env = gym.make("hrc_sim/Packaging-v0", split="train", sessions=args.sessions)
# gamma=1: the reward (seconds saved) already prices how early the robot acts
model = DQN("MultiInputPolicy", env, gamma=1.0, learning_rate=5e-4, buffer_size=20_000,
            learning_starts=1000, target_update_interval=1000, exploration_fraction=0.5,
            exploration_final_eps=0.02, seed=0)
model.learn(total_timesteps=args.steps)
if args.save:
    model.save(args.save)

test_env = Monitor(gym.make("hrc_sim/Packaging-v0", split="test", sessions=args.sessions))
test_env.reset(seed=1)  # the same 200 test phases on every run
mean, std = evaluate_policy(model, test_env, n_eval_episodes=200, deterministic=True)
print(f"after {args.steps} steps: {mean:+.2f} s saved per phase on the test partners "
      f"(std {std:.2f} s over 200 phases; the reactive robot: +0.00 s)")
if args.save:
    print(f"saved to {args.save}; score it with python -m hrc_sim.evaluate --policy-module "
          f"examples/sb3_policy.py:load --policy-arg {args.save} --split test --out sb3.json")

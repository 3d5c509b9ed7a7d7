"""A saved stable-baselines3 model as an hrc_sim policy, for ``python -m hrc_sim.evaluate``.

    python examples/train_sb3.py --steps 30000 --save runs/sb3_dqn.zip
    python -m hrc_sim.evaluate --policy-module examples/sb3_policy.py:load \\
        --policy-arg runs/sb3_dqn.zip --split test --out sb3_dqn.json

so the model is scored like every other policy (the same episodes, per phase kind, the 95%
interval, ``--mode physics`` with the safety figures). ``load(path, algo="DQN")`` loads any
SB3 algorithm by its class name (``--policy-arg PATH --policy-arg PPO``); a recurrent model
(sb3-contrib's ``RecurrentPPO``) keeps its LSTM state through the episode. Needs the ``sb3``
extra: ``pip install -e ".[sb3]"``.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class SB3Policy:
    """An SB3 model's greedy ``predict`` on the env's dict observation."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self.state: Any = None
        self.start = True

    def reset(self) -> None:
        """A new episode: no recurrent state."""
        self.state, self.start = None, True

    def act(self, observation: dict[str, np.ndarray], info: dict[str, Any]) -> np.integer:
        """The model's deterministic action at this decision."""
        action, self.state = self.model.predict(observation, state=self.state,
                                                episode_start=np.array([self.start]),
                                                deterministic=True)
        self.start = False
        return np.asarray(action).reshape(-1)[0]


def load(path: str, algo: str = "DQN") -> SB3Policy:
    """The SB3 model saved at ``path`` (``model.save(path)``), of algorithm class ``algo``."""
    import stable_baselines3
    import torch

    torch.set_num_threads(1)  # a small MLP: more threads only contend
    cls = getattr(stable_baselines3, algo, None)
    if cls is None:
        import sb3_contrib  # RecurrentPPO, QR-DQN, ... (pip install sb3-contrib)

        cls = getattr(sb3_contrib, algo)
    return SB3Policy(cls.load(path, device="cpu"))

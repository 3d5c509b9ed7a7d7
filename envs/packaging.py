"""``hrc_sim/Packaging-v0``: decide when the robot should act while a person packages a box.

Description
    One episode is one phase of a packaging session (box, bubble or wrap; see
    :mod:`hrc_sim.task`). Every ``N = 25`` suit frames the agent sees the last N frames of the
    person's full-body motion and the behaviour tree's state, and either waits or commits the
    robot to a proactive skill.
Action space
    ``Discrete(6)``: 0 wait, 1..4 item k to position p (item1_L, item1_R, item2_L, item2_R),
    5 lift the box.
Observation space
    ``Dict(frames=Box(N, J, 3) float32`` world joint positions in metres, z up;
    ``bt=Box(10,)`` float32 one-hot tree state, see :func:`hrc_sim.behavior.bt_state`).
Rewards
    Seconds saved (positive) or lost (negative) against the reactive plan, from a
    :class:`hrc_sim.timing.RewardModel`: ``reward="timing"`` (durations measured in physics,
    the default) or ``"fixed"`` (the paper's Table 1). Waiting until the event earns 0.
    ``info`` holds ``t_b``, the truth, and ``rewards_now`` (what each action would earn now).
Starting state
    A random phase of a random session of the split (``split="train"|"test"``: test partners
    are never trained on); ``reset(options={"episode": i})`` picks one.
Episode end
    Terminates when the robot acts, or at the last decision before the phase's event (the
    behaviour tree would have triggered the robot anyway). Never truncated.
Arguments
    ``reward``, ``split``, ``data`` (None: the default synthetic data set; or a directory of
    ``session_*.bvh`` + ``.json``), ``sessions`` and ``seed`` (of the default data set),
    ``durations`` (a durations.json for the timing model), ``mode="fast"``.
Version history
    v0: first release.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.episodes import DECISION_FRAMES, Episode, Session, build_episodes
from hrc_sim.behavior import BT_DIM
from hrc_sim.task import ACTION_NAMES, N_ACTIONS, WAIT
from hrc_sim.timing import RewardModel, make_reward_model

MODES = ("fast", "physics")
FRAME_BOUND_M = 20.0  # joint positions lie inside the room (metres from the robot)


class PackagingEnv(gym.Env):
    """The packaging task as a gymnasium env (see the module docstring)."""

    metadata = {"render_modes": [], "render_fps": 4}

    def __init__(self, reward: str | RewardModel = "timing", split: str = "train",
                 data: str | None = None, sessions: int = 200, seed: int = 0,
                 durations: str | None = None, mode: str = "fast",
                 session_list: list[Session] | None = None) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
        if mode == "physics":
            from envs.physics import PhysicsReferee  # heavy: MuJoCo scene with robot and human

            self.referee: Any = PhysicsReferee()
        else:
            self.referee = None
        self.mode = mode
        self.reward_model = (make_reward_model(reward, durations) if isinstance(reward, str)
                             else reward)
        if session_list is None:
            from envs.data import load_sessions

            session_list = load_sessions(data=data, split=split, sessions=sessions, seed=seed)
        self.sessions = session_list
        self.episodes: list[Episode] = build_episodes(self.sessions, self.reward_model)
        if not self.episodes:
            raise ValueError("no episodes: every phase is shorter than one decision interval")
        n_joints = self.sessions[0].frames.shape[1]
        self.observation_space = spaces.Dict({
            "frames": spaces.Box(-FRAME_BOUND_M, FRAME_BOUND_M, (DECISION_FRAMES, n_joints, 3),
                                 np.float32),
            "bt": spaces.Box(0.0, 1.0, (BT_DIM,), np.float32),
        })
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._ep: Episode | None = None
        self._i = 0
        self._done = False

    def _obs(self) -> dict[str, np.ndarray]:
        ep = self._ep
        frames = self.sessions[ep.session].frames
        end = int(ep.decision_frames[self._i])
        window = frames[end - DECISION_FRAMES:end]
        if window.shape[0] < DECISION_FRAMES:  # a clip shorter than a window: repeat frame 0
            pad = np.repeat(frames[:1], DECISION_FRAMES - window.shape[0], axis=0)
            window = np.concatenate([pad, window])
        return {"frames": np.array(window, dtype=np.float32), "bt": ep.bt[self._i].copy()}

    def _info(self) -> dict[str, Any]:
        ep = self._ep
        return {"t_b": float(ep.t_b[self._i]), "phase": ep.kind, "episode": self._episode_index,
                "truth": {"box_type": ep.truth.box_type, "position": ep.truth.position,
                          "next": ep.truth.next},
                "rewards_now": ep.rewards[self._i].copy(), "decision": self._i}

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        if options and "episode" in options:
            index = int(options["episode"])
            if not 0 <= index < len(self.episodes):
                raise ValueError(f"episode {index} out of range 0..{len(self.episodes) - 1}")
        else:
            index = int(self.np_random.integers(len(self.episodes)))
        self._episode_index = index
        self._ep = self.episodes[index]
        self._i = 0
        self._done = False
        return self._obs(), self._info()

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        if self._ep is None or self._done:
            raise RuntimeError("call reset() before step() (the episode has ended)")
        action = int(action)
        if not 0 <= action < N_ACTIONS:
            raise ValueError(f"action {action} out of range 0..{N_ACTIONS - 1}")
        ep = self._ep
        if action == WAIT and self._i + 1 < ep.n_decisions:
            self._i += 1
            return self._obs(), 0.0, False, False, self._info()
        # The robot acts now, or the event comes before the next decision: the episode ends.
        info = self._info()
        info["action"] = ACTION_NAMES[action]
        reward = float(ep.rewards[self._i, action])
        if self.referee is not None:
            info["physics"] = self.referee.play(ep, self.sessions[ep.session], self._i, action)
            reward = float(info["physics"]["saved_s"])
        self._done = True
        return self._obs(), reward, True, False, info

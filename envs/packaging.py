"""``hrc_sim/Packaging-v0``: decide when the robot should act while a person packages a box.

The env's documentation (spaces, rewards, episode end, ``info`` keys, arguments, version
history) is :class:`PackagingEnv`'s docstring, in Gymnasium's form.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hrc_sim.envs.episodes import DECISION_FRAMES, Episode, Session, build_episodes
from hrc_sim.human.mocap.styles import DEFAULT_MOTION
from hrc_sim.work.behavior import BT_DIM
from hrc_sim.work.task import ACTION_NAMES, N_ACTIONS, WAIT
from hrc_sim.work.timing import RewardModel, make_reward_model

MODES = ("fast", "physics")
FRAME_BOUND_M = 20.0  # joint positions lie inside the room (metres from the robot)


REWARDS = ("timing", "nominal-timing", "fixed")
"""The reward models by name: the measured durations less the safety layer's holds predicted
for each session (:class:`hrc_sim.robot.holds.SafeTimingReward`, the default), the measured
durations of the robot alone, nobody near (person-independent), and the paper's Table 1."""


def reward_model(name: str, durations: str | None = None) -> RewardModel:
    """The reward model ``name`` (:data:`REWARDS`), on the shipped durations or ``durations``."""
    if name != "timing":
        return make_reward_model(name, durations)
    from hrc_sim.robot.holds import SafeTimingReward
    from hrc_sim.robot.sweep import load_sweeps

    return SafeTimingReward(make_reward_model("nominal-timing", durations), load_sweeps())


def action_index(action: Any) -> int:
    """``action`` as an index of the action space: an integer (Python, numpy, or a 0-d integer
    array) in 0..5. A bool, a float (2.5 is not action 2) or an index out of range is refused
    with a ValueError, not rounded into another action."""
    value = action.item() if isinstance(action, np.ndarray) and action.ndim == 0 else action
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"action {action!r} is not an integer index of Discrete({N_ACTIONS})")
    if not 0 <= value < N_ACTIONS:
        raise ValueError(f"action {value} out of range 0..{N_ACTIONS - 1}")
    return int(value)


def observation_at(session: Session, ep: Episode, i: int) -> dict[str, np.ndarray]:
    """The observation at decision ``i`` of episode ``ep`` (a phase of ``session``): what
    :meth:`PackagingEnv.reset` and :meth:`PackagingEnv.step` return there."""
    frames = session.frames
    end = int(ep.decision_frames[i])
    window = frames[end - DECISION_FRAMES:end]
    if window.shape[0] < DECISION_FRAMES:  # a clip shorter than a window: repeat frame 0
        pad = np.repeat(frames[:1], DECISION_FRAMES - window.shape[0], axis=0)
        window = np.concatenate([pad, window])
    return {"frames": np.array(window, dtype=np.float32), "bt": ep.bt[i].copy()}


def info_at(ep: Episode, index: int, i: int) -> dict[str, Any]:
    """The ``info`` of decision ``i`` of episode ``ep`` (``index`` in the env's episodes), as
    :meth:`PackagingEnv.reset` and :meth:`PackagingEnv.step` return it before the last step."""
    return {"t_b": float(ep.t_b[i]), "phase": ep.kind, "episode_index": int(index),
            "truth": {"box_type": ep.truth.box_type, "position": ep.truth.position,
                      "next": ep.truth.next},
            "rewards_now": ep.rewards[i].copy(), "decision": int(i)}


class PackagingEnv(gym.Env):
    """Decide when the robot should act, and how, while a person packages a box.

    ## Description
    A person packages a box at a table with a YuMi robot, phase by phase (see
    :mod:`hrc_sim.work.task`): in the box phase the person picks a box of type k and places it at
    position p (the robot should bring item k to p), in a bubble phase puts an air-bubble sheet
    into the box (the robot should bring another item k), in the wrap phase picks up the tape
    (the robot should lift the box). The reactive behaviour tree starts the robot at each
    phase's event (the barcode read, the sheet placed, the tape picked up); an agent that reads
    the person's motion can commit the robot earlier and save time, or commit it wrongly and
    lose time. One episode is one phase of one session. Every ``N = 25`` suit frames
    (0.25 s at the default data set's 100 fps) the agent sees the last N frames of the person's
    full-body motion and the behaviour tree's state, and either waits or commits the robot to a
    proactive skill.

    ## Action Space
    ``Discrete(6)``:

    - 0: wait (the next decision comes N frames later)
    - 1: ``item1_L``, item 1 into the box at the left position
    - 2: ``item1_R``, item 1 into the box at the right position
    - 3: ``item2_L``, item 2 into the box at the left position
    - 4: ``item2_R``, item 2 into the box at the right position
    - 5: ``lift``, lift the box

    Outside the box phase the box's position is known, so an item action's position part is
    ignored there. An action is an integer (numpy integers and 0-d integer arrays too); a float
    (2.5), a bool or an index outside 0..5 is refused with a ValueError.

    ## Observation Space
    ``Dict`` with two ``float32`` entries:

    - ``"frames"``: ``Box(-20, 20, (N, J, 3))``, the last N suit frames, world joint positions
      in metres, z up (J = 21 joints in the default data set). A window before the clip's first
      N frames repeats frame 0.
    - ``"bt"``: ``Box(0, 1, (10,))``, the behaviour tree's state
      (:func:`hrc_sim.work.behavior.bt_state`): stage one-hot (waiting for a box, a box on the
      table), the barcode's box type one-hot and position one-hot (zeros until read), the value
      node's status one-hot.

    Use ``gymnasium.wrappers.FlattenObservation`` for a flat ``Box(N * J * 3 + 10,)``.

    ## Rewards
    Seconds saved (positive) or lost (negative) against the reactive plan, paid once, at the
    step that ends the episode; every earlier (wait) step earns 0, and waiting until the event
    earns 0. The reward model is ``reward="timing"`` (the default: durations of YuMi's skills
    measured in physics, less the safety layer's holds forecast against this session's person;
    :mod:`hrc_sim.robot.holds`), ``"nominal-timing"`` (the same durations with nobody near) or
    ``"fixed"`` (the paper's Table 1, ``±min(t_b, cap)`` with caps of 3.5 to 4.5 s); see
    :mod:`hrc_sim.work.timing`. The timing model also forecasts each action's contacts
    (``env.episodes[k].contacts``), on every split but ``"train"``, which trains on rewards.
    In ``mode="physics"`` the reward is what the closed-loop MuJoCo referee measures instead.

    ## Starting State
    A phase of a session of the split drawn uniformly with ``self.np_random``
    (``split="train"`` or ``"test"``; test partners are never trained on), at its first
    decision. ``reset(options={"episode": i})`` picks episode ``i`` of ``self.episodes``.

    ## Episode End
    - Termination: the robot acts (any action but wait), or the agent waits at the last
      decision before the phase's event (the behaviour tree triggers the robot anyway).
    - Truncation: never by the env. Episodes last about 20 to 100 decisions (5 to 25 s) in the
      default data set; ``gymnasium.make(..., max_episode_steps=k)`` adds a ``TimeLimit``.

    ## Information
    ``reset()`` and ``step()`` return an ``info`` dict with these keys; none is a key that
    Gymnasium's wrappers, vector envs or RL libraries' monitors reserve (``episode``,
    ``_episode``, ``final_obs``, ``final_info``, ``TimeLimit.truncated``,
    ``terminal_observation``, ``is_success``, or any key starting with ``_``):

    - ``"t_b"`` (float): seconds from this decision to the phase's event (how early acting now is).
    - ``"phase"`` (str): ``"box"``, ``"bubble"`` or ``"wrap"``.
    - ``"episode_index"`` (int): this episode's index in ``self.episodes``; pass it to
      ``reset(options={"episode": i})`` to replay the episode.
    - ``"truth"`` (dict): the session's ``box_type`` (1 or 2), ``position`` (``"L"``/``"R"``)
      and the ``next`` phase.
    - ``"rewards_now"`` (``(6,)`` float32): what each action would earn at this decision.
    - ``"decision"`` (int): this decision's index in the episode.
    - ``"action"`` (str, last step only): the name of the action that ended the episode.
    - ``"physics"`` (dict, last step in ``mode="physics"`` only): the referee's report
      (:meth:`envs.physics.PhysicsReferee.play`), its ``saved_s`` the reward.

    ``truth`` and ``rewards_now`` are privileged: for analysis and oracles, not for the agent.

    ## Arguments
    ```python
    import gymnasium as gym
    from hrc_sim import envs  # registers hrc_sim/Packaging-v0

    env = gym.make("hrc_sim/Packaging-v0", reward="timing", split="train")
    ```

    - ``reward``: ``"timing"``, ``"nominal-timing"``, ``"fixed"`` or a
      :class:`hrc_sim.work.timing.RewardModel`.
    - ``split``: ``"train"``, ``"test"`` or ``"all"`` (partners split apart).
    - ``data``: None for the default synthetic data set, generated and cached on first use, or
      a folder of ``session_*.bvh`` files with a ``.json`` annotation beside each.
    - ``sessions``, ``seed``: size and seed of the default data set (200, 0).
    - ``durations``: a ``durations.json`` for the timing model (None: the shipped one).
    - ``mode``: ``"fast"`` (precomputed rewards, thousands of steps per second) or
      ``"physics"`` (every final action played in MuJoCo).
    - ``session_list``: ready :class:`envs.episodes.Session` objects instead of ``data``.
    - ``motion``: the generator's motion style of the synthetic set ("v1" or "v2",
      :mod:`hrc_sim.human.mocap.styles`; default its ``DEFAULT_MOTION``); ignored with ``data`` or
      ``session_list``.
    - ``safety``: in ``mode="physics"``, ``"pfl"`` (the default: the safety layer of
      :mod:`hrc_sim.robot.guard` caps and holds the robot near the person) or ``"off"``
      (the robot as planned).
    - ``forecast``: whether episodes carry the reward model's contact forecast
      (``Episode.contacts``, :class:`hrc_sim.robot.holds.SafeTimingReward`); None, the
      default: everywhere but the training split, which is read for its rewards only.

    ## Version History
    - v0: first release (hrc_sim 0.1.0).
        - ``info["episode"]`` renamed ``info["episode_index"]``: ``RecordEpisodeStatistics`` and
          the RL libraries' monitors reserve ``info["episode"]`` and failed on the env.
          Observations, actions, rewards and episode ends are unchanged, so results measured
          under v0 stay comparable and the id stays ``v0``.
    """

    metadata = {"render_modes": [], "render_fps": 4}

    def __init__(self, reward: str | RewardModel = "timing", split: str = "train",
                 data: str | None = None, sessions: int = 200, seed: int = 0,
                 durations: str | None = None, mode: str = "fast",
                 session_list: list[Session] | None = None,
                 motion: str = DEFAULT_MOTION, safety: str = "pfl",
                 forecast: bool | None = None) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
        if mode == "physics":
            from hrc_sim.envs.physics import (
                PhysicsReferee,  # heavy: MuJoCo scene with robot and human
            )

            self.referee: Any = PhysicsReferee(safety=safety)
        else:
            self.referee = None
        self.mode = mode
        self.reward_model = (reward_model(reward, durations) if isinstance(reward, str)
                             else reward)
        if forecast is None:  # training reads rewards only
            forecast = session_list is not None or split != "train"
        if session_list is None:
            from hrc_sim.envs.data import load_sessions

            session_list = load_sessions(data=data, split=split, sessions=sessions, seed=seed,
                                         motion=motion)
        self.sessions = session_list
        self.episodes: list[Episode] = build_episodes(self.sessions, self.reward_model,
                                                      forecast=forecast)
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
        return observation_at(self.sessions[self._ep.session], self._ep, self._i)

    def _info(self) -> dict[str, Any]:
        return info_at(self._ep, self._episode_index, self._i)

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
        action = action_index(action)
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

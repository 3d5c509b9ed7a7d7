"""Episodes of the packaging task, precomputed: one per (session, phase), with every decision.

The person's motion does not depend on what the robot does, and an episode ends as soon as the
robot acts, so everything an episode can yield is known in advance: the decision frames, how early
each decision is (``t_b``), the reward every action would earn at each decision, and the
behaviour tree's state. The gymnasium env and the trainer both index this table, which is why
the fast mode is fast.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from py_trees.common import Status

from hrc_sim.util.atomic import atomic_path
from hrc_sim.util.cli import progress_bar, progress_shown
from hrc_sim.util.pool import fill_in_workers
from hrc_sim.work.behavior import BT_DIM, bt_state
from hrc_sim.work.task import DECISION_FRAMES, N_ACTIONS, PhaseKind, Truth
from hrc_sim.work.task import decision_frames as decision_grid
from hrc_sim.work.timing import RewardModel

__all__ = ["DECISION_FRAMES", "Episode", "Session", "build_episodes", "windows"]


@dataclass
class Session:
    """One recorded (or generated) session: suit frames and the annotated phases."""

    name: str
    partner: str
    fps: float
    frames: np.ndarray  # (T, J, 3) float32 world joint positions, metres, z up
    phases: list[dict]  # the annotation's phases (kind, start_s, end_s, event_s, truth)
    path: str | None = None  # the session's BVH file (its .json beside it), for physics mode


@dataclass
class Episode:
    """One phase as an RL episode: its decisions and what each action would earn at each."""

    session: int
    phase_index: int
    kind: PhaseKind
    truth: Truth
    start_s: float
    event_s: float
    decision_frames: np.ndarray  # (D,) int: index one past the last frame seen at decision i
    t_b: np.ndarray  # (D,) float: event_s - decision time
    rewards: np.ndarray  # (D, A) float32: reward of each action at decision i (wait = 0)
    bt: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, BT_DIM)))
    contacts: np.ndarray | None = field(repr=False, default=None)
    """(D, A) bool: the action taken at decision i ends in a robot-person contact, where the
    reward model forecasts contacts (``episode_contacts``); None elsewhere."""

    @property
    def n_decisions(self) -> int:
        return int(self.decision_frames.shape[0])


def _truth(raw: dict) -> Truth:
    return Truth(int(raw["box_type"]), str(raw["position"]), raw["next"])


def build_episodes(sessions: Sequence[Session], reward: RewardModel,
                   decision_frames: int = DECISION_FRAMES, forecast: bool = True
                   ) -> list[Episode]:
    """All episodes with at least one decision before their event, in session order (a
    per-session reward model's first build, which takes minutes, draws a bar; it runs on
    every core where many sessions are new: :func:`fill_session_rewards`). ``forecast``:
    the model's contact forecast too, where it has one (``Episode.contacts``; else None)."""
    episodes: list[Episode] = []
    filled = fill_session_rewards(reward, sessions, decision_frames, forecast)
    bar = progress_bar(len(sessions), f"{getattr(reward, 'name', 'reward')} rewards",
                       unit="session", enabled=hasattr(reward, "episode_rewards") and not filled)
    for s_idx, session in enumerate(sessions):
        known: Truth | None = None  # what the barcode told the robot in this session
        per_session = SessionRewards(reward, session) if hasattr(reward, "episode_rewards") \
            else None
        n_frames = session.frames.shape[0]
        for p_idx, phase in enumerate(session.phases):
            kind: PhaseKind = phase["kind"]
            truth = _truth(phase["truth"])
            start, event = float(phase["start_s"]), float(phase["event_s"])
            frames = decision_grid(start, event, session.fps, n_frames, decision_frames)
            if kind == "box":
                known = None
            if frames.size:
                t_b = event - frames / session.fps
                contacts = None
                if per_session is not None:
                    rewards = per_session.phase(p_idx, kind, truth, start, event,
                                                frames / session.fps)
                    contacts = per_session.contacts(p_idx, kind, truth, start, event,
                                                    frames / session.fps) if forecast else None
                else:
                    rewards = np.array([[reward.reward(kind, truth, a, tb)
                                         for a in range(N_ACTIONS)] for tb in t_b],
                                       dtype=np.float32)
                stage = "box" if kind == "box" else "after_box"
                bts = [bt_state(stage, known.box_type if known else None,
                                known.position if known else None,
                                Status.INVALID if i == 0 else Status.FAILURE)
                       for i in range(frames.size)]
                episodes.append(Episode(s_idx, p_idx, kind, truth, start, event, frames, t_b,
                                        rewards, np.stack(bts), contacts))
            if kind == "box":
                known = truth
        if per_session is not None:
            per_session.save()
        bar.update(1)
    bar.close()
    return episodes


PARALLEL_FROM = 8
"""New sessions from which :func:`fill_session_rewards` starts worker processes (each costs
seconds to start)."""


def fill_session(reward: Any, session: Session, decision_frames: int = DECISION_FRAMES,
                 forecast: bool = True) -> None:
    """Worker: one session's rewards (and ``forecast``: contact forecast) built, which writes
    what was not cached yet to the cache."""
    with progress_shown(False):
        build_episodes([session], reward, decision_frames, forecast)


def fill_session_rewards(reward: Any, sessions: Sequence[Session],
                         decision_frames: int = DECISION_FRAMES,
                         forecast: bool | Sequence[bool] = True) -> bool:
    """Build the cached rewards of ``sessions`` not cached yet on one worker process per core
    (:func:`hrc_sim.util.pool.fill_in_workers`), with a bar; False (nothing done) where it
    starts none (fewer than :data:`PARALLEL_FROM` new, one core: the caller's loop builds
    them; or where the model's rewards do not depend on the session: no ``episode_rewards``).
    ``forecast``: the contact forecast too, for all of them or per session."""
    if not hasattr(reward, "episode_rewards"):
        return False
    flags = [forecast] * len(sessions) if isinstance(forecast, bool) else list(forecast)
    todo = [(reward, s, decision_frames, f) for s, f in zip(sessions, flags, strict=True)
            if not session_rewards_path(reward, s).is_file()]
    return fill_in_workers(fill_session, todo, PARALLEL_FROM,
                           f"{getattr(reward, 'name', 'reward')} rewards")


def session_rewards_path(reward: Any, session: Session) -> Path:
    """The cache file of ``session``'s rewards under ``reward``: a hash of the session's frames
    and phases and the model's ``fingerprint``."""
    digest = hashlib.blake2b(np.ascontiguousarray(session.frames).tobytes(), digest_size=16)
    digest.update(json.dumps(session.phases, sort_keys=True, default=str).encode())
    digest.update(reward.fingerprint.encode())
    return rewards_cache_dir() / f"{digest.hexdigest()}.npz"


class SessionRewards:
    """A session-dependent reward model's rewards (``episode_rewards``, e.g.
    :class:`hrc_sim.robot.holds.SafeTimingReward`) of one session's phases, cached on disk
    (:func:`session_rewards_path`)."""

    def __init__(self, reward: Any, session: Session) -> None:
        self.reward, self.session = reward, session
        self.path = session_rewards_path(reward, session)
        self._capsules: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._new: dict[str, np.ndarray] = {}
        self._cached: dict[str, np.ndarray] = {}
        if self.path.is_file():
            try:
                with np.load(self.path) as z:
                    self._cached = {k: z[k] for k in z.files}
            except (OSError, ValueError):
                self.path.unlink(missing_ok=True)

    def phase(self, index: int, kind: PhaseKind, truth: Truth, start_s: float, event_s: float,
              decisions_s: np.ndarray) -> np.ndarray:
        """(D, A) float32: the phase's rewards, from the cache or computed."""
        return self._get(f"phase{index}", self.reward.episode_rewards, kind, truth, start_s,
                         event_s, decisions_s)

    def contacts(self, index: int, kind: PhaseKind, truth: Truth, start_s: float,
                 event_s: float, decisions_s: np.ndarray) -> np.ndarray | None:
        """(D, A) bool: the phase's contact forecast (cached like the rewards), or None where
        the model has none (no ``episode_contacts``)."""
        compute = getattr(self.reward, "episode_contacts", None)
        if compute is None:
            return None
        return self._get(f"contact{index}", compute, kind, truth, start_s, event_s,
                         decisions_s).astype(bool)

    def _get(self, key: str, compute: Any, kind: PhaseKind, truth: Truth, start_s: float,
             event_s: float, decisions_s: np.ndarray) -> np.ndarray:
        got = self._cached.get(key)
        if got is not None and got.shape == (len(decisions_s), N_ACTIONS):
            return got
        if self._capsules is None:
            from hrc_sim.human.mocap.capsules import body_capsules

            self._capsules = body_capsules(self.session.frames)
        out = compute(self._capsules, self.session.fps, kind, truth, start_s, event_s,
                      decisions_s)
        self._new[key] = out
        return out

    def forecast_cached(self) -> bool:
        """Whether the cache holds a contact forecast for every phase whose rewards it holds."""
        phases = [key[len("phase"):] for key in self._cached if key.startswith("phase")]
        return bool(phases) and all(f"contact{p}" in self._cached for p in phases)

    def save(self) -> None:
        """Write the phases computed now (with the cached ones) atomically; a cache that
        cannot be written only costs the computation next time."""
        if not self._new:
            return
        try:
            with atomic_path(self.path, suffix=".npz") as tmp:
                np.savez(tmp, **{**self._cached, **self._new})
        except OSError:
            pass


def rewards_cache_dir() -> Path:
    """Where session-dependent rewards are cached (``$HRC_SIM_CACHE/rewards``)."""
    from hrc_sim.human.mocap.dataset import cache_root

    return cache_root() / "rewards"


def windows(session: Session, episode: Episode,
            decision_frames: int = DECISION_FRAMES) -> np.ndarray:
    """The suit frames seen at each decision: (D, N, J, 3) float32."""
    idx = episode.decision_frames[:, None] - decision_frames + np.arange(decision_frames)[None]
    return session.frames[np.clip(idx, 0, session.frames.shape[0] - 1)]

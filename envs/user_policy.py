"""A policy of one's own, on the env's own spaces, played exactly as the built-in policies are.

The protocol (:class:`Policy`): an object with

- ``reset()``, called before the first decision of every episode, and
- ``act(observation, info) -> action``, called at every decision with the observation and the
  ``info`` that :class:`envs.packaging.PackagingEnv` gives there (``reset()`` at the first
  decision, ``step(0)`` after a wait), returning an action of its ``Discrete(6)`` space.

It may keep state between decisions (a recurrent policy's hidden state), cleared by ``reset()``.
:class:`EpisodePolicyAdapter` turns such an object into an episode policy
``(episode, decision, rng) -> action``, the form :func:`envs.evaluation.evaluate_episodes` and
:func:`~envs.evaluation.evaluate_physics` play, so that a user's policy is scored on the same
episodes, by the same code, as ``reactive``, ``random`` and ``oracle``. ``info``'s ``truth`` and
``rewards_now`` are privileged, as in the env: an oracle may read them, an agent should not.

A bad policy is refused in one line (:class:`PolicyError`, a ``ValueError``): an action outside
the action space or NaN names the episode and the decision; an exception raised by the policy
is given with its type, its message and the episode.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from hrc_sim.envs.episodes import Episode
from hrc_sim.envs.packaging import action_index, info_at, observation_at


@runtime_checkable
class Policy(Protocol):
    """What ``python -m hrc_sim.evaluate --policy-module`` plays."""

    def reset(self) -> None:
        """Forget the last episode (called before each episode's first decision)."""

    def act(self, observation: dict[str, np.ndarray], info: dict[str, Any]) -> Any:
        """The action at this decision: an integer index of ``Discrete(6)``."""


class PolicyError(ValueError):
    """A policy that breaks the protocol, or raised while playing: one line saying where."""


def check_policy(obj: Any, name: str) -> Policy:
    """``obj`` if it has callable ``reset`` and ``act``; else a :class:`PolicyError` naming
    ``name`` and what is missing."""
    missing = [m for m in ("reset", "act") if not callable(getattr(obj, m, None))]
    if missing:
        raise PolicyError(f"{name}: the object ({type(obj).__name__}) lacks "
                          f"{' and '.join(f'{m}()' for m in missing)}; a policy has reset() "
                          "and act(observation, info) -> action")
    return obj


class EpisodePolicyAdapter:
    """A :class:`Policy` as an episode policy ``(episode, decision, rng) -> action`` on
    ``env``'s episodes (the rng is unused: the policy keeps its own randomness)."""

    def __init__(self, policy: Policy, env: Any, name: str) -> None:
        self.policy = check_policy(policy, name)
        self.env = env
        self.name = name
        self._index = {id(ep): k for k, ep in enumerate(env.episodes)}

    def _where(self, ep: Episode, i: int) -> str:
        session = self.env.sessions[ep.session].name
        return f"episode {self._index[id(ep)]} ({session}, {ep.kind} phase), decision {i}"

    def __call__(self, ep: Episode, i: int, rng: np.random.Generator) -> int:
        index = self._index[id(ep)]
        try:
            if i == 0:
                self.policy.reset()
            action = self.policy.act(observation_at(self.env.sessions[ep.session], ep, i),
                                     info_at(ep, index, i))
        except Exception as exc:  # the user's code: its error, with where it happened
            text = " ".join(str(exc).split())
            raise PolicyError(f"{self.name} raised {type(exc).__name__}"
                              f"{': ' + text if text else ''} at {self._where(ep, i)}") from exc
        try:
            return action_index(action)
        except ValueError as exc:
            raise PolicyError(f"{self.name} at {self._where(ep, i)}: {exc}") from None


__all__ = ["EpisodePolicyAdapter", "Policy", "PolicyError", "check_policy"]

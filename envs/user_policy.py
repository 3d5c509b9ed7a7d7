"""A policy of one's own, on the env's own spaces, played exactly as the built-in policies are.

A :class:`Policy` has ``reset()`` (before every episode) and ``act(observation, info) ->
action`` (at every decision); :class:`EpisodePolicyAdapter` plays it on the same episodes, by
the same code, as ``reactive``, ``random`` and ``oracle``. A bad action or a policy's exception
is refused in one line (:class:`PolicyError`). The protocol: docs/design.md §15.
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

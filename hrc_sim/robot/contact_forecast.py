"""Whether the robot's run for an action will touch the person, forecast without physics.

The referee's contacts are nearly all the person walking into a robot that holds still: held by
the safety layer in front of the person, or holding the box up while it waits for the event.
:func:`trace_contact` plays the skills of the robot's program (a trace of
:func:`hrc_sim.robot.holds.program_end`) forward on a phase clock's grid, holding and backing
away as the layer does, and asks whether the person's capsules reach the arm's body spheres
(``SweptSkill.body``) where it stands still. Rules and constants: docs/design.md §19.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hrc_sim.work.task import PhaseKind

HOLD_CONTACT_M = {"box": -0.03, "bubble": 0.0, "wrap": 0.0}
"""Per phase: a hold with the person's capsules this close to the arm's body spheres is a
contact (negative: reaching that far into them). In the box phase the referee's robot gets out
of the way of a person who only grazes its held pose; one reaching 0.03 m into it is struck
(the middle of the plateau, 0 to 0.05 m, of the referee's trials of seeds 0-2)."""
STILL_CONTACT_M = 0.06
"""The robot holding the box up until the event, the person this close to its arms' spheres:
a contact (the box between the grippers is no robot geom, the person reaches around it)."""
SEEN_M = 0.3
"""Poses whose tool is farther than this from the person are not checked sphere by sphere."""


def paired_gaps(spheres: np.ndarray, a: np.ndarray, b: np.ndarray,
                radius: np.ndarray) -> np.ndarray:
    """(P,) the smallest gap between pose ``p``'s spheres ((P, S, 4)) and frame ``p``'s capsules
    (``a``, ``b``: (P, C, 3); ``radius``: (C,)), surface to surface."""
    c = spheres[:, :, None, :3]  # (P, S, 1, 3)
    ab = (b - a)[:, None]  # (P, 1, C, 3)
    ca = c - a[:, None]
    t = np.clip((ca * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    d = np.linalg.norm(ca - t[..., None] * ab, axis=-1) - radius - spheres[:, :, 3, None]
    return d.min(axis=(1, 2))


def _body_gap(clock: Any, variant: str, poses: list[tuple[int, int]]) -> float:
    """The person's smallest gap to ``variant``'s body spheres over ``poses`` (sample, frame)."""
    if not poses:
        return math.inf
    body = clock.sweeps[variant].body
    if body is None:
        raise ValueError(f"the sweep of {variant} has no body spheres: remake the sweeps file "
                         "with `python -m hrc_sim.measure --sweeps FILE`")
    ks = np.minimum([p[0] for p in poses], len(body) - 1)
    ts = np.array([p[1] for p in poses])
    return float(paired_gaps(body[ks], clock._a[ts], clock._b[ts], clock._r).min())


def _near(clock: Any, variant: str) -> np.ndarray:
    """(T + 1,) how many frames before each have some sample of ``variant`` within
    :data:`SEEN_M` of the person (a skill that never comes this close holds nothing to check)."""
    key = ("near", variant)
    if key not in clock.memo:
        near = clock.tool_gap(variant).min(axis=0) < SEEN_M
        clock.memo[key] = np.concatenate([[0], np.cumsum(near)])
    return clock.memo[key]  # type: ignore[return-value]


def held_gap(clock: Any, variant: str, start_s: float, end_s: float,
             waits: bool) -> float:
    """The person's smallest gap to the arm's body spheres where ``variant``, started at
    ``start_s`` (ending about ``end_s``), stands still: held where the layer holds it (as
    :meth:`PhaseClock.end` finds), backing away along its path while the person is within the
    back-off clearance and the way back (``lookahead_s``) gains; inf if never held near.
    ``clock``: a :class:`hrc_sim.robot.holds.PhaseClock`."""
    cfg = clock.config
    gap = clock.tool_gap(variant)
    n, frames = gap.shape
    i = min(max(int(math.floor(clock._frame(start_s))), 0), frames)
    key = ("held", variant, i, waits)
    if key in clock.memo:
        return clock.memo[key]  # type: ignore[return-value]
    near = _near(clock, variant)
    hi = min(max(int(math.ceil(clock._frame(end_s))) + n, i), frames)
    poses: list[tuple[int, int]] = []
    if near[hi] != near[i]:
        ahead = clock.ahead_gap(variant)
        last = clock.sweeps[variant].last_path[::clock._stride]
        arrive = clock.wait_gap(variant) if waits else None
        bound = int(round(cfg.hold_max_s / clock.grid_s))
        back_n = max(1, int(round(cfg.lookahead_s / clock.grid_s)))
        j, since = 0, 0
        held = backing = bounded = False
        while j < n and i < frames:
            margin = cfg.resume_margin_m if held else 0.0
            blocked = bool(ahead[j, i] < cfg.yield_clearance_m + margin)
            if arrive is not None and last[j]:
                blocked |= bool(arrive[i] < cfg.wait_clearance_m + margin)
            if bounded:  # past the hold's bound: on until the path is clear once
                bounded, blocked = blocked, False
            if blocked and not held:
                held, since = True, i
            elif not blocked:
                held = False
            if held and i - since >= bound:
                held, bounded = False, True
            if held:
                close = cfg.backoff_clearance_m + (cfg.resume_margin_m if backing else 0.0)
                backing = bool(gap[j, i] < close and j > 0
                               and gap[max(j - back_n, 0), i] > gap[j, i])
                j -= backing
                if gap[j, i] < SEEN_M:
                    poses.append((j, i))
            else:
                backing = False
                j += 1
            i += 1
    out = clock.memo[key] = _body_gap(clock, variant, poses)
    return out


def still_gap(clock: Any, variant: str, from_s: float, to_s: float) -> float:
    """The person's smallest gap to the arm's body spheres at ``variant``'s end pose from
    ``from_s`` to ``to_s`` (the robot holding still there, no backing away)."""
    gap = clock.tool_gap(variant)
    i0 = max(int(clock._frame(from_s)), 0)
    i1 = min(int(math.ceil(clock._frame(to_s))), gap.shape[1])
    k = gap.shape[0] - 1
    return _body_gap(clock, variant, [(k, i) for i in range(i0, i1) if gap[k, i] < SEEN_M])


def trace_contact(clock: Any, phase: PhaseKind, trace: list[tuple[str, float, float, bool]],
                  event_s: float) -> bool:
    """Whether the program of ``trace`` ((variant, start, end, waits) per skill) touches the
    person: a hold (in a phase of :data:`HOLD_CONTACT_M`) or the wait with the box held up
    (a ``lift`` until the next skill or the event) where the person's capsules reach the
    arm's body spheres."""
    limit = HOLD_CONTACT_M[phase]
    for n, (v, t0, t1, waits) in enumerate(trace):
        if limit is not None and held_gap(clock, v, t0, t1, waits) < limit:
            return True
        if v.split("@")[0] == "lift":
            nxt = trace[n + 1][1] if n + 1 < len(trace) else event_s
            if nxt > t1 and still_gap(clock, v, t1, nxt) < STILL_CONTACT_M:
                return True
    return False


__all__ = ["HOLD_CONTACT_M", "SEEN_M", "STILL_CONTACT_M", "held_gap", "paired_gaps",
           "still_gap", "trace_contact"]

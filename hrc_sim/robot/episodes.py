"""Measurement episodes: chains of skills that produce one trial of each skill variant.

A skill that starts from a held item needs the state the previous skill left, so the variants
are measured in chains (``pick_place``, ``pick_reroute_return``, ``lift_unlift``), each a fresh,
jittered scene whose jitter is seeded by the episode alone, so results do not depend on the
order or the process that runs them. Which chain measures what: docs/design.md §17.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from hrc_sim.robot.skills import SkillResult, SkillWorld
from hrc_sim.robot.waypoints import LIFT, PLACE, READY, REROUTE, RETURN, UNLIFT
from hrc_sim.work.task import ITEMS, POSITIONS
from hrc_sim.work.timing import place_variant, ready_variant, reroute_variant, return_variant

EpisodeKind = Literal["pick_place", "pick_reroute_return", "lift_unlift"]
KINDS: tuple[EpisodeKind, ...] = ("pick_place", "pick_reroute_return", "lift_unlift")


def _other(p: str) -> str:
    return "R" if p == "L" else "L"


@dataclass(frozen=True)
class EpisodeSpec:
    """One measurement episode: its kind, item or box type ``k``, position ``p``, trial ``t``."""

    kind: EpisodeKind
    k: int
    p: str
    t: int

    def rng(self, seed: int) -> np.random.Generator:
        """The episode's own random generator."""
        return np.random.default_rng([seed, KINDS.index(self.kind), self.k,
                                      POSITIONS.index(self.p), self.t])


def episode_specs(trials: int) -> list[EpisodeSpec]:
    """Every episode that ``trials`` trials per variant need (docs/design.md §17)."""
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    specs = [EpisodeSpec("pick_place", k, p, t) for k in ITEMS for p in POSITIONS
             for t in range(trials)]
    specs += [EpisodeSpec("pick_reroute_return", k, POSITIONS[(t + k) % 2], t) for k in ITEMS
              for t in range(trials)]
    specs += [EpisodeSpec("lift_unlift", 1 + t % 2, POSITIONS[(t // 2) % 2], t)
              for t in range(trials)]
    return specs


def _failed(skill: str, why: str) -> SkillResult:
    return SkillResult(skill, False, 0.0, 0.0, 0.0, why)


def run_episode(world: SkillWorld, spec: EpisodeSpec, seed: int | None) -> dict[str, SkillResult]:
    """Run one episode in a freshly jittered scene (``seed`` None: the nominal poses); the
    results keyed by skill variant."""
    rng = None if seed is None else spec.rng(seed)
    k, p, q = spec.k, spec.p, _other(spec.p)
    item = f"item{k}_{spec.t % world.layout.items_per_bin}"
    if spec.kind == "pick_place":
        world.reset(rng, box=(k, p))
        ctx = world.context(k, item, p, box_k=k)
        ready = world.run(READY, ctx)
        if ready.success:
            place = world.run(PLACE, ctx, start=world.plan_end(READY, ctx))
        else:
            place = _failed("place", f"not attempted: {ready.reason}")
        return {ready_variant(k, p): ready, place_variant(k, p): place}
    if spec.kind == "pick_reroute_return":
        world.reset(rng, box=(k, q))
        ctx = world.context(k, item, p, box_k=k, p_to=q)
        ready = world.run(READY, ctx)
        if not ready.success:
            why = f"not attempted: ready failed: {ready.reason}"
            return {reroute_variant(p, q): _failed("reroute", why),
                    return_variant(k): _failed("return", why)}
        hover_p = world.plan_end(READY, ctx)
        reroute = world.run(REROUTE, ctx, start=hover_p)
        if not reroute.success:
            return {reroute_variant(p, q): reroute,
                    return_variant(k): _failed("return", f"not attempted: {reroute.reason}")}
        back = replace(ctx, p=q, p_to=None)  # hovering over q now; the slot stays the original
        returned = world.run(RETURN, back, start=world.plan_end(REROUTE, ctx, start=hover_p))
        return {reroute_variant(p, q): reroute, return_variant(k): returned}
    world.reset(rng, box=(k, p))
    ctx = world.context(k, None, p, box_k=k)
    lift = world.run(LIFT, ctx)
    if lift.success:
        unlift = world.run(UNLIFT, ctx, start=world.plan_end(LIFT, ctx))
    else:
        unlift = _failed("unlift", f"not attempted: {lift.reason}")
    return {"lift": lift, "unlift": unlift}

"""Each skill's swept tool: where YuMi's moving grippers are, every suit frame, along a skill.

The safe timing model (:mod:`hrc_sim.robot.holds`) checks these spheres against the person's
recorded body to predict the safety layer's holds without stepping physics. :func:`sweep_skills`
runs the measurement episodes of :mod:`hrc_sim.robot.episodes` once (trial 0, nobody near) and
records, every 10 ms, the spheres the layer itself checks (:func:`hrc_sim.robot.guard.tool_spheres`)
of the arms each skill moves. ``python -m hrc_sim.measure --sweeps FILE`` writes them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrc_sim.assets.yumi import SIDES, TCP_SITES
from hrc_sim.robot.episodes import episode_specs, run_episode
from hrc_sim.robot.executor import Executor
from hrc_sim.robot.grippers import tool_spheres
from hrc_sim.robot.guard import SafetyLayer
from hrc_sim.robot.safety import SafetyMonitor, robot_geoms
from hrc_sim.robot.skills import SkillWorld
from hrc_sim.util.atomic import atomic_path
from hrc_sim.work.timing import SKILL_VARIANTS

FRAME_S = 0.01
"""Seconds between recorded samples (the suit's frame, and the layer's check of the person)."""
MOVED_M = 0.01
"""An arm whose TCP moves farther than this during a skill is one the skill moves."""
DEFAULT_SWEEPS = Path(__file__).parents[1] / "data" / "sweeps.npz"


class SweepError(ValueError):
    """A sweeps file is missing, corrupt or lacks a skill variant."""


@dataclass(frozen=True)
class SweptSkill:
    """One skill variant's moving tool spheres.

    Attributes:
        variant: the skill variant (:data:`hrc_sim.work.timing.SKILL_VARIANTS`).
        spheres: (n, S, 4) float32: centre (m, world) and radius of each sphere, every
            :data:`FRAME_S` from the skill's start to its end.
        last_path: (n,) bool: the samples on the skill's last tracked path (for ``ready``,
            the carry to the pose it waits at).
    """

    variant: str
    spheres: np.ndarray
    last_path: np.ndarray

    @property
    def duration_s(self) -> float:
        return len(self.spheres) * FRAME_S


class _Recorder:
    """Both arms' tool spheres (rows per side: its base geoms, then the TCP sphere), appended
    to :attr:`frames` every suit frame of the executor's steps (:meth:`watch` wraps them)."""

    def __init__(self, world: SkillWorld) -> None:
        m = world.model
        self.model, self.data = m, world.data
        self.tools = {s: tool_spheres(m, robot_geoms(m), s) for s in SIDES}
        self._tcp = {s: m.site(TCP_SITES[s]).id for s in SIDES}
        self._every = max(1, int(round(FRAME_S / m.opt.timestep)))
        self._count = 0
        self.frames: list[np.ndarray] = []
        self.paths: list[int] = []  # per frame: which tracked path (a count of the paths)
        self._executor: Executor | None = None
        self._track: object = None

    def watch(self, executor: Executor) -> None:
        """Record ``executor``'s steps from now on (once per executor)."""
        if getattr(executor, "_swept", False):
            return
        step = executor.step

        def recorded_step(n: int = 1) -> None:
            for _ in range(n):
                step(1)
                self._count += 1
                if self._count % self._every == 0:
                    self._record()

        executor.step = recorded_step  # type: ignore[method-assign]
        executor._swept = True  # type: ignore[attr-defined]
        self._executor = executor

    def _record(self) -> None:
        m, d, rows = self.model, self.data, []
        for s in SIDES:
            geoms, held = self.tools[s]
            rows += [[*d.geom_xpos[g], m.geom_rbound[g]] for g in geoms]
            rows.append([*d.site_xpos[self._tcp[s]], held])
        self.frames.append(np.array(rows, dtype=np.float32))
        track = self._executor.track if self._executor is not None else None
        last = self.paths[-1] if self.paths else -1
        self.paths.append(last + 1 if track is not self._track or last < 0 else last)
        self._track = track


def _moving(spheres: np.ndarray, tools: dict[str, tuple[np.ndarray, float]]) -> np.ndarray:
    """The rows of the arms whose TCP moved more than :data:`MOVED_M` over ``spheres``."""
    keep, row = [], 0
    for s in SIDES:
        n = len(tools[s][0]) + 1
        tcp = spheres[:, row + n - 1, :3]
        if float(np.linalg.norm(tcp - tcp[0], axis=1).max()) > MOVED_M:
            keep += range(row, row + n)
        row += n
    return spheres[:, keep]


def sweep_skills(seed: int = 0) -> dict[str, SweptSkill]:
    """Every skill variant's swept tool, from one measurement trial each (nobody near)."""
    world = SkillWorld()
    world.governor = SafetyLayer(SafetyMonitor(world.model, world.data))  # as measure's
    world.executor.use(world.governor)  # (nobody near: it changes nothing, and tracks paths)
    rec = _Recorder(world)
    run = world.run
    spans: dict[str, tuple[int, int]] = {}  # script name -> its frames

    def recorded_run(script, ctx, start=None):  # noqa: ANN001, ANN202  (SkillWorld.run's)
        rec.watch(world.executor)  # every reset makes a new executor
        first = len(rec.frames)
        result = run(script, ctx, start)
        spans[script.name] = (first, len(rec.frames))
        return result

    world.run = recorded_run  # type: ignore[method-assign]
    sweeps: dict[str, SweptSkill] = {}
    for spec in episode_specs(1):
        spans.clear()
        results = run_episode(world, spec, seed)
        for variant, result in results.items():
            if not result.success:
                raise SweepError(f"{variant}: the sweep's trial failed: {result.reason}")
            a, b = spans[variant.split("_")[0]]  # ready_item1_L: the ready script's run
            paths = np.array(rec.paths[a:b])
            moving = np.flatnonzero(np.diff(paths, prepend=paths[0] - 1))  # each path's first
            last = paths == paths[moving[-1]] if len(moving) else np.ones(len(paths), bool)
            sweeps[variant] = SweptSkill(variant, _moving(np.stack(rec.frames[a:b]), rec.tools),
                                         last)
    missing = [v for v in SKILL_VARIANTS if v not in sweeps]
    if missing:
        raise SweepError(f"no sweep of {', '.join(missing)}")
    return {v: sweeps[v] for v in SKILL_VARIANTS}


def save_sweeps(path: str | os.PathLike[str], sweeps: dict[str, SweptSkill]) -> None:
    """Write the sweeps as one compressed ``.npz`` (atomically)."""
    with atomic_path(Path(path)) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **{v: s.spheres for v, s in sweeps.items()},
                            **{f"{v}.last_path": s.last_path for v, s in sweeps.items()})


def load_sweeps(path: str | os.PathLike[str] = DEFAULT_SWEEPS) -> dict[str, SweptSkill]:
    """Read a sweeps file; every skill variant must be in it."""
    path = Path(path)
    try:
        with np.load(path) as z:
            sweeps = {v: SweptSkill(v, z[v].astype(np.float32), z[f"{v}.last_path"].astype(bool))
                      for v in z.files if "." not in v}
    except (OSError, ValueError, KeyError) as exc:
        raise SweepError(f"{path}: cannot read sweeps ({exc})") from None
    missing = [v for v in SKILL_VARIANTS if v not in sweeps]
    if missing:
        raise SweepError(f"{path}: no sweep of {missing[0]}; regenerate with "
                         "`python -m hrc_sim.measure --sweeps FILE`")
    for v, s in sweeps.items():
        if s.spheres.ndim != 3 or s.spheres.shape[2] != 4 or not len(s.spheres):
            raise SweepError(f"{path}: {v}: expected (n, S, 4) spheres, got {s.spheres.shape}")
    return {v: sweeps[v] for v in SKILL_VARIANTS}


__all__ = ["DEFAULT_SWEEPS", "FRAME_S", "SweepError", "SweptSkill", "load_sweeps",
           "save_sweeps", "sweep_skills"]

"""Each skill's swept tool: where YuMi's moving grippers are, every suit frame, along a skill.

The safe timing model (:mod:`hrc_sim.robot.holds`) checks these spheres against the person's
recorded body to predict the safety layer's holds without stepping physics. :func:`sweep_skills`
runs the measurement episodes of :mod:`hrc_sim.robot.episodes` once (trial 0, nobody near) and
records, every 10 ms, the spheres the layer itself checks (:func:`hrc_sim.robot.guard.tool_spheres`)
of the arms each skill moves. ``python -m hrc_sim.measure --sweeps FILE`` writes them.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from hrc_sim.assets.yumi import SIDES, TCP_SITES
from hrc_sim.robot.episodes import EpisodeSpec, episode_specs, run_episode
from hrc_sim.robot.executor import Executor
from hrc_sim.robot.grippers import tool_spheres
from hrc_sim.robot.guard import SafetyLayer
from hrc_sim.robot.safety import SafetyMonitor, robot_geoms
from hrc_sim.robot.skills import SkillWorld
from hrc_sim.robot.waypoints import READY, RETURN
from hrc_sim.util.atomic import atomic_path
from hrc_sim.work.task import ITEMS, POSITIONS
from hrc_sim.work.timing import SKILL_VARIANTS, return_variant

FRAME_S = 0.01
"""Seconds between recorded samples (the suit's frame, and the layer's check of the person)."""
MOVED_M = 0.01
"""An arm whose TCP moves farther than this during a skill is one the skill moves."""
BODY_EVERY = 4
"""The arm's body spheres are kept every this many samples (every 40 ms: the safe timing
model's grid)."""
BODY_LINKS = ("yumi_link_3", "yumi_link_4", "yumi_link_5", "yumi_link_6", "yumi_link_7",
              "gripper")
"""The bodies of an arm whose collision geoms the body spheres stand for (the links from the
elbow on, and the gripper with its fingers: what the person's hands reach over the table)."""
DEFAULT_SWEEPS = Path(__file__).parents[1] / "data" / "sweeps.npz"


def placed_variant(variant: str, where: str) -> str:
    """The sweep of ``variant`` at a place of the cell: ``lift@box1_R`` (the box of type 1 at
    R), ``return_item2@L`` (the return from over position L, straight after the ready there).
    The skills whose path depends on where the box is, or where the arm comes from, have one
    sweep per such place."""
    return f"{variant}@{where}"


def sweep_specs() -> list[EpisodeSpec]:
    """The measurement episodes the sweeps play: trial 0 of each, then the lifts of the other
    box types and positions (the planner starts from what it planned before: trial 0 first
    keeps its sweeps those of one trial per variant)."""
    specs = [s for s in episode_specs(4) if s.t == 0 or s.kind == "lift_unlift"]
    return sorted(specs, key=lambda s: s.t != 0)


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
        body: (ceil(n / BODY_EVERY), B, 4) float32: the moving arms' collision geoms as
            spheres within them (:func:`geom_spheres`), every :data:`BODY_EVERY` samples;
            the contact forecast (:mod:`hrc_sim.robot.contact_forecast`) checks these.
    """

    variant: str
    spheres: np.ndarray
    last_path: np.ndarray
    body: np.ndarray | None = None

    @property
    def duration_s(self) -> float:
        return len(self.spheres) * FRAME_S


def geom_spheres(model: mujoco.MjModel, geoms: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                      np.ndarray]:
    """Spheres that fill each geom of ``geoms`` (cylinders, capsules, boxes) about its axis:
    the geom each belongs to (N,), its centre in the geom's frame (N, 3) and its radius (N,),
    spaced by their radius. A box's radius is its smallest half-size (its middle one for a
    plate); a cylinder's and a capsule's is theirs (a disc's spheres stick out of its faces)."""
    ids, offsets, radii = [], [], []
    for g in geoms:
        size, kind = model.geom_size[g], int(model.geom_type[g])
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            order = np.argsort(size)
            rho = size[order[1]] if size[order[0]] < size[order[1]] / 2 else size[order[0]]
            axes = [np.linspace(-max(size[i] - rho, 0.0), max(size[i] - rho, 0.0),
                                int(math.ceil(2 * max(size[i] - rho, 0.0) / rho)) + 1)
                    if size[i] > rho else np.zeros(1) for i in range(3)]
            pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        else:  # cylinder or capsule along z: radius size[0], half-length size[1]
            rho = size[0]
            half = size[1] if kind == mujoco.mjtGeom.mjGEOM_CAPSULE else max(size[1] - rho, 0.0)
            z = np.linspace(-half, half, int(math.ceil(2 * half / rho)) + 1)
            pts = np.stack([np.zeros_like(z), np.zeros_like(z), z], -1)
        ids += [g] * len(pts)
        offsets.append(pts)
        radii += [float(rho)] * len(pts)
    return np.array(ids), np.concatenate(offsets), np.array(radii)


def arm_body_geoms(model: mujoco.MjModel, side: str) -> np.ndarray:
    """``side``'s collision geoms of :data:`BODY_LINKS`."""
    robot = robot_geoms(model)
    names = [model.body(b).name for b in model.geom_bodyid[robot]]
    keep = [any(n == f"{link}_{side}" or n.startswith(f"{link}_{side}_") for link in BODY_LINKS)
            for n in names]
    return robot[np.array(keep, bool)]


class _Recorder:
    """Both arms' tool spheres (rows per side: its base geoms, then the TCP sphere), appended
    to :attr:`frames` every suit frame of the executor's steps (:meth:`watch` wraps them)."""

    def __init__(self, world: SkillWorld) -> None:
        m = world.model
        self.model, self.data = m, world.data
        self.tools = {s: tool_spheres(m, robot_geoms(m), s) for s in SIDES}
        self.bodies = {s: geom_spheres(m, arm_body_geoms(m, s)) for s in SIDES}
        self.body: list[np.ndarray] = []  # per frame: both arms' body spheres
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
        body = []
        for s in SIDES:
            ids, off, rad = self.bodies[s]
            centre = d.geom_xpos[ids] + np.einsum("nij,nj->ni", d.geom_xmat[ids].reshape(-1, 3, 3),
                                                  off)
            body.append(np.column_stack([centre, rad]))
        self.body.append(np.concatenate(body).astype(np.float32))
        track = self._executor.track if self._executor is not None else None
        last = self.paths[-1] if self.paths else -1
        self.paths.append(last + 1 if track is not self._track or last < 0 else last)
        self._track = track


def _moving(spheres: np.ndarray, tools: dict[str, tuple[np.ndarray, float]]) -> list[str]:
    """The arms whose TCP moved more than :data:`MOVED_M` over ``spheres``."""
    moved, row = [], 0
    for s in SIDES:
        n = len(tools[s][0]) + 1
        tcp = spheres[:, row + n - 1, :3]
        if float(np.linalg.norm(tcp - tcp[0], axis=1).max()) > MOVED_M:
            moved.append(s)
        row += n
    return moved


def _rows(sides: list[str], counts: dict[str, int]) -> list[int]:
    """The rows of ``sides`` in a recorded frame whose arms have ``counts`` rows each."""
    keep, row = [], 0
    for s in SIDES:
        if s in sides:
            keep += range(row, row + counts[s])
        row += counts[s]
    return keep


def sweep_skills() -> dict[str, SweptSkill]:
    """Every skill variant's swept tool, from one trial each in the nominal scene (nobody near,
    nothing jittered: the closed-loop world's poses), and the :func:`placed_variant` sweeps."""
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
    for spec in sweep_specs():
        spans.clear()
        for variant, result in run_episode(world, spec, None).items():
            if not result.success:
                raise SweepError(f"{variant}: the sweep's trial failed: {result.reason}")
            swept = _swept(rec, variant, *spans[variant.split("_")[0]])  # ready_item1_L: ready's
            if spec.kind == "lift_unlift":
                name = placed_variant(variant, f"box{spec.k}_{spec.p}")
                sweeps[name] = SweptSkill(name, swept.spheres, swept.last_path, swept.body)
            if spec.t == 0:
                sweeps[variant] = swept
    for k in ITEMS:  # the wrong item's way back: its ready, then the return from there
        for p in POSITIONS:
            spans.clear()
            name = placed_variant(return_variant(k), p)
            _ready_return(world, k, p, name)
            sweeps[name] = _swept(rec, name, *spans["return"])
    missing = [v for v in SKILL_VARIANTS if v not in sweeps]
    if missing:
        raise SweepError(f"no sweep of {', '.join(missing)}")
    return {v: sweeps[v] for v in (*SKILL_VARIANTS, *sorted(v for v in sweeps if "@" in v))}


def _ready_return(world: SkillWorld, k: int, p: str, name: str) -> None:
    """Item ``k``'s ready over ``p`` (box ``k`` there) and its return straight from there, as
    the closed-loop world plays a wrong item."""
    world.reset(None, box=(k, p))
    ctx = world.context(k, f"item{k}_0", p, box_k=k)
    for script, start in ((READY, None), (RETURN, world.plan_end(READY, ctx))):
        result = world.run(script, ctx, start)
        if not result.success:
            raise SweepError(f"{name}: the sweep's {script.name} failed: {result.reason}")


def _swept(rec: _Recorder, variant: str, a: int, b: int) -> SweptSkill:
    """``variant``'s sweep from the recorder's frames ``a`` to ``b``: the moving arms' rows."""
    paths = np.array(rec.paths[a:b])
    moving = np.flatnonzero(np.diff(paths, prepend=paths[0] - 1))  # each path's first
    last = paths == paths[moving[-1]] if len(moving) else np.ones(len(paths), bool)
    frames = np.stack(rec.frames[a:b])
    moved = _moving(frames, rec.tools)
    tool = _rows(moved, {s: len(rec.tools[s][0]) + 1 for s in SIDES})
    body = _rows(moved, {s: len(rec.bodies[s][0]) for s in SIDES})
    return SweptSkill(variant, frames[:, tool], last,
                      np.stack(rec.body[a:b:BODY_EVERY])[:, body])


def save_sweeps(path: str | os.PathLike[str], sweeps: dict[str, SweptSkill]) -> None:
    """Write the sweeps as one compressed ``.npz`` (atomically)."""
    with atomic_path(Path(path)) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **{v: s.spheres for v, s in sweeps.items()},
                            **{f"{v}.last_path": s.last_path for v, s in sweeps.items()},
                            **{f"{v}.body": s.body.astype(np.float16) for v, s in sweeps.items()
                               if s.body is not None})


def load_sweeps(path: str | os.PathLike[str] = DEFAULT_SWEEPS) -> dict[str, SweptSkill]:
    """Read a sweeps file; every skill variant must be in it."""
    path = Path(path)
    try:
        with np.load(path) as z:
            sweeps = {v: SweptSkill(v, z[v].astype(np.float32), z[f"{v}.last_path"].astype(bool),
                                    z[f"{v}.body"].astype(np.float32)
                                    if f"{v}.body" in z.files else None)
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
    return {v: sweeps[v] for v in (*SKILL_VARIANTS, *sorted(v for v in sweeps if "@" in v))}


__all__ = ["DEFAULT_SWEEPS", "FRAME_S", "SweepError", "SweptSkill", "load_sweeps",
           "placed_variant", "save_sweeps", "sweep_skills", "sweep_specs"]

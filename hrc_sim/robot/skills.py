"""YuMi's skills in the packaging cell: plan with mink, run in physics, judge on the state.

A :class:`SkillWorld` holds one physics scene, its :class:`~hrc_sim.robot.executor.Executor`
and a :class:`~hrc_sim.robot.planner.Planner`. Plans are made once per skill and nominal
context and cached; a jittered trial re-solves only the waypoints whose goals moved and bends
the cached path onto them. Each skill returns a :class:`SkillResult` (docs/design.md §17).
"""

from __future__ import annotations

import copy
import math
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from hrc_sim.assets.yumi import GRIPPER_MAX_SPEED, GRIPPER_TRAVEL, HOME_KEYFRAME, SIDES
from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.cell.scene import SceneOptions, load_model
from hrc_sim.robot import checks
from hrc_sim.robot.contexts import ARM_FOR_ITEM, BoxPose, Context, ItemPose, SkillResult
from hrc_sim.robot.errors import IKUnreachable
from hrc_sim.robot.executor import Executor, Governor
from hrc_sim.robot.planner import HOME, Goal, Planner, Segment, TcpTarget, step_times
from hrc_sim.robot.waypoints import (
    LIFT,
    PLACE,
    READY,
    REROUTE,
    RETURN,
    UNLIFT,
    Grip,
    Move,
    Script,
    Wait,
)

TIP_CLEARANCE = 0.006  # m: fingertips this far above the floor under a grasped item
DROP_CLEARANCE = 0.005  # m: an item is let go this far above the floor it is put on
PRESHAPE_MARGIN = 0.008  # m per finger: the jaw opens this much wider than what it grasps
RELEASE_OPENING = 0.008  # m per finger: how far the fingers open to let go
RIM_DEPTH = 0.022  # m: fingertips this far below the box rim when pinching a wall
HOVER_CLEARANCE = 0.05  # m: a held item's bottom this far above the tallest box when hovering
RELEASE_OFFSET = (0.01, 0.02)  # m: release point this far from the box centre toward the robot
# (x) and toward the arm's side (y): shorter reach, and the gripper stays clear of the walls
GRASP_YAWS = (0.0, math.pi)  # candidate jaw yaws for item grasps (the nominal plan picks one)
SETTLE_BEFORE_TRIAL_S = 0.05


@dataclass
class _Plan:
    segments: dict[int, Segment] = field(default_factory=dict)  # by step index


FIX_CACHE = 512  # remembered goal fixes (a few kB each), see SkillWorld._fix


class SkillWorld:
    """A physics packaging cell with YuMi, ready to run skills.

    Args:
        layout: the cell's coordinates.
        sleep: let bodies at rest sleep (MuJoCo's island sleeping): far-away props cost nothing
            while the robot works; anything touched wakes up.
    """

    def __init__(self, layout: Layout = DEFAULT_LAYOUT, sleep: bool = True) -> None:
        self.layout = layout
        self.model = load_model(SceneOptions(layout=layout))
        if sleep:
            self.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
        self.data = mujoco.MjData(self.model)
        self.planner = Planner(layout)
        self.home = self.planner.home
        self._key = self.model.key(HOME_KEYFRAME).id
        self._cache: dict[tuple, _Plan] = {}
        self._fixes: OrderedDict[tuple, Segment] = OrderedDict()  # see _fix
        self._yaw0: dict[tuple[int, str], float] = {}
        self._slots = {name: self._nominal_pose(name) for name in self.item_names()}
        self.executor = Executor(self.model, self.data)
        self.governor: Governor | None = None  # the safety layer on every reset's executor
        self.reset()

    # -- the world --------------------------------------------------------------------------

    def acting_on(self, model: mujoco.MjModel, data: mujoco.MjData,
                  executor: Executor) -> SkillWorld:
        """A view of this world acting on another scene (a closed-loop cell with the same
        props): the planner, the plan cache, the grasp yaws and the nominal slots are shared;
        the model, data and executor are the scene's."""
        view = copy.copy(self)
        view.model, view.data, view.executor = model, data, executor
        return view

    def item_names(self, k: int | None = None) -> list[str]:
        """Item bodies (all, or those of type ``k``)."""
        ks = (1, 2) if k is None else (k,)
        return [f"item{kk}_{i}" for kk in ks for i in range(self.layout.items_per_bin)]

    def _nominal_pose(self, item: str) -> ItemPose:
        m = self.model
        adr = m.jnt_qposadr[m.body(item).jntadr[0]]
        x, y, z = m.key_qpos[self._key, adr:adr + 3]
        half = self._item_half(item)
        return ItemPose(float(x), float(y), float(z - half[2]), 0.0)

    def _item_half(self, item: str) -> tuple[float, float, float]:
        return self.layout.item_types[int(item[4]) - 1].half_size

    def reset(self, rng: np.random.Generator | None = None, box: tuple[int, str] | None = None,
              item_jitter: tuple[float, float, float] = (0.005, 0.002, math.radians(6)),
              box_jitter: tuple[float, float, float] = (0.01, 0.01, math.radians(5))) -> None:
        """YuMi at home; items in their bins and the box at its position, jittered by ``rng``.

        Args:
            rng: random source for the jitter (``None``: nominal poses).
            box: ``(type, position)`` of the box on the table, or ``None`` for no box.
            item_jitter: uniform half ranges of each item's x, y (m) and yaw (rad).
            box_jitter: the same for the box.
        """
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        for item in self.item_names():
            nominal = self._slots[item]
            dx, dy, dyaw = (rng.uniform(-1, 1, 3) * item_jitter) if rng is not None else (0, 0, 0)
            self._set_free(item, (nominal.x + dx, nominal.y + dy, nominal.bottom
                                  + self._item_half(item)[2]), dyaw)
        if box is not None:
            k, p = box
            x, y, z = self.layout.box_position(p)
            dx, dy, dyaw = (rng.uniform(-1, 1, 3) * box_jitter) if rng is not None else (0, 0, 0)
            self._set_free(f"box{k}", (x + dx, y + dy, z), dyaw)
        mujoco.mj_forward(m, d)
        self.executor = Executor(m, d)
        self.executor.use(self.governor)
        self.executor.step(int(round(SETTLE_BEFORE_TRIAL_S / m.opt.timestep)))
        self.executor.max_speed_ratio = 0.0

    def _set_free(self, body: str, pos: tuple[float, float, float], yaw: float) -> None:
        m, d = self.model, self.data
        adr = m.jnt_qposadr[m.body(body).jntadr[0]]
        d.qpos[adr:adr + 3] = pos
        d.qpos[adr + 3:adr + 7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]

    def item_pose(self, item: str) -> ItemPose:
        """The item's current pose (assumed upright)."""
        body = self.data.body(item)
        w, _, _, z = body.xquat
        return ItemPose(float(body.xpos[0]), float(body.xpos[1]),
                        float(body.xpos[2] - self._item_half(item)[2]), 2.0 * math.atan2(z, w))

    def box_pose(self, k: int) -> BoxPose:
        """Box ``k``'s current pose on the table."""
        body = self.data.body(f"box{k}")
        w, _, _, z = body.xquat
        return BoxPose(float(body.xpos[0]), float(body.xpos[1]), 2.0 * math.atan2(z, w))

    # -- contexts ---------------------------------------------------------------------------

    def context(self, k: int, item: str | None, p: str, box_k: int | None = None,
                p_to: str | None = None) -> Context:
        """The context of the current state (the item's and the box's actual poses)."""
        return Context(k=k, item=item, slot=self.item_pose(item) if item else None, p=p,
                       p_to=p_to, box_k=box_k, box_pose=self.box_pose(box_k) if box_k else None,
                       yaw0=self.grasp_yaw(k, item) if item else 0.0)

    def nominal(self, ctx: Context) -> Context:
        """The same context with the item in its slot and the box exactly at its position."""
        box_pose = None
        if ctx.box_k is not None:
            pos = ctx.p_to if ctx.p_to is not None else ctx.p
            x, y, _ = self.layout.box_position(pos)
            box_pose = BoxPose(x, y, 0.0)
        return replace(ctx, slot=self._slots[ctx.item] if ctx.item else None,
                       box_pose=box_pose)

    def grasp_yaw(self, k: int, item: str) -> float:
        """Nominal jaw yaw for ``item``: the candidate whose pick-and-carry plan is fastest."""
        key = (k, item)
        if key not in self._yaw0:
            best: tuple[float, float] | None = None
            errors = []
            for yaw in GRASP_YAWS:
                ctx = Context(k=k, item=item, slot=self._slots[item], p="L", yaw0=yaw)
                try:
                    lb = sum(s.lower_bound_s for s in self._nominal_plan(READY, ctx)
                             .segments.values())
                except IKUnreachable as exc:
                    errors.append(str(exc))
                    continue
                if best is None or lb < best[0]:
                    best = (lb, yaw)
            if best is None:
                raise IKUnreachable(f"{item}: no grasp yaw works: {'; '.join(errors)}")
            self._yaw0[key] = best[1]
        return self._yaw0[key]

    # -- goals ------------------------------------------------------------------------------

    def goals(self, move: Move, ctx: Context, script: Script) -> dict[str, Goal]:
        """The TCP goal of every arm that ``move`` drives."""
        lay = self.layout
        if move.anchor == "home":
            return {s: HOME for s in (SIDES if script.arms == "both" else (ctx.side,))}
        if move.anchor == "rim":
            assert ctx.box_k is not None and ctx.box_pose is not None
            bt = lay.box_types[ctx.box_k - 1]
            b = ctx.box_pose
            z = lay.table_top + bt.size[2] - RIM_DEPTH + move.dz
            out: dict[str, Goal] = {}
            for side, yaw in zip(SIDES, ctx.rim_yaw, strict=True):
                off = (-1.0 if side == "r" else 1.0) * (bt.size[1] / 2 - bt.wall / 2)
                x = b.x - math.sin(b.yaw) * off
                y = b.y + math.cos(b.yaw) * off
                out[side] = TcpTarget((x, y, z), b.yaw + yaw)
            return out
        side = ctx.side
        grip = TIP_CLEARANCE
        if move.anchor == "item":
            s = ctx.slot
            return {side: TcpTarget((s.x, s.y, s.bottom + grip + move.dz), self._jaw_yaw(ctx))}
        if move.anchor == "slot":
            s = ctx.slot
            z = s.bottom + DROP_CLEARANCE + grip + move.dz
            return {side: TcpTarget((s.x, s.y, z), self._jaw_yaw(ctx))}
        if move.anchor == "hover":
            pos = ctx.p_to if (ctx.p_to is not None and script is REROUTE) else ctx.p
            x, y, _ = lay.box_position(pos)
            tallest = max(bt.size[2] for bt in lay.box_types)
            z = lay.table_top + tallest + HOVER_CLEARANCE + grip + move.dz
            return {side: TcpTarget((x, y, z), ctx.yaw0)}
        if move.anchor == "box":
            assert ctx.box_k is not None and ctx.box_pose is not None
            bt = lay.box_types[ctx.box_k - 1]
            b = ctx.box_pose
            lx = -RELEASE_OFFSET[0]
            ly = -RELEASE_OFFSET[1] if side == "r" else RELEASE_OFFSET[1]
            x = b.x + math.cos(b.yaw) * lx - math.sin(b.yaw) * ly
            y = b.y + math.sin(b.yaw) * lx + math.cos(b.yaw) * ly
            z = lay.table_top + bt.wall + DROP_CLEARANCE + grip + move.dz
            return {side: TcpTarget((x, y, z), ctx.yaw0)}
        raise ValueError(f"unknown anchor {move.anchor!r}")

    def _jaw_yaw(self, ctx: Context) -> float:
        """The jaw yaw that closes across the item's narrow axis, nearest to ``ctx.yaw0``."""
        hx, hy, _ = self._item_half(ctx.item)
        base = ctx.slot.yaw + (0.0 if hx <= hy else math.pi / 2)
        sym = math.pi / 2 if math.isclose(hx, hy) else math.pi
        return base + sym * round((ctx.yaw0 - base) / sym)

    # -- planning ---------------------------------------------------------------------------

    def _moves(self, script: Script) -> list[tuple[int, Move]]:
        return [(i, s) for i, s in enumerate(script.steps) if isinstance(s, Move)]

    def _set_planner_box(self, ctx: Context) -> None:
        for k in (1, 2):
            if ctx.box_k == k and ctx.box_pose is not None:
                b = ctx.box_pose
                self.planner.set_box(k, (b.x, b.y, self.layout.table_top), b.yaw)
            else:
                self.planner.set_box(k, None)

    def _nominal_plan(self, script: Script, ctx: Context, start: np.ndarray | None = None,
                      ) -> _Plan:
        nominal = self.nominal(ctx)
        start = self.home.copy() if start is None else start
        key = (script.name, nominal, tuple(np.round(start, 6)))
        if key not in self._cache:
            self._set_planner_box(nominal)
            plan = _Plan()
            q = start
            for i, move in self._moves(script):
                goals = self.goals(move, nominal, script)
                seg = self.planner.plan(q, goals, joint=move.joint,
                                        avoid_boxes=not move.touches_box,
                                        name=f"{script.name}.{move.name}")
                plan.segments[i] = seg
                q = seg.end
            self._cache[key] = plan
        return self._cache[key]

    def plan(self, script: Script, ctx: Context, start: np.ndarray | None = None) -> _Plan:
        """The script's segments for ``ctx``: the cached nominal plan, bent onto moved goals."""
        nominal_plan = self._nominal_plan(script, ctx, start)
        nominal = self.nominal(ctx)
        self._set_planner_box(ctx)
        out = _Plan()
        q = self.home.copy() if start is None else start
        for i, move in self._moves(script):
            seg = nominal_plan.segments[i]
            goals = self.goals(move, ctx, script)
            nominal_goals = self.goals(move, nominal, script)
            if _same_goals(goals, nominal_goals):
                end = seg.end
                err = (seg.pos_err_m, seg.ori_err_deg)
            else:
                fix = self._fix(script, move, seg.end, goals, ctx)
                end, err = fix.end, (fix.pos_err_m, fix.ori_err_deg)
            path = _bend(seg.path, q - seg.path[0], end - seg.end)
            out.segments[i] = Segment(path, goals, *err)
            q = end
        return out

    def _fix(self, script: Script, move: Move, start: np.ndarray, goals: Mapping[str, Goal],
             ctx: Context) -> Segment:
        """The planner's path from a nominal segment's end to the moved goals, remembered.

        The planner is a pure function of the start, the goals, ``avoid_boxes`` and the box it
        was given (``_set_planner_box``: ``ctx.box_k`` at ``ctx.box_pose``), so a repeat, e.g.
        the same phase played from another decision time with the box where the person put
        it, takes the remembered segment: the same numbers, no IK. The last
        :data:`FIX_CACHE` are kept.
        """
        key = (script.name, move.name, start.tobytes(), tuple(sorted(goals.items())),
               move.touches_box, ctx.box_k, ctx.box_pose)
        fix = self._fixes.get(key)
        if fix is None:
            fix = self.planner.plan(start, goals, avoid_boxes=not move.touches_box,
                                    name=f"{script.name}.{move.name}")
            self._fixes[key] = fix
            if len(self._fixes) > FIX_CACHE:
                self._fixes.popitem(last=False)
        else:
            self._fixes.move_to_end(key)
        return fix

    # -- running ----------------------------------------------------------------------------

    def run(self, script: Script, ctx: Context, start: np.ndarray | None = None,
            item: str | None = None) -> SkillResult:
        """Plan and execute ``script`` in physics from the current state; judge on the state.

        Args:
            script: the skill.
            ctx: what it acts on.
            start: the arm vector the plan starts from (default: home). Skills that continue
                from a hover pass the previous plan's end.
            item: the item held or picked (default ``ctx.item``).
        """
        ex, d = self.executor, self.data
        item = item or ctx.item
        t0 = d.time
        ex.max_speed_ratio = 0.0
        try:
            plan = self.plan(script, ctx, start)
        except IKUnreachable as exc:
            return SkillResult(script.name, False, 0.0, 0.0, 0.0, f"IK: {exc}")
        sides = list(SIDES) if script.arms == "both" else [ctx.side]
        lower = 0.0
        ik_pos = max((s.pos_err_m for s in plan.segments.values()), default=0.0)
        ik_ori = max((s.ori_err_deg for s in plan.segments.values()), default=0.0)
        item_geom = np.array([self.model.geom(f"{item}_geom").id]) if item else np.zeros(0, int)
        box_geoms = (np.flatnonzero(self.model.geom_bodyid == self.model.body(f"box{ctx.box_k}")
                                    .id) if ctx.box_k else np.zeros(0, int))

        def fail(reason: str) -> SkillResult:
            return SkillResult(script.name, False, d.time - t0, lower, ex.max_speed_ratio,
                               reason, ik_pos, ik_ori)

        for i, step in enumerate(script.steps):
            if isinstance(step, Move):
                seg = plan.segments[i]
                if step.gripper == "preshape":
                    width = (self.layout.box_types[ctx.box_k - 1].wall / 2 if script is LIFT
                             else self._grasp_half_width(item))
                    for s in sides:
                        ex.set_gripper(s, width + PRESHAPE_MARGIN)
                elif step.gripper == "open":
                    for s in sides:
                        ex.set_gripper(s, GRIPPER_TRAVEL)
                ex.follow(seg.path, step.speed, step.ramp)
                lower += seg.lower_bound_s
                held = box_geoms if script in (LIFT, UNLIFT) else item_geom
                supported = (lambda g=held: ex.rests_on_other(g)) if step.place else None
                if step.fine and not ex.settle(seg.end, list(seg.goals), supported=supported):
                    return fail(f"{step.name}: the arm did not settle at its goal")
            elif isinstance(step, Grip):
                before = {s: ex.opening(s) for s in sides}
                if step.action == "close":
                    if not ex.grip(sides):
                        return fail("grip: the fingers closed on nothing")
                    target = box_geoms if script is LIFT else item_geom
                    if not all(ex.touching(s, target) for s in sides):
                        return fail("grip: the fingers closed on something else")
                else:
                    opening = max(before.values()) + RELEASE_OPENING
                    if not ex.release(sides, opening):
                        return fail("release: the fingers did not open")
                lower += max(abs(ex.opening(s) - before[s]) for s in sides) / GRIPPER_MAX_SPEED
            elif isinstance(step, Wait):
                assert ctx.box_k is not None
                if not ex.wait_until(lambda: checks.box_lifted(self.model, d, self.layout,
                                                               ctx.box_k), step.timeout_s):
                    return fail(f"lift: box not lifted and steady "
                                f"(height {checks.box_height(d, self.layout, ctx.box_k):.3f} m)")
        done = self._end_condition(script, ctx, item, sides)
        if done is not None and not ex.wait_until(done, 1.0):
            return fail(f"{script.name}: end state not reached ({self._why(script, ctx, item)})")
        return SkillResult(script.name, True, d.time - t0, lower, ex.max_speed_ratio, "",
                           ik_pos, ik_ori)

    def _grasp_half_width(self, item: str) -> float:
        hx, hy, _ = self._item_half(item)
        return min(hx, hy)

    def _end_condition(self, script: Script, ctx: Context, item: str | None,
                       sides: list[str]) -> Callable[[], bool] | None:
        m, d, lay, ex = self.model, self.data, self.layout, self.executor
        geom = np.array([m.geom(f"{item}_geom").id]) if item else np.zeros(0, int)
        opened = lambda: all(ex.opening(s) > GRIPPER_TRAVEL - 5e-4 for s in sides)  # noqa: E731
        if script in (READY, REROUTE):
            return lambda: ex.touching(ctx.side, geom)
        if script is PLACE:
            assert ctx.box_k is not None
            return lambda: opened() and checks.item_in_box(m, d, lay, item, ctx.box_k)
        if script is RETURN:
            return lambda: opened() and checks.item_in_bin(m, d, lay, item, ctx.k)
        if script is LIFT:
            return lambda: checks.box_lifted(m, d, lay, ctx.box_k)
        if script is UNLIFT:
            return lambda: opened() and checks.box_on_table(m, d, lay, ctx.box_k)
        return None

    def _why(self, script: Script, ctx: Context, item: str | None) -> str:
        d = self.data
        if script in (READY, REROUTE):
            return f"{item} not held (at {np.round(d.body(item).xpos, 3).tolist()})"
        if script in (PLACE, RETURN):
            return f"{item} at {np.round(d.body(item).xpos, 3).tolist()}"
        return f"box{ctx.box_k} at height {checks.box_height(d, self.layout, ctx.box_k):.3f} m"

    def plan_end(self, script: Script, ctx: Context, start: np.ndarray | None = None,
                 ) -> np.ndarray:
        """The arm vector where ``script``'s plan for ``ctx`` ends."""
        plan = self.plan(script, ctx, start)
        return plan.segments[max(plan.segments)].end


def _same_goals(a: Mapping[str, Goal], b: Mapping[str, Goal]) -> bool:
    return a.keys() == b.keys() and all(
        (a[s] == b[s]) if not isinstance(a[s], TcpTarget) else (
            isinstance(b[s], TcpTarget) and np.allclose(a[s].pos, b[s].pos, atol=1e-9)
            and math.isclose(a[s].yaw, b[s].yaw, abs_tol=1e-9))
        for s in a)


def _bend(path: np.ndarray, d_start: np.ndarray, d_end: np.ndarray) -> np.ndarray:
    """``path`` with its start moved by ``d_start`` and its end by ``d_end``, the offset
    blending linearly along the path's own lower-bound time."""
    if not (np.any(d_start) or np.any(d_end)):
        return path
    s = np.concatenate([[0.0], np.cumsum(step_times(path))])
    w = (s / s[-1])[:, None] if s[-1] > 0 else np.linspace(0, 1, len(path))[:, None]
    return path + (1.0 - w) * d_start + w * d_end


__all__ = ["ARM_FOR_ITEM", "BoxPose", "Context", "ItemPose", "SkillResult",
           "SkillWorld"]

"""The safety layer in the skill executor: ISO/TS 15066 power and force limiting and yielding.

:class:`SafetyLayer` is the executor's :class:`~hrc_sim.robot.executor.Governor`: from what the
:class:`~hrc_sim.robot.safety.SafetyMonitor` measured after the last step it chooses the rate of
every physics step along the tracked paths: capped near a body region at its permissible speed,
held while the next stretch of path or the waiting pose is near the person, backing away (or a
single arm leaving its path) when the person comes close. Nobody near, the rate is exactly 1.
The rules: docs/design.md §18; constants and sources: docs/facts.md §13.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hrc_sim.assets.yumi import HOME_KEYFRAME, SIDES, TCP_SITES
from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.robot.evasion import Evasion
from hrc_sim.robot.executor import Executor, Track
from hrc_sim.robot.grippers import payload_mass, tool_spheres
from hrc_sim.robot.pfl import SafetyConfig, permissible_speed
from hrc_sim.robot.planner import VMAX
from hrc_sim.robot.safety import HORIZON_M, SafetyMonitor

_SUM, _MIN, _MAX = np.add.reduce, np.minimum.reduce, np.maximum.reduce

FRAME_STEPS = 5
"""Physics steps per suit frame (10 ms at 2 ms): the person moves once per frame, and the cap
is taken once per frame."""
PFL_PAIRS = 8
"""Person geoms whose nearest robot geom the PFL cap checks at every step (the closest by
their sphere bounds at the last suit frame)."""
STOP_RAD_S = 0.02
"""rad/s: a hold whose arm joints all move slower than this is at rest (0.01 m/s at YuMi's
0.56 m reach)."""
BRAKE_DAMPING = 2.0
"""The braking stop's extra damping, in units of the servo's own (kv plus joint damping)."""
FREE, HOLDING, BACKING = "free", "holding for the person", "backing away from the person"


class SafetyLayer(Evasion):
    """The governor of the closed-loop executor (see the module docstring).

    Args:
        monitor: the cell's safety monitor (updated after every physics step).
        config: clearances and rates.
        layout: the cell (its tallest box bounds where an arm may leave its path).

    Attributes:
        state: what the layer does now: ``free``, ``limited to v m/s for R`` or holding /
            backing away (the render overlay shows it).
        holds: the run's holds while moving, as (start, length) in clip seconds.
    """

    def __init__(self, monitor: SafetyMonitor, config: SafetyConfig | None = None,
                 layout: Layout = DEFAULT_LAYOUT) -> None:
        self.monitor, self.cfg = monitor, config or SafetyConfig()
        m, cfg = monitor.model, self.cfg
        self._floor_z = layout.table_top + max(bt.size[2] for bt in layout.box_types) \
            + cfg.evade_floor_m
        self._boxes = np.array(list(layout.box_positions.values()))  # (x, y) of each
        self._box_half = max(max(bt.size[:2]) for bt in layout.box_types) / 2.0
        self.model, self.data = m, monitor.data
        self._fk = mujoco.MjData(m)
        dt = float(m.opt.timestep)
        self._ramp = dt / cfg.ramp_s
        self._dt = dt
        self._frame_steps = FRAME_STEPS
        self._travel = cfg.top_speed_m_s * FRAME_STEPS * dt  # the most a frame brings it closer
        self._ahead = max(1, int(round(cfg.lookahead_s / dt)))
        payload = payload_mass(m)
        self._m_r = {g: mass + payload for g, mass in monitor.robot_mass.items()}
        regions = set(monitor.region.values()) or {"hand"}
        slowest = min(permissible_speed(r, mr) for r in regions for mr in self._m_r.values()) \
            if self._m_r else cfg.top_speed_m_s
        self._v_max: dict[tuple[int, str], float] = {}
        self._tcp = {s: m.site(TCP_SITES[s]).id for s in SIDES}
        self._tool = {s: tool_spheres(m, monitor.robot, s) for s in SIDES}
        self._layouts: dict[tuple[str, ...], tuple[np.ndarray, ...]] = {}
        reach = max(max([*m.geom_rbound[g], held]) for g, held in self._tool.values())
        self.free_m = cfg.free_beyond_m(slowest)
        # per person geom: where its region's cap passes the top speed (and a frame's travel)
        self._free_person = np.array([cfg.free_beyond_m(min(
            permissible_speed(monitor.region[int(g)], mr) for mr in self._m_r.values()))
            for g in monitor.person]) + cfg.top_speed_m_s * FRAME_STEPS * dt
        self.watch_m = min(HORIZON_M, max(
            self.free_m, cfg.backoff_clearance_m, cfg.wait_clearance_m + cfg.resume_margin_m,
            cfg.yield_clearance_m + cfg.resume_margin_m
            + cfg.top_speed_m_s * cfg.lookahead_s + 2 * reach))
        pg = monitor.person
        self._pg = pg
        kind = m.geom_type[pg]
        size = m.geom_size[pg]
        capsule = kind == mujoco.mjtGeom.mjGEOM_CAPSULE
        self._half = np.where(capsule, size[:, 1], 0.0)
        self._radius = np.where(kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID, size.max(axis=1),
                                size[:, 0])
        self._rb = m.geom_rbound[pg]
        self._rbound = m.geom_rbound
        self._jacp, self._jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        self.reset()

    def reset(self) -> None:
        """A new run: no hold, the planned rate."""
        self.state = FREE
        self.waits_at: np.ndarray | None = None  # the arm vector the robot will wait at next
        self.holds: list[tuple[float, float]] = []
        self._since: float | None = None  # the hold now began then
        self._bound = False  # a hold reached its bound; no new one until the path was clear
        self._points: dict[int, np.ndarray] = {}
        self._heads: dict[tuple[int, ...], np.ndarray] = {}
        self._seen: dict[tuple, float] = {}
        self._short = False  # the last sphere bound fell short of its ``enough``
        self._sigma = 1.0
        self._pairs_at = math.nan
        self._near: list[tuple[int, int]] = []
        self._cap_key: tuple | None = None
        self._near_at = math.nan
        self._near_geoms = np.zeros(0, dtype=int)
        self._near_parts: tuple[np.ndarray, ...] = (self._near_geoms,) * 4
        self._spheres_at = math.nan
        self._block_key: tuple | None = None
        self._block = False
        self._c, self._cc = np.zeros((3, 0)), np.zeros(0)
        self._arrive: tuple[Track | None, np.ndarray | None, bool] = (None, None, False)
        self._cap_now: tuple[float | None, str | None] = (None, None)
        self._evade = 0.0  # how far the arm is off its path toward home (0 on it, 1 at home)
        self._evade_v = 0.0
        self._evade_at = math.nan  # when the arm left the path
        self._evade_cap_key: tuple | None = None  # see _evasion_cap
        self._evade_cap = 1.0
        self._delta = self._lift = np.zeros(14)  # the evasion's blend and its lift
        self._top = self.cfg.evade_speed * float(np.min(VMAX / 1e-9))  # its top rate
        self._grid, self._dip = np.zeros(1), np.zeros(1)
        self._leave_key: tuple[int, int] | None = None
        self._low_key, self._low = None, False  # see _back_low
        self._leave_ok = False
        self._stop_moving = False

    # -- the executor's Governor -----------------------------------------------------------

    def begin(self, track: Track) -> None:
        """A new path: its sampled points are computed when first needed."""
        self._points = {}
        self._heads = {}
        self._seen = {}
        self._sigma = 1.0
        self._evade, self._evade_v = 0.0, 0.0
        self._block_key = self._cap_key = self._low_key = None

    def idle(self, track: Track) -> bool:
        """At the path's end and nobody within the watched distance."""
        return track.p >= track.end and self.monitor.separation_m >= self.watch_m \
            and self._since is None and track.offset is None

    def rate(self, executor: Executor, track: Track, p: float) -> float:
        """The path rate of the next step at index ``p`` (1 free, 0 hold, < 0 back away)."""
        sep = self.monitor.separation_m
        if sep >= self.watch_m and self._since is None and self._sigma == 1.0 \
                and track.offset is None:
            self.state = FREE
            return 1.0
        if self._steady(track, p, sep):
            self.state = FREE
            return 1.0
        cfg, s = self.cfg, self._sigma
        held = self._held(track, p, sep)
        want = 1.0 if p < track.end else 0.0
        near = (cfg.wait_clearance_m if track.waiting else cfg.backoff_clearance_m) + (
            cfg.resume_margin_m if s < 0 or self._evade > 0.0 else 0.0)
        evade = False
        if held or (track.waiting and sep < near):
            want = -cfg.backoff_rate if sep < near and p > 0 else 0.0
            if want < 0 and (not self._retreat_gains(track, p) or self._back_low(track, p)):
                want = 0.0  # the way back does not get farther from the person
            evade = sep < near and want == 0.0 and self._may_leave(track, p)
        if evade or self._evade > 0.0:
            want = 0.0  # off the path: no progress along it
        s = want if abs(want - s) <= self._ramp else s + math.copysign(self._ramp, want - s)
        cap, limited = self._frame_cap(track, p, s < 0)
        if cap is not None and abs(s) > cap:
            s = math.copysign(cap, s)
        self._sigma = s
        self._stop_where(track, s)
        self._leave_path(track, p, evade, sep >= near)
        self.state = BACKING if s < 0 or self._evade_v > 0.0 else HOLDING if held \
            or self._evade > 0.0 else limited or FREE
        return s

    def _steady(self, track: Track, p: float, sep: float) -> bool:
        """On the path at the full rate, nothing held, left or braking, and this frame's
        verdicts for the stretch at ``p`` (not blocked) and for the cap (none) already taken:
        :meth:`rate` would change nothing and give 1."""
        if p >= track.end or self._since is not None or self._sigma != 1.0 or self._bound \
                or self._evade != 0.0 or self._evade_v != 0.0 or track.waiting \
                or track.offset is not None or track.stop_at is not None or self._stop_moving:
            return False
        now, tid = self.monitor.frame_time, id(track)
        return (sep >= self.watch_m or (not self._block and self._block_key == (
            now, tid, max(int(p), 0) // self.cfg.check_stride, True, id(self.waits_at)))) \
            and (sep >= self.free_m or (self._cap_key == (now, tid, False)
                                        and self._cap_now[0] is None))

    def _stop_where(self, track: Track, s: float) -> None:
        """Brought to rate 0 while still moving, the arms stop where they are rather than
        being pulled back to the reference they overshot: setpoints that add damping
        (``q - BRAKE_DAMPING ff qd``) until every joint is slower than :data:`STOP_RAD_S`, then
        standstill at the position reached (``track.stop_at``); back on the reference as soon
        as the rate is not 0."""
        if s != 0.0 or track.offset is not None:
            track.stop_at, self._stop_moving = None, False
            return
        qd = self.data.qvel[self._dadr]
        if _MAX(qd) >= STOP_RAD_S or -_MIN(qd) >= STOP_RAD_S:  # max |qd| >= STOP_RAD_S
            self._stop_moving = True  # braking
            track.stop_at = self.data.qpos[self._qadr] - BRAKE_DAMPING * self._ff * qd
        elif self._stop_moving:  # at rest: standstill where the braking ended
            track.stop_at, self._stop_moving = self.data.qpos[self._qadr].copy(), False

    def _held(self, track: Track, p: float, sep: float) -> bool:
        """Start, end or bound the hold; whether the robot holds now."""
        now = float(self.data.time)
        blocked = sep < self.watch_m and self._blocked_now(track, p)
        if self._bound:
            self._bound = blocked
            return False
        if blocked and self._since is None and not track.waiting:
            self._since = now
        elif not blocked and self._since is not None:
            self._end_hold(now)
        elif self._since is not None and now - self._since >= self.cfg.hold_max_s:
            self._end_hold(now)
            self._bound = True
            return False
        return blocked

    def _blocked_now(self, track: Track, p: float) -> bool:
        """:meth:`_blocked` or :meth:`_arrival_blocked`, kept for the suit frame, path,
        stretch and hold state it was found for (the person moves once a frame)."""
        key = (self.monitor.frame_time, id(track), max(int(p), 0) // self.cfg.check_stride,
               self._since is None, id(self.waits_at))
        if key != self._block_key:
            self._block_key = key
            self._block = self._blocked(track, p) or self._arrival_blocked(track)
        return self._block

    def _end_hold(self, now: float) -> None:
        self.holds.append((self._since, now - self._since))
        self._since = None

    def finish(self) -> None:
        """The run ended: a hold still open is recorded up to now."""
        if self._since is not None:
            self._end_hold(float(self.data.time))

    def _blocked(self, track: Track, p: float) -> bool:
        """The tool along the next stretch of ``track`` from ``p`` comes within the yield
        clearance of the person (checked once per suit frame and sample)."""
        stride = self.cfg.check_stride
        lo = max(int(p), 0)
        clear = self.cfg.yield_clearance_m + (self.cfg.resume_margin_m if self._since else 0.0)
        key = (self.monitor.frame_time, "ahead", lo // stride)
        if key not in self._seen:
            hi = min(track.end, lo + self._ahead)
            self._distance(track, sorted({*range(lo - lo % stride, hi + 1, stride), hi}), key,
                           enough=clear + self.cfg.resume_margin_m)
        return self._seen[key] < clear

    def _arrival_blocked(self, track: Track) -> bool:
        """``track`` ends at the pose the robot will wait at (:attr:`waits_at`) and the tool
        there comes within the wait clearance of the person: the robot does not go to wait
        where the person works."""
        goal = self.waits_at
        if goal is None or track.waiting:
            return False
        seen, at, ends_there = self._arrive
        if seen is not track or at is not goal:
            ends_there = bool(np.allclose(track.goal, goal, atol=1e-9))
            self._arrive = (track, goal, ends_there)
        if not ends_there:
            return False
        clear = self.cfg.wait_clearance_m + (self.cfg.resume_margin_m if self._since else 0.0)
        key = (self.monitor.frame_time, "arrive", id(track))
        return self._distance(track, [track.end], key) < clear

    def _back_low(self, track: Track, p: float) -> bool:
        """Going ``lookahead_s`` back along ``track`` takes a TCP lower, to below the evasion
        floor over a box position: backing would go deeper into the box the person reaches in."""
        at = max(int(p), 0)
        key = (id(track), at // self.cfg.check_stride)
        if self._low_key != key:
            fk, tcp = self._fk, []
            for k in (max(at - self._ahead, 0), at):
                fk.qpos[:] = self.data.qpos
                fk.qpos[self._qadr] = track.q_ref[k]
                mujoco.mj_kinematics(self.model, fk)
                tcp.append([fk.site_xpos[self._tcp[s]].copy() for s in track.sides])
            self._low_key, self._low = key, any(
                b[2] < min(n[2], self._floor_z) and bool(np.any(np.all(
                    np.abs(self._boxes - b[:2]) <= self._box_half, axis=1)))
                for b, n in zip(*tcp, strict=True))
        return self._low

    def _retreat_gains(self, track: Track, p: float) -> bool:
        """Going ``lookahead_s`` back along ``track`` takes the tool farther from the person."""
        at = max(int(p), 0)
        back = max(at - self._ahead, 0)
        key = at // self.cfg.check_stride
        now = self.monitor.frame_time
        return self._distance(track, [back], (now, "back", key)) > self._distance(
            track, [at], (now, "at", key))

    def _distance(self, track: Track, idx: list[int], key: tuple,
                  enough: float = math.inf) -> float:
        """The tool's distance to the person over the samples ``idx`` (cached under ``key``,
        which holds the suit frame's time: the person moves once a frame), or a lower bound of
        it where that bound is already ``enough``: the samples' spheres to the person's
        bounding spheres."""
        if key not in self._seen:
            if len(self._seen) > 8:
                self._seen.clear()
            pts = self._samples(track, idx)
            # the bound first, unless it fell short last time (then the exact distance is
            # taken anyway; a bound at least ``enough`` stands for a distance at least as far,
            # the same answer to every clearance below ``enough``)
            bound = self._sphere_distance(pts) if enough < math.inf and not self._short \
                else -math.inf
            if bound >= enough:
                self._seen[key] = bound
            else:
                self._seen[key] = exact = self._person_distance(pts)
                if enough < math.inf:
                    self._short = exact < enough
        return self._seen[key]

    def _samples(self, track: Track, idx: list[int]) -> np.ndarray:
        """:meth:`_sample` of every index of ``idx`` in one array; all but the last are kept
        together for the path (a stretch's grid of samples recurs at every frame)."""
        if len(idx) == 1:
            return self._sample(track, idx[0])
        head = tuple(idx[:-1])
        pts = self._heads.get(head)
        if pts is None:
            pts = self._heads[head] = np.concatenate([self._sample(track, k) for k in head])
        return np.concatenate([pts, self._sample(track, idx[-1])])

    def _sphere_distance(self, pts: np.ndarray) -> float:
        """The smallest distance from the spheres ``pts`` (n, 4) to the person's geoms'
        bounding spheres (a lower bound of their distance to the geoms)."""
        if self._spheres_at != self.monitor.frame_time:  # the person's spheres this frame
            self._spheres_at = self.monitor.frame_time
            c = self.data.geom_xpos[self._pg]
            self._c, self._cc = -2.0 * c.T, _SUM(c * c, 1)  # -2: as the monitor's bounds
        if not len(self._pg):
            return HORIZON_M
        x = pts[:, :3]
        sq = np.add.outer(_SUM(x * x, 1), self._cc)
        sq += x @ self._c
        np.maximum(sq, 0.0, out=sq)
        np.sqrt(sq, out=sq)
        sq -= self._rb
        sq -= pts[:, 3:4]
        return float(_MIN(sq, axis=None))

    def _sample(self, track: Track, k: int) -> np.ndarray:
        """(n, 4): the tool's spheres (centre, radius) of the moving arms at index ``k``."""
        pts = self._points.get(k)
        if pts is None:
            fk = self._fk
            fk.qpos[:] = self.data.qpos
            fk.qpos[self._qadr] = track.q_ref[k]
            mujoco.mj_kinematics(self.model, fk)
            geoms, at_geoms, sites, at_sites, radii = self._tool_rows(track.sides)
            pts = self._points[k] = np.empty((len(radii), 4))
            pts[at_geoms, :3] = fk.geom_xpos[geoms]
            pts[at_sites, :3] = fk.site_xpos[sites]
            pts[:, 3] = radii
        return pts

    def _tool_rows(self, sides: tuple[str, ...]) -> tuple[np.ndarray, ...]:
        """The layout of :meth:`_sample`'s rows for the arms ``sides``: per arm its base's
        geoms (each by its bounding radius), then its TCP (the held radius)."""
        if sides not in self._layouts:
            geoms, at_geoms, sites, at_sites, radii = [], [], [], [], []
            for s in sides:
                ids, held = self._tool[s]
                at_geoms += range(len(radii), len(radii) + len(ids))
                geoms += ids.tolist()
                radii += self._rbound[ids].tolist()
                at_sites.append(len(radii))
                sites.append(self._tcp[s])
                radii.append(held)
            self._layouts[sides] = (np.array(geoms, dtype=int), np.array(at_geoms, dtype=int),
                                    np.array(sites), np.array(at_sites), np.array(radii))
        return self._layouts[sides]

    def bind(self, executor: Executor) -> None:
        """Take the executor's joint addresses (:meth:`Executor.use` calls it)."""
        self._qadr, self._dadr = executor.qadr, executor.dadr
        self._ff = executor.feedforward
        self._home = self.model.key(HOME_KEYFRAME).qpos[executor.qadr].copy()

    def _person_distance(self, pts: np.ndarray) -> float:
        """The smallest distance from the spheres ``pts`` (n, 4: centre, radius) to the
        person's geoms (m; negative inside)."""
        d, mon = self.data, self.monitor
        if self._near_at != mon.frame_time:  # the person's geoms within reach of the robot
            self._near_at = mon.frame_time
            j = self._near_geoms = np.flatnonzero(mon.nearest[1] < self.watch_m)
            self._near_parts = (self._pg[j], -self._half[j], self._half[j], self._radius[j])
        g, lo, hi, radius = self._near_parts
        if not len(g) or not len(pts):
            return HORIZON_M
        c = d.geom_xpos[g]
        axis = d.geom_xmat[g][:, 6:9]  # the local z axis: the capsule's
        rel = pts[:, None, :3] - c[None]
        t = np.einsum("ngk,gk->ng", rel, axis)
        np.minimum(np.maximum(t, lo, out=t), hi, out=t)  # np.clip's values
        off = rel - t[..., None] * axis
        gap = np.sqrt(_SUM(off * off, 2))  # np.linalg.norm's, axis 2
        gap -= radius
        gap -= pts[:, 3:4]
        return float(_MIN(gap, axis=None))

    # -- power and force limiting -----------------------------------------------------------

    def _pairs(self) -> list[tuple[int, int]]:
        """For each of the :data:`PFL_PAIRS` person geoms whose sphere bound to the robot is
        smallest (below the free distance), the robot geom of that bound (once per frame)."""
        mon = self.monitor
        if self._pairs_at != mon.frame_time:
            self._pairs_at = mon.frame_time
            rows, low = mon.nearest
            order = [j for j in low.argsort()[:PFL_PAIRS].tolist()
                     if low[j] < self._free_person[j]]
            self._near = [(int(mon.robot[rows[j]]), int(mon.person[j])) for j in order]
        return self._near

    def _frame_cap(self, track: Track, p: float, away: bool) -> tuple[float | None, str | None]:
        """:meth:`_cap`, taken once per suit frame (and path, and direction)."""
        if self.monitor.separation_m >= self.free_m:
            return None, None
        key = (self.monitor.frame_time, id(track), away)
        if self._cap_key != key:
            self._cap_key, self._cap_now = key, self._cap(track, p, away)
        return self._cap_now

    def _cap(self, track: Track, p: float, away: bool = False,
             ) -> tuple[float | None, str | None]:
        """The largest path rate within the PFL caps of the nearest pairs (None: none binds),
        with the state text of the binding one, for the whole suit frame: each pair's distance
        less what the robot can travel in a frame at its top speed, the planned joint speeds a
        frame ahead. Backing ``away``, the person's own speed is not subtracted (moving with
        the person lowers the relative speed)."""
        mon = self.monitor
        m, d = self.model, self.data
        k = min(max(int(p) + self._frame_steps, 0), track.end)
        qd = track.qd_ref[k]
        best, text, speed = math.inf, None, {}
        for g_r, g_p in self._pairs():
            dist = mujoco.mj_geomDistance(m, d, g_r, g_p, self.free_m, None) - self._travel
            if dist >= self.free_m:
                continue
            region = mon.region[g_p]
            cap = self._pair_cap(g_r, g_p, dist, not (self._bound or away))
            if g_r not in speed:
                speed[g_r] = self._speeds(g_r, qd)
            v, lag = speed[g_r]
            cap = max(cap - lag, 0.0)
            if v > 1e-9 and cap / v < best:
                best, text = cap / v, f"limited to {cap:.2f} m/s for {region.replace('_', ' ')}"
        return (best, text) if best < 1.0 else (None, None)

    def _pair_cap(self, g_r: int, g_p: int, dist: float, person: bool) -> float:
        """The PFL speed cap (m/s) of robot geom ``g_r`` at ``dist`` from person geom ``g_p``,
        less that geom's own speed where ``person``."""
        region = self.monitor.region[g_p]
        v_max = self._v_max.get((g_r, region))
        if v_max is None:
            v_max = self._v_max[(g_r, region)] = permissible_speed(region, self._m_r[g_r])
        cap = self.cfg.speed_cap(dist, v_max)
        return max(cap - self.monitor.person_speed(g_p), 0.0) if person else cap

    def _speeds(self, g_robot: int, qd: np.ndarray) -> tuple[float, float]:
        """(the speed bound of robot geom ``g_robot`` at the planned rate ``qd``, how much
        faster the geom moves now than its reference: the servo catching up a lag)."""
        m, d, jp, jr = self.model, self.data, self._jacp, self._jacr
        mujoco.mj_jacGeom(m, d, jp, jr, g_robot)
        r = self._rbound[g_robot]
        jp, jr = jp[:, self._dadr], jr[:, self._dadr]
        qv = d.qvel[self._dadr]
        # |v| as np.linalg.norm takes it (the square root of the dot product), without its
        # overhead
        lin, ang = jp @ qv, jr @ qv
        now = float(math.sqrt(lin.dot(lin)) + math.sqrt(ang.dot(ang)) * r)
        lin, ang = jp @ qd, jr @ qd
        nominal = float(math.sqrt(lin.dot(lin)) + math.sqrt(ang.dot(ang)) * r)
        return nominal, max(now - abs(self._sigma) * nominal, 0.0)

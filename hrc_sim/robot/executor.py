"""Runs planned joint paths and gripper commands on YuMi in MuJoCo physics (``mj_step``).

The arms are driven only through their position actuators, each path time-scaled with a velocity
feed-forward; the grippers ramp like ABB's smart gripper and hold by contact and friction. Every
phase ends on the physical state, in simulated time. A :class:`Governor` (the safety layer) may
set the rate of every step. Details: docs/design.md §17.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np

from hrc_sim.assets.yumi import (
    ARM_ACTUATORS,
    GRIPPER_ACTUATORS,
    GRIPPER_JOINTS,
    GRIPPER_MAX_SPEED,
    GRIPPER_TRAVEL,
    SIDES,
    TCP_SITES,
)
from hrc_sim.robot.planner import ARM_ORDER, SIDE_SLICE, VMAX, step_times
from hrc_sim.util.stability import check_stable

SETTLE_JOINT_TOL = 0.005  # rad: every joint this close to its planned end: the arm has arrived
SETTLE_SPEED = 0.05  # rad/s, every arm joint slower than this: the arm has stopped
CHECK_EVERY = 5  # physics steps between checks of the (costlier) end conditions
SPEED_ROWS = 256  # steps whose joint speeds are kept before they are reduced to the largest
ACCEL_LIMITS = 8.0 * VMAX  # rad/s^2: the reference reaches an axis' top speed in 0.125 s at best


def rate_profile(path: np.ndarray, speed: float, ramp_s: float, smooth_s: float,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Path-parameter rates at the path's points: as fast as ``speed`` allows, slower at corners.

    The path parameter ``s`` is the path's own lower-bound time, so ``ds/dt = 1`` drives the
    slowest joint of every step at its axis speed limit. At a corner the joint velocities change
    by ``ds/dt * du`` (``u = dq/ds`` of the two steps); spread over the smoothing window that
    must stay within ``ACCEL_LIMITS``, which caps ``ds/dt`` there. A forward and a backward pass
    then limit the rate's change to ``speed / ramp_s`` per unit of time (zero at both ends).

    Returns:
        ``(s_pts, rates)``: the parameter at each path point and the rate there, each (n,).
    """
    times = step_times(path)
    s_pts = np.concatenate([[0.0], np.cumsum(times)])
    n = len(s_pts)
    cap = np.full(n, speed)
    moving = times > 1e-12
    u = np.zeros_like(np.diff(path, axis=0))
    u[moving] = np.diff(path, axis=0)[moving] / times[moving, None]
    du = np.abs(np.diff(u, axis=0))  # (n - 2, 14) at the inner points
    with np.errstate(divide="ignore"):
        corner = np.min(ACCEL_LIMITS * max(smooth_s, 1e-3) / np.maximum(du, 1e-12), axis=1)
    cap[1:-1] = np.minimum(cap[1:-1], corner)
    cap[0] = cap[-1] = 0.0
    accel = speed / ramp_s
    rate, t = cap.tolist(), times.tolist()  # Python floats: the same IEEE operations, faster
    for i in range(1, n):  # forward: accelerate at most ``accel``
        rate[i] = min(rate[i], math.sqrt(rate[i - 1] ** 2 + 2.0 * accel * t[i - 1]))
    for i in range(n - 2, -1, -1):  # backward: brake at most ``accel``
        rate[i] = min(rate[i], math.sqrt(rate[i + 1] ** 2 + 2.0 * accel * t[i]))
    return s_pts, np.array(rate)


def time_scale(path: np.ndarray, speed: float, ramp_s: float, dt: float,
               smooth_s: float = 0.06) -> tuple[np.ndarray, np.ndarray]:
    """Reference positions and velocities at every physics step along ``path``.

    The path parameter follows :func:`rate_profile` (constant acceleration between path points);
    the resulting joint reference is then averaged over a sliding window of ``smooth_s``, which
    rounds the remaining corners. An average never exceeds the largest speed it averages, so the
    reference stays within ``speed`` times the axis limits.

    Args:
        path: (n, 14) arm joint path.
        speed: peak rate of the path parameter, as a fraction of the axis speed limits (0, 1].
        ramp_s: time to reach the peak rate from rest (and to stop from it).
        dt: physics time step (s).
        smooth_s: width of the moving-average window (s); it adds that much to the motion.

    Returns:
        ``(q_ref, qd_ref)``, each (steps, 14); empty when the path does not move.
    """
    s_pts, rate = rate_profile(path, speed, ramp_s, smooth_s)
    if s_pts[-1] <= 1e-9:
        return np.zeros((0, path.shape[1])), np.zeros((0, path.shape[1]))
    ds = np.diff(s_pts)
    seg_t = np.where(ds > 0, 2.0 * ds / np.maximum(rate[:-1] + rate[1:], 1e-12), 0.0)
    t_pts = np.concatenate([[0.0], np.cumsum(seg_t)])
    t = np.arange(1, int(np.ceil(t_pts[-1] / dt)) + 1) * dt
    t = np.minimum(t, t_pts[-1])
    k = np.clip(np.searchsorted(t_pts, t, side="right") - 1, 0, len(ds) - 1)
    tau = t - t_pts[k]
    acc = np.where(ds[k] > 0, (rate[k + 1] ** 2 - rate[k] ** 2) / (2.0 * np.maximum(ds[k], 1e-12)),
                   0.0)
    s = np.clip(s_pts[k] + rate[k] * tau + 0.5 * acc * tau**2, s_pts[k], s_pts[k + 1])
    q_ref = np.stack([np.interp(s, s_pts, path[:, j]) for j in range(path.shape[1])], axis=1)
    width = max(1, int(round(smooth_s / dt)))
    if width > 1:
        padded = np.vstack([np.repeat(path[:1], width, axis=0), q_ref,
                            np.repeat(q_ref[-1:], width - 1, axis=0)])
        csum = np.cumsum(padded, axis=0)
        q_ref = (csum[width:] - csum[:-width]) / width
    qd_ref = np.diff(np.vstack([path[:1], q_ref]), axis=0) / dt
    return q_ref, qd_ref


@dataclass
class Track:
    """A time-scaled path the executor tracks under a :class:`Governor`.

    Attributes:
        q_ref, qd_ref, ctrl: the reference of :func:`time_scale` and its setpoints per step.
        goal: the planned end (14,); ``sides``: the arms the path moves.
        p: the reference index applied last (fractional under a governor; -1 before the start).
        waiting: the robot waits at the path's end for the person's event (:meth:`Executor.dwell`).
        offset: added to the setpoints while the governor keeps the arm off the path (its
            evasion toward home; None: on the path).
        stop_at: the setpoints while the governor stops the arms where they are (a braking
            stop, then standstill there; None: on the reference).
    """

    q_ref: np.ndarray
    qd_ref: np.ndarray
    ctrl: np.ndarray
    goal: np.ndarray
    sides: tuple[str, ...]
    p: float = -1.0
    sigma: float = 1.0
    waiting: bool = False
    offset: np.ndarray | None = None
    stop_at: np.ndarray | None = None
    _deltas: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    @property
    def end(self) -> int:
        """The index of the path's last setpoint."""
        return len(self.ctrl) - 1

    def deltas(self) -> tuple[np.ndarray, np.ndarray]:
        """``q_ref``'s and ``qd_ref``'s change from each index to the next (0 at the end), for
        the setpoints between indices (taken once per path)."""
        if self._deltas is None:
            self._deltas = (np.diff(self.q_ref, axis=0, append=self.q_ref[-1:]),
                            np.diff(self.qd_ref, axis=0, append=self.qd_ref[-1:]))
        return self._deltas


class Governor(Protocol):
    """Sets the path rate of each physics step of a :class:`Track` (the safety layer,
    :mod:`hrc_sim.robot.guard`): 1 the planned rate, 0 hold, below 0 back along it."""

    def bind(self, executor: Executor) -> None:
        """The governor is put in charge of ``executor`` (:meth:`Executor.use`)."""

    def begin(self, track: Track) -> None:
        """A new path starts."""

    def rate(self, executor: Executor, track: Track, p: float) -> float:
        """The rate of the next step at reference index ``p``."""

    def idle(self, track: Track) -> bool:
        """Nothing to do while waiting at ``track``'s end (nobody near)."""


def moving_sides(path: np.ndarray) -> tuple[str, ...]:
    """The arms whose joints ``path`` (n, 14) moves."""
    return tuple(s for s in SIDES if float(np.ptp(path[:, SIDE_SLICE[s]], axis=0).max()) > 1e-9)


class Executor:
    """Drives YuMi in one ``MjData`` of the packaging scene.

    Args:
        model: the compiled scene (``hrc_sim.cell.scene.load_model``).
        data: its data; the executor steps it.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        m = model
        self.dt = float(m.opt.timestep)
        self.qadr = np.array([m.joint(j).qposadr[0] for j in ARM_ORDER])
        self.dadr = np.array([m.joint(j).dofadr[0] for j in ARM_ORDER])
        self.arm_act = np.array([m.actuator(a).id for s in SIDES for a in ARM_ACTUATORS[s]])
        kp = m.actuator_gainprm[self.arm_act, 0]
        kv = -m.actuator_biasprm[self.arm_act, 2]
        self.feedforward = (kv + m.dof_damping[self.dadr]) / kp
        self.grip_act = {s: m.actuator(GRIPPER_ACTUATORS[s]).id for s in SIDES}
        self.finger_qadr = {s: [m.joint(j).qposadr[0] for j in GRIPPER_JOINTS[s]] for s in SIDES}
        self.finger_dadr = {s: [m.joint(j).dofadr[0] for j in GRIPPER_JOINTS[s]] for s in SIDES}
        self.finger_bodies = {s: [m.jnt_bodyid[m.joint(j).id] for j in GRIPPER_JOINTS[s]]
                              for s in SIDES}
        self.finger_geoms = {s: [np.flatnonzero(m.geom_bodyid == b) for b in self.finger_bodies[s]]
                             for s in SIDES}
        self.tcp = {s: m.site(TCP_SITES[s]).id for s in SIDES}
        self.grip_target = {s: float(data.ctrl[self.grip_act[s]]) for s in SIDES}
        self.grip_mode = {s: "position" for s in SIDES}
        self._inv_vmax = 1.0 / VMAX
        # the arm joints' speeds: the window of dofs that holds them (a view of qvel), copied
        # after every step into rows that are reduced when full or when the ratio is read
        lo, hi = int(self.dadr.min()), int(self.dadr.max()) + 1
        self._arm_qvel, self._in_window = data.qvel[lo:hi], self.dadr - lo
        self._speed, self._speeds = np.zeros(hi - lo), np.zeros((SPEED_ROWS, hi - lo))
        self._noted = 0
        self.max_speed_ratio = 0.0
        self.governor: Governor | None = None  # the safety layer (None: paths as planned)
        self.track: Track | None = None  # the last path followed under the governor

    # -- state ------------------------------------------------------------------------------

    @property
    def max_speed_ratio(self) -> float:
        """The largest ``|qvel| / VMAX`` of any arm joint after a step since it was last set.

        The steps' joint speeds are kept and reduced to every joint's largest ``|qvel|`` in
        batches; the ratio is taken when read: scaling by ``1 / VMAX`` is monotonic, so it is
        the largest of the steps' ratios."""
        self._reduce_speeds()
        peak = float((self._speed[self._in_window] * self._inv_vmax).max())
        return max(self._speed_floor, peak)

    @max_speed_ratio.setter
    def max_speed_ratio(self, value: float) -> None:
        self._speed_floor = float(value)
        self._speed[:] = 0.0
        self._noted = 0

    def _note_speed(self) -> None:
        """Keep the joint speeds of the step just taken (see :attr:`max_speed_ratio`)."""
        n = self._noted
        self._speeds[n] = self._arm_qvel
        self._noted = n + 1
        if n + 1 == SPEED_ROWS:
            self._reduce_speeds()

    def _reduce_speeds(self) -> None:
        if self._noted:
            rows = np.abs(self._speeds[:self._noted])
            np.fmax(self._speed, np.fmax.reduce(rows, axis=0), out=self._speed)
            self._noted = 0

    def arm_q(self) -> np.ndarray:
        """Arm joint angles (14,) in ``ARM_ORDER``."""
        return self.data.qpos[self.qadr].copy()

    def opening(self, side: str) -> float:
        """Mean finger travel (m) of ``side``'s gripper: 0 closed, ``GRIPPER_TRAVEL`` open."""
        return float(np.mean(self.data.qpos[self.finger_qadr[side]]))

    def touching(self, side: str, geoms: np.ndarray) -> bool:
        """Both fingers of ``side`` are in contact with one of ``geoms``."""
        d = self.data
        if d.ncon == 0:
            return False
        pairs = d.contact.geom[: d.ncon]
        hit_obj = np.isin(pairs, geoms)
        for fg in self.finger_geoms[side]:
            hit_f = np.isin(pairs, fg)
            if not np.any((hit_f[:, 0] & hit_obj[:, 1]) | (hit_f[:, 1] & hit_obj[:, 0])):
                return False
        return True

    def rests_on_other(self, geoms: np.ndarray) -> bool:
        """One of ``geoms`` touches something that is neither a finger nor one of ``geoms``."""
        d = self.data
        if d.ncon == 0:
            return False
        pairs = d.contact.geom[: d.ncon]
        fingers = np.concatenate([g for s in SIDES for g in self.finger_geoms[s]])
        mine = np.isin(pairs, geoms)
        other = np.where(mine[:, 0], pairs[:, 1], pairs[:, 0])
        return bool(np.any((mine[:, 0] ^ mine[:, 1]) & ~np.isin(other, fingers)))

    def fingers_touch_anything(self, side: str) -> bool:
        """Each finger of ``side`` touches some geom outside its own gripper."""
        d = self.data
        if d.ncon == 0:
            return False
        pairs = d.contact.geom[: d.ncon]
        own = np.concatenate(self.finger_geoms[side])
        for fg in self.finger_geoms[side]:
            hit_f = np.isin(pairs, fg)
            other = np.where(hit_f[:, 0], pairs[:, 1], pairs[:, 0])
            if not np.any((hit_f[:, 0] | hit_f[:, 1]) & ~np.isin(other, own)):
                return False
        return True

    # -- stepping ---------------------------------------------------------------------------

    def step(self, n: int = 1) -> None:
        """Advance physics ``n`` steps, ramping the gripper setpoints and tracking speed.

        Raises:
            SimulationUnstable: MuJoCo warned (NaN/inf state, bad acceleration, ...).
        """
        m, d = self.model, self.data
        rate = GRIPPER_MAX_SPEED * self.dt
        ctrl, note_speed = d.ctrl, self._note_speed
        grips = [(self.grip_act[s], self.grip_target[s]) for s in SIDES]
        for _ in range(n):
            for a, target in grips:
                c = ctrl[a]
                if c != target:
                    ctrl[a] = c + min(max(target - c, -rate), rate)
            mujoco.mj_step(m, d)
            note_speed()
        check_stable(d, "robot executor")  # MuJoCo resets the data on a NaN: never go on

    def set_gripper(self, side: str, opening: float) -> None:
        """Start moving ``side``'s fingers to ``opening`` (m per finger) at the gripper speed."""
        self.grip_mode[side] = "position"
        self.grip_target[side] = float(np.clip(opening, 0.0, GRIPPER_TRAVEL))

    def follow(self, path: np.ndarray, speed: float, ramp_s: float = 0.15,
               on_step: Callable[[], None] | None = None) -> None:
        """Track a joint path with the arm actuators until its reference ends."""
        q_ref, qd_ref = time_scale(path, speed, ramp_s, self.dt)
        ctrl = q_ref + self.feedforward * qd_ref
        d = self.data
        if self.governor is not None and len(ctrl):
            self.track = Track(q_ref, qd_ref, ctrl, path[-1].copy(), moving_sides(path))
            self.governor.begin(self.track)
            self._drive(self.track, None, on_step)
        else:
            for i in range(len(ctrl)):
                d.ctrl[self.arm_act] = ctrl[i]
                self.step()
                if on_step is not None:
                    on_step()
        if len(ctrl):
            d.ctrl[self.arm_act] = q_ref[-1]
        else:
            d.ctrl[self.arm_act] = path[-1]

    def use(self, governor: Governor | None) -> None:
        """Put ``governor`` in charge of the paths from now on (None: as planned)."""
        self.governor = governor
        if governor is not None:
            governor.bind(self)

    def _drive(self, track: Track, steps: int | None,
               on_step: Callable[[], None] | None = None) -> None:
        """Step along ``track`` at the governor's rates: to its end (``steps`` None), or for
        ``steps`` physics steps. At the planned rate (1) on whole indices the setpoints are
        exactly :meth:`follow`'s, so a governor that never intervenes changes nothing."""
        g, ctrl, act, ff = self.governor, self.data.ctrl, self.arm_act, self.feedforward
        end, p, n, shifted = track.end, track.p, 0, False
        q_ref, qd_ref, setpoints, step, last = track.q_ref, track.qd_ref, track.ctrl, self.step, \
            float(track.end)
        while (p < end or track.offset is not None) if steps is None else (n < steps):
            sigma = g.rate(self, track, p)
            q = min(max(p + sigma, 0.0), last)
            off, stop = track.offset, track.stop_at
            if stop is not None:
                ctrl[act] = stop
            elif off is None and not shifted and sigma == 1.0 and q == int(q) and q != p:
                ctrl[act] = setpoints[int(q)]
            elif off is not None or shifted or q != p or sigma != track.sigma:
                k = int(q)
                f = q - k
                dq, dqd = track.deltas()
                x = q_ref[k] + f * dq[k] + ff * (sigma * (qd_ref[k] + f * dqd[k]))
                ctrl[act] = x if off is None else x + off
            shifted = off is not None or stop is not None
            p, track.p, track.sigma = q, q, sigma
            step()
            n += 1
            if on_step is not None:
                on_step()

    def dwell(self, n: int, back_off: bool = False) -> None:
        """Hold still for ``n`` physics steps (waiting for the person's event). Under a
        governor and with ``back_off``, the arm may back away along its last path while the
        person is close, and come forward again once clear (see :meth:`rejoin`)."""
        t = self.track
        if self.governor is None or t is None or not back_off or self.governor.idle(t):
            self.step(n)
            return
        t.waiting = True
        self._drive(t, n)
        t.waiting = False
        if t.p >= t.end and t.offset is None:
            self.data.ctrl[self.arm_act] = t.q_ref[-1]

    def rejoin(self) -> bool:
        """Back to the end of the last path after :meth:`dwell` backed away (or left the path),
        and settled there; False if it did not settle."""
        t = self.track
        if self.governor is None or t is None or (t.p >= t.end and t.offset is None):
            return True
        self._drive(t, None)
        self.data.ctrl[self.arm_act] = t.q_ref[-1]
        return self.settle(t.goal, t.sides)

    def settle(self, end: np.ndarray, sides: Iterable[str], timeout: float = 1.5,
               supported: Callable[[], bool] | None = None) -> bool:
        """Step until the arms ``sides`` have stopped at the planned configuration ``end``
        (14,), or, when placing something, stopped once ``supported()`` says it rests on its
        support; False on timeout."""
        d = self.data
        idx = np.concatenate([np.arange(14)[SIDE_SLICE[s]] for s in sides])
        t_end = d.time + timeout
        while True:
            if np.max(np.abs(d.qvel[self.dadr[idx]])) < SETTLE_SPEED and (
                    np.max(np.abs(d.qpos[self.qadr[idx]] - end[idx])) < SETTLE_JOINT_TOL
                    or (supported is not None and supported())):
                return True
            if d.time >= t_end:
                return False
            self.step(CHECK_EVERY)

    def grip(self, sides: Iterable[str], timeout: float = 1.5) -> bool:
        """Close ``sides``' grippers at the gripper speed until both fingers of each touch
        something, then squeeze with the rated force; True once all fingers have stopped."""
        d = self.data
        sides = list(sides)
        for s in sides:
            self.grip_mode[s] = "grip"
            self.grip_target[s] = 0.0
        squeezing: set[str] = set()
        t_end = d.time + timeout
        calm = 0
        while d.time < t_end:
            self.step(CHECK_EVERY)
            for s in sides:
                if s not in squeezing and self.fingers_touch_anything(s):
                    squeezing.add(s)
                    d.ctrl[self.grip_act[s]] = 0.0  # force mode: the force range sets the grip
            if len(squeezing) == len(sides):
                speed = max(np.max(np.abs(d.qvel[self.finger_dadr[s]])) for s in sides)
                calm = calm + 1 if speed < 0.002 else 0
                if calm >= 2:
                    return True
            if any(self.opening(s) < 1e-3 for s in sides):
                return False  # closed on nothing
        return False

    def release(self, sides: Iterable[str], opening: float, timeout: float = 1.5) -> bool:
        """Open ``sides``' grippers to ``opening`` (m per finger); True once they are there."""
        d = self.data
        sides = list(sides)
        for s in sides:
            d.ctrl[self.grip_act[s]] = self.opening(s)  # leave force mode from where it is
            self.set_gripper(s, opening)
        t_end = d.time + timeout
        while d.time < t_end:
            self.step(CHECK_EVERY)
            if all(self.opening(s) > opening - 5e-4 for s in sides):
                return True
        return False

    def wait_until(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Step until ``condition()`` holds (checked every few steps); False on timeout."""
        t_end = self.data.time + timeout
        while not condition():
            if self.data.time >= t_end:
                return False
            self.step(CHECK_EVERY)
        return True

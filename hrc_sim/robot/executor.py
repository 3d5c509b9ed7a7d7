"""Runs planned joint paths and gripper commands on YuMi in MuJoCo physics (``mj_step``).

The arms are driven only through their position actuators. A path is time-scaled (trapezoidal
profile of the path parameter, which is the path's own lower-bound time, so that ``speed = 1``
moves the slowest joint of every step at its axis speed limit); the actuator setpoint is the
reference plus a velocity feed-forward ``(kv + damping) / kp * qd_ref``, which turns the servo's
``kp (ctrl - q) - kv qd`` into a PD tracker ``kp (q_ref - q) + kv (qd_ref - qd)``.

The grippers behave like ABB's smart gripper: position moves ramp the setpoint at no more than
``GRIPPER_MAX_SPEED``; a *grip* closes at that speed until both fingers touch something, then
commands full closure, which the actuator's force range turns into the rated grip force. Nothing
is welded or teleported: whatever the fingers hold, they hold by contact and friction.

Every phase ends on the physical state (arrived and slow, fingers stopped on the object, ...), and
all times are simulated time (``data.time``). The executor records the largest ratio
``|qvel| / VMAX`` of any arm joint while it runs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

import mujoco
import numpy as np

from assets.yumi import (
    ARM_ACTUATORS,
    GRIPPER_ACTUATORS,
    GRIPPER_JOINTS,
    GRIPPER_MAX_SPEED,
    GRIPPER_TRAVEL,
    SIDES,
    TCP_SITES,
)
from hrc_sim.robot.planner import ARM_ORDER, HOME, SIDE_SLICE, VMAX, Goal, TcpTarget, step_times

SETTLE_POS_TOL = 0.002  # m, TCP distance to its goal at which an arm has arrived
SETTLE_JOINT_TOL = 0.01  # rad, joint distance to home at which an arm has arrived
SETTLE_SPEED = 0.05  # rad/s, every arm joint slower than this: the arm has stopped
CHECK_EVERY = 5  # physics steps between checks of the (costlier) end conditions


def time_scale(path: np.ndarray, speed: float, ramp_s: float, dt: float,
               smooth_s: float = 0.06) -> tuple[np.ndarray, np.ndarray]:
    """Reference positions and velocities at every physics step along ``path``.

    The path parameter follows a trapezoidal rate profile; the resulting joint reference is then
    averaged over a sliding window of ``smooth_s``, which rounds the path's corners (where the
    IK's limiting joint changes from one step to the next) into bounded accelerations. An
    average never exceeds the largest speed it averages, so the reference stays within
    ``speed`` times the axis limits.

    Args:
        path: (n, 14) arm joint path.
        speed: peak rate of the path parameter, as a fraction of the axis speed limits (0, 1].
        ramp_s: time to reach the peak rate from rest (and to stop from it).
        dt: physics time step (s).
        smooth_s: width of the moving-average window (s); it adds that much to the motion.

    Returns:
        ``(q_ref, qd_ref)``, each (steps, 14); empty when the path does not move.
    """
    s_pts = np.concatenate([[0.0], np.cumsum(step_times(path))])
    total = s_pts[-1]
    if total <= 1e-9:
        return np.zeros((0, path.shape[1])), np.zeros((0, path.shape[1]))
    accel = speed / ramp_s
    if total < speed * ramp_s:  # never reaches the peak: triangular profile
        t_acc = np.sqrt(total / accel)
        peak = accel * t_acc
        t_end = 2.0 * t_acc
    else:
        t_acc, peak = ramp_s, speed
        t_end = total / speed + ramp_s
    t = np.arange(1, int(np.ceil(t_end / dt)) + 1) * dt
    t = np.minimum(t, t_end)
    s = np.where(
        t < t_acc, 0.5 * accel * t**2,
        np.where(t < t_end - t_acc, 0.5 * accel * t_acc**2 + peak * (t - t_acc),
                 total - 0.5 * accel * np.maximum(t_end - t, 0.0) ** 2))
    s = np.clip(s, 0.0, total)
    q_ref = np.stack([np.interp(s, s_pts, path[:, j]) for j in range(path.shape[1])], axis=1)
    width = max(1, int(round(smooth_s / dt)))
    if width > 1:
        padded = np.vstack([np.repeat(path[:1], width, axis=0), q_ref,
                            np.repeat(q_ref[-1:], width - 1, axis=0)])
        csum = np.cumsum(padded, axis=0)
        q_ref = (csum[width:] - csum[:-width]) / width
    qd_ref = np.diff(np.vstack([path[:1], q_ref]), axis=0) / dt
    return q_ref, qd_ref


class Executor:
    """Drives YuMi in one ``MjData`` of the packaging scene.

    Args:
        model: the compiled scene (``hrc_sim.scene.load_model``).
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
        self.max_speed_ratio = 0.0

    # -- state ------------------------------------------------------------------------------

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
        """Advance physics ``n`` steps, ramping the gripper setpoints and tracking speed."""
        m, d = self.model, self.data
        rate = GRIPPER_MAX_SPEED * self.dt
        for _ in range(n):
            for s in SIDES:
                a = self.grip_act[s]
                target = self.grip_target[s]
                d.ctrl[a] += np.clip(target - d.ctrl[a], -rate, rate)
            mujoco.mj_step(m, d)
            ratio = float(np.max(np.abs(d.qvel[self.dadr]) / VMAX))
            if ratio > self.max_speed_ratio:
                self.max_speed_ratio = ratio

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
        for i in range(len(ctrl)):
            d.ctrl[self.arm_act] = ctrl[i]
            self.step()
            if on_step is not None:
                on_step()
        if len(ctrl):
            d.ctrl[self.arm_act] = q_ref[-1]
        else:
            d.ctrl[self.arm_act] = path[-1]

    def settle(self, goals: Mapping[str, Goal], home: np.ndarray, timeout: float = 1.5) -> bool:
        """Step until every arm in ``goals`` is at its goal and slow; False on timeout."""
        d = self.data
        sides = list(goals)
        dofs = np.concatenate([self.dadr[SIDE_SLICE[s]] for s in sides])
        t_end = d.time + timeout
        while True:
            if np.max(np.abs(d.qvel[dofs])) < SETTLE_SPEED and all(
                    self._arrived(s, g, home) for s, g in goals.items()):
                return True
            if d.time >= t_end:
                return False
            self.step(CHECK_EVERY)

    def _arrived(self, side: str, goal: Goal, home: np.ndarray) -> bool:
        if goal == HOME:
            sl = SIDE_SLICE[side]
            return bool(np.max(np.abs(self.data.qpos[self.qadr[sl]] - home[sl])) < SETTLE_JOINT_TOL)
        assert isinstance(goal, TcpTarget)
        err = np.linalg.norm(self.data.site_xpos[self.tcp[side]] - np.asarray(goal.pos))
        return bool(err < SETTLE_POS_TOL)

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

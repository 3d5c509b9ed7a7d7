"""The person's body actions on a timeline: stand, turn, walk, reach, lift, place, release, wrap.

:class:`Planner` appends each action to a :class:`~hrc_sim.human.mocap.timeline.Timeline` while it
tracks where the person and the objects are; :mod:`hrc_sim.human.mocap.session` strings the actions
into the packaging task. Object sizes the layout does not give (sheet and tape) are here.
"""

from __future__ import annotations

import numpy as np

from hrc_sim.cell.layout import Layout
from hrc_sim.human.mocap.foot import FootShape, rolling_foot_tracks
from hrc_sim.human.mocap.gait import (
    foot_tracks,
    gait_phase,
    min_jerk,
    schedule_steps,
    smooth_path,
    speed_profile,
    walk_ratio_phase,
    wrap_angle,
)
from hrc_sim.human.mocap.partners import PartnerStyle
from hrc_sim.human.mocap.pose import HANDS, BodyModel, solve_reach
from hrc_sim.human.mocap.rotations import apply, norm, rot_z
from hrc_sim.human.mocap.styles import V1, MotionStyle
from hrc_sim.human.mocap.timeline import Timeline

WRAP_LIFT_M = 0.15
SHEET_GRIP = np.array([0.0, 0.0, 0.06])
TAPE_GRIP = np.array([0.0, 0.0, 0.06])
TAPE_CENTRE_DZ = 0.025
SHEET_DZ = 0.01
PALM = 0.04  # wrist centre outside the box side
APPROACH = 0.35  # the last metres of a walk run straight along the final heading
MAX_TURN_RATE = 2.5  # rad/s, body yaw while walking
ACCEL = 1.8  # m/s^2, gait initiation reaches cruise speed within about two steps



def unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(norm(v)), 1e-9)


def _rate_limited(yaw: np.ndarray, max_step: float) -> np.ndarray:
    """Follow ``yaw`` with at most ``max_step`` rad per frame (a body cannot spin)."""
    out = np.empty_like(yaw)
    cur = float(yaw[0])
    for i, y in enumerate(yaw.tolist()):
        cur += min(max(y - cur, -max_step), max_step)
        out[i] = cur
    return out


class Planner:
    """Appends body actions to a :class:`Timeline` while tracking where the person is.

    ``motion`` (:mod:`hrc_sim.human.mocap.styles`) changes how the body moves within each action,
    never an action's length: every style gives the same frames for the same plan.
    """

    def __init__(self, fps: float, style: PartnerStyle, model: BodyModel, layout: Layout,
                 rng: np.random.Generator, start_xy: np.ndarray, start_yaw: float,
                 motion: MotionStyle = V1) -> None:
        self.style, self.model, self.layout, self.rng = style, model, layout, rng
        self.motion = motion
        toe = model.skeleton.offsets[model.idx("l_toe")]
        self.foot_shape = FootShape(model.ankle_h, float(toe[0]), 0.065 * float(toe[0]) / 0.14)
        self.h = style.height
        tl = self.tl = Timeline(fps)
        self.objects: list[str] = []
        self.phi = 0.0
        lat = np.array([-np.sin(start_yaw), np.cos(start_yaw)])
        half = 0.5 * style.step_width * self.h
        feet = np.array([[*(start_xy + lat * half), model.ankle_h],
                         [*(start_xy - lat * half), model.ankle_h]])
        for name, value in (("xy", start_xy), ("yaw", start_yaw), ("bend", 0.0), ("squat", 0.0),
                            ("twist", 0.0), ("phi", 0.0), ("amp", 0.0), ("feet", feet),
                            ("feet_yaw", [start_yaw + style.toe_out, start_yaw - style.toe_out]),
                            ("feet_pitch", [0.0, 0.0]), ("feet_swing", [0.0, 0.0]),
                            ("gaze", [*(start_xy + 2.0 * np.array([lat[1], -lat[0]])), 1.0])):
            tl.add(name, value)
        for hand in HANDS:
            tl.add(f"{hand}.w", 0.0)
            tl.add(f"{hand}.obj", -1.0)
            tl.add(f"{hand}.grip", np.zeros(3))
            tl.add(f"{hand}.decoy", np.zeros(3))
            tl.add(f"{hand}.commit", 1.0)

    # ------------------------------------------------------------------ state
    @property
    def xy(self) -> np.ndarray:
        return self.tl.last["xy"].copy()

    @property
    def yaw(self) -> float:
        return float(self.tl.last["yaw"])

    def add_object(self, name: str, pos: np.ndarray, yaw: float = 0.0) -> None:
        """An object standing at ``pos`` (its centre) from the start of the session."""
        for ch, v in ((".wpos", pos), (".wyaw", yaw), (".lpos", np.zeros(3)), (".lyaw", 0.0),
                      (".c", 0.0)):
            self.tl.add(name + ch, v)
        self.objects.append(name)

    def object_pose(self, name: str) -> tuple[np.ndarray, float]:
        """Current world pose of a resting object."""
        return self.tl.last[f"{name}.wpos"].copy(), float(self.tl.last[f"{name}.wyaw"])

    def _ramp(self, n: int, key: str, target: float | np.ndarray, lead: float = 1.0
              ) -> np.ndarray:
        u = np.linspace(0.0, 1.0, n)
        last = self.tl.last[key]
        b = min_jerk(u * lead).reshape((n,) + (1,) * np.ndim(last))
        return last + b * (np.asarray(target) - last)

    def _lead(self, lead: float) -> float:
        """How far a trunk ramp of a reach leads the hand (none with ``reach_sync``)."""
        return 1.0 if self.motion.reach_sync else lead

    def _feet(self, n: int, phi: np.ndarray, steps: list, clearance: float, pitch_amp: float,
              advance: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The feet channels of an action's ``steps``: ankle positions, yaws, pitches and
        which foot swings (1) in each frame (``advance``: the pelvis's path per frame, m)."""
        start, start_yaw = self.tl.last["feet"][:, :2], self.tl.last["feet_yaw"]
        if self.motion.foot_roll:
            pos, fyaw, pitch, _, _ = rolling_foot_tracks(n, phi, start, start_yaw, steps,
                                                         self.foot_shape, clearance, self.motion,
                                                         advance)
        else:
            pos, fyaw, pitch, _, _ = foot_tracks(n, start, start_yaw, steps, self.model.ankle_h,
                                                 clearance, pitch_amp)
        swing = np.zeros((n, 2))
        for st in steps:
            swing[st.lift + 1:st.land, st.foot] = 1.0
        return {"feet": pos, "feet_yaw": fyaw, "feet_pitch": pitch, "feet_swing": swing}

    def _next_phi(self, first_foot: int) -> float:
        p = int(np.ceil(self.phi + 1e-9))
        return float(p + 1 if p % 2 != first_foot else p)

    # ------------------------------------------------------------------ actions
    def stand(self, seconds: float) -> None:
        """Stand still (feet planted, hands and trunk as they are)."""
        self.tl.extend(self.tl.frames(seconds), {"amp": 0.0, "feet_pitch": np.zeros(2)})

    def turn_to(self, yaw_to: float) -> None:
        """Turn on the spot with small steps (nothing for less than 20 degrees)."""
        d = float(wrap_angle(yaw_to - self.yaw))
        if abs(d) < 0.35:
            return
        n_steps = 2 if abs(d) < 1.2 else 3 if abs(d) < 2.3 else 4
        step_t = 0.42 * (1.25 / self.style.speed) ** 0.3
        n = self.tl.frames(n_steps * step_t + 0.1)
        first = 0 if d > 0 else 1
        phi0 = self._next_phi(first)
        phi = np.linspace(0.0, n_steps, n)
        yaw0, xy = self.yaw, self.xy
        half = 0.5 * self.style.step_width * self.h

        def foothold(k: int, _mid: float, foot: int) -> tuple[np.ndarray, float]:
            y = yaw0 + d * min(1.0, (k + 1) / max(1, n_steps - 1))
            side = 1.0 if foot == 0 else -1.0
            return (xy + side * half * np.array([-np.sin(y), np.cos(y)]),
                    y + side * self.style.toe_out)

        steps = schedule_steps(phi, first, foothold)
        feet = self._feet(n, phi, steps, 0.055 * self.h, 0.1)
        u = np.linspace(0.0, 1.0, n)
        self.tl.extend(n, {"yaw": yaw0 + d * min_jerk(u), "phi": phi0 + phi,
                           "amp": 0.25 * np.sin(np.pi * u), **feet})
        self.phi = phi0 + n_steps

    def walk(self, route: list[np.ndarray], goal_yaw: float, speed: float,
             dips: tuple[tuple[float, float, float], ...] = (),
             gaze_end: np.ndarray | None = None) -> None:
        """Walk along a smoothed ``route`` (starting here), arriving facing ``goal_yaw``."""
        path = smooth_path([self.xy] + list(route))
        if path.length < 0.15:
            self.turn_to(goal_yaw)
            return
        _, h0 = path.at(np.array(min(0.3, 0.5 * path.length)))
        self.turn_to(float(h0))
        s = speed_profile(path.length, speed, ACCEL, self.tl.fps, dips)
        n = len(s)
        t = np.arange(n) / self.tl.fps
        yaw0 = self.yaw

        def body_yaw_along(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            pts, head = path.at(s)
            head = head - 2 * np.pi * np.round((head[0] - yaw0) / (2 * np.pi))
            return pts, _rate_limited(head + (yaw0 - head[0]) * (1.0 - min_jerk(t / 0.6)),
                                      MAX_TURN_RATE / self.tl.fps)

        pts, body_yaw = body_yaw_along(s)
        m = self.motion
        if m.peak_blend > 0.0:  # a higher peak within the same duration
            s = (1.0 - m.peak_blend) * s + m.peak_blend * path.length * min_jerk(
                np.arange(n) / (n - 1))
            # the same final yaw as the plain profile's (the turn that follows is the same)
            yaw_end = body_yaw[-1]
            pts, body_yaw = body_yaw_along(s)
            body_yaw = body_yaw + (yaw_end - body_yaw[-1]) * min_jerk(t / max(t[-1], 1e-9))
        v = np.gradient(s) * self.tl.fps
        st = self.style
        step_len = st.step_length * self.h * m.step_length_scale
        if m.walk_ratio_cadence:
            # no step longer than max_step_ratio step lengths of pelvis travel
            most = int(np.ceil(path.length / (m.max_step_ratio * step_len))) + 1
            phi = walk_ratio_phase(v, self.tl.fps, step_len, st.speed, most)
        else:
            # each foot covers the whole path; the first and last steps are half strides
            min_steps = int(np.ceil(path.length / step_len)) + 1
            phi = gait_phase(v, self.tl.fps, st.speed / step_len, st.speed, min_steps)
        phi0 = float(np.ceil(self.phi - 1e-9))  # continuous phase: no jump in the arm swing
        first = int(phi0) % 2
        half = 0.5 * st.step_width * self.h

        def foothold(_k: int, mid: float, foot: int) -> tuple[np.ndarray, float]:
            i = min(int(np.searchsorted(phi, mid)), n - 1)
            y = body_yaw[i]
            side = 1.0 if foot == 0 else -1.0
            return pts[i] + side * half * np.array([-np.sin(y), np.cos(y)]), y + side * st.toe_out

        steps = schedule_steps(phi, first, foothold)
        feet = self._feet(n, phi, steps, 0.07 * self.h, 0.2, np.gradient(s))
        look, _ = path.at(s + 1.5)
        look = np.concatenate([look, np.full((n, 1), 0.6)], 1)
        if gaze_end is not None:
            b = min_jerk((s + 1.5 - path.length) / 1.5)[:, None]
            look = look + b * (np.asarray(gaze_end) - look)
        amp = np.clip(v / st.speed, 0.0, 1.0) ** 0.7
        amp = amp * min_jerk(t / 0.4) * min_jerk((t[-1] - t) / 0.4)
        self.tl.extend(n, {"xy": pts, "yaw": body_yaw, "phi": phi0 + phi, "amp": amp,
                           **feet, "gaze": look,
                           "bend": self._ramp(n, "bend", 0.0, 2.5),
                           "squat": self._ramp(n, "squat", 0.0, 2.5),
                           "twist": self._ramp(n, "twist", 0.0, 2.5)})
        self.phi = phi0 + float(phi[-1])
        self.turn_to(goal_yaw)

    def _grip_world(self, obj: str | None, grip: np.ndarray) -> np.ndarray:
        if obj is None:
            return np.asarray(grip, dtype=np.float64)
        p, y = self.object_pose(obj)
        return p + apply(rot_z(y), grip)

    def reach(self, hands: dict[str, tuple[str | None, np.ndarray, np.ndarray | None]],
              seconds: float, commit_fraction: float) -> None:
        """Bend and bring hands to grip points; ``hands[h] = (object or None, grip, decoy)``.

        ``grip`` is in the object's frame (world when the object is None); a hand first heads
        for ``decoy`` (world) and turns to the grip after ``commit_fraction`` of the reach.
        """
        n = self.tl.frames(seconds)
        u = np.linspace(0.0, 1.0, n)
        targets = {h: self._grip_world(o, g) for h, (o, g, _) in hands.items()}
        bend, squat, twist = solve_reach(self.model, self.style, self.xy, self.yaw, targets)
        values = {"amp": 0.0, "feet_pitch": np.zeros(2),
                  "bend": self._ramp(n, "bend", bend, self._lead(1.5)),
                  "squat": self._ramp(n, "squat", squat, self._lead(1.5)),
                  "twist": self._ramp(n, "twist", twist, self._lead(1.3))}
        cf = min(max(commit_fraction, 0.0), 0.95)
        gaze_goal = np.mean(list(targets.values()), axis=0)
        gaze_decoy = np.mean([d if d is not None else targets[h]
                              for h, (_, _, d) in hands.items()], axis=0)
        gaze_commit = min_jerk((u - 0.8 * cf) / (1.0 - 0.8 * cf))[:, None]
        g0 = self.tl.last["gaze"]
        gaze = gaze_decoy + gaze_commit * (gaze_goal - gaze_decoy)
        values["gaze"] = g0 + min_jerk(u * 3.0)[:, None] * (gaze - g0)
        objects = self.objects
        for h, (obj, grip, decoy) in hands.items():
            values[f"{h}.w"] = min_jerk(u)
            values[f"{h}.obj"] = -1.0 if obj is None else float(objects.index(obj))
            values[f"{h}.grip"] = grip
            if decoy is None:
                values[f"{h}.decoy"] = targets[h]
                values[f"{h}.commit"] = 1.0
            else:
                values[f"{h}.decoy"] = decoy
                values[f"{h}.commit"] = min_jerk((u - cf) / (1.0 - cf))
        self.tl.extend(n, values)

    def lift(self, obj: str, lpos: np.ndarray, seconds: float) -> None:
        """Take a gripped object into the carried pose ``lpos`` (body frame) and stand up."""
        n = self.tl.frames(seconds)
        _, oyaw = self.object_pose(obj)
        self.tl.last[f"{obj}.lpos"] = np.asarray(lpos, dtype=np.float64)
        self.tl.last[f"{obj}.lyaw"] = np.array(float(wrap_angle(oyaw - self.yaw)))
        u = np.linspace(0.0, 1.0, n)
        lead = 1.3 if self.motion.reach_sync else 1.0  # with the object, or after it
        self.tl.extend(n, {f"{obj}.c": min_jerk(u * 1.3), "amp": 0.0,
                           "bend": self._ramp(n, "bend", 0.03, lead),
                           "squat": self._ramp(n, "squat", 0, lead),
                           "twist": self._ramp(n, "twist", 0.0, lead),
                           "gaze": self._ramp(n, "gaze", self._ahead(2.0, 0.8), 1.5)})

    def place(self, obj: str, pos: np.ndarray, yaw: float, seconds: float,
              decoy: np.ndarray | None = None, commit_fraction: float = 0.0) -> int:
        """Put a carried object down at world pose (pos, yaw); returns the frame it arrives.

        With a ``decoy`` the object first heads for it and turns to ``pos`` after
        ``commit_fraction`` of the motion.
        """
        n = self.tl.frames(seconds)
        u = np.linspace(0.0, 1.0, n)
        pos = np.asarray(pos, dtype=np.float64)
        hands = {h: self.tl.last[f"{h}.grip"] for h in HANDS
                 if self.tl.last[f"{h}.w"] > 0.5 and
                 int(self.tl.last[f"{h}.obj"]) == self.objects.index(obj)}
        targets = {h: pos + apply(rot_z(yaw), g) for h, g in hands.items()}
        bend, squat, twist = solve_reach(self.model, self.style, self.xy, self.yaw, targets)
        if decoy is None:
            wpos = np.broadcast_to(pos, (n, 3))
        else:
            cf = min(max(commit_fraction, 0.0), 0.95)
            wpos = decoy + min_jerk((u - cf) / (1.0 - cf))[:, None] * (pos - decoy)
        g0 = self.tl.last["gaze"]
        self.tl.extend(n, {f"{obj}.wpos": wpos, f"{obj}.wyaw": yaw,
                           f"{obj}.c": 1.0 - min_jerk(u), "amp": 0.0,
                           "feet_pitch": np.zeros(2),
                           "bend": self._ramp(n, "bend", bend, self._lead(1.1)),
                           "squat": self._ramp(n, "squat", squat, self._lead(1.1)),
                           "twist": self._ramp(n, "twist", twist, self._lead(1.2)),
                           "gaze": g0 + min_jerk(u * 2.5)[:, None] * (wpos - g0)})
        return self.tl.n - 1

    def release(self, hands: tuple[str, ...], seconds: float) -> None:
        """Let go with ``hands`` and stand up straight."""
        n = self.tl.frames(seconds)
        lead = 1.3 if self.motion.reach_sync else 1.0  # with the hands, or after them
        values = {"amp": 0.0, "bend": self._ramp(n, "bend", 0.0, lead),
                  "squat": self._ramp(n, "squat", 0.0, lead),
                  "twist": self._ramp(n, "twist", 0.0, lead)}
        for h in hands:
            values[f"{h}.w"] = self._ramp(n, f"{h}.w", 0.0, 1.3)
        self.tl.extend(n, values)

    def wrap_box(self, box: str, box_height: float, box_width: float, tape: str,
                 tape_hand: str, seconds: float) -> None:
        """Circle the (robot-lifted) box with the tape; the other hand holds the tape end."""
        n = self.tl.frames(seconds)
        u = np.linspace(0.0, 1.0, n)
        centre = self.object_pose(box)[0] + [0.0, 0.0, WRAP_LIFT_M]
        lat = np.array([-np.sin(self.yaw), np.cos(self.yaw), 0.0])
        ry, rz = 0.5 * box_width + 0.07, 0.5 * box_height + 0.06
        loops = 2.0
        theta = 0.5 * np.pi + 2 * np.pi * loops * min_jerk((u - 0.12) / 0.76)
        ring = centre + np.cos(theta)[:, None] * ry * lat + np.sin(theta)[:, None] * rz * [0, 0, 1]
        tyaw = float(self.tl.last[f"{tape}.lyaw"]) + self.yaw
        tape_pos = ring - apply(rot_z(tyaw), TAPE_GRIP)
        c = 1.0 - min_jerk(u / 0.12) + min_jerk((u - 0.88) / 0.12)
        other = "l" if tape_hand == "r" else "r"
        hold = centre + [0.0, 0.0, 0.5 * box_height + 0.05] + 0.4 * ry * lat * (
            1.0 if other == "l" else -1.0)
        w_other = min_jerk(u / 0.15) - min_jerk((u - 0.85) / 0.15)
        extremes = centre + np.array([ry * lat, -ry * lat, [0, 0, rz], [0, 0, -rz]])
        bend, squat, twist = solve_reach(self.model, self.style, self.xy, self.yaw,
                                         {tape_hand: extremes, other: hold})
        self.tl.extend(n, {
            f"{tape}.wpos": tape_pos, f"{tape}.wyaw": tyaw, f"{tape}.c": c, "amp": 0.0,
            "bend": bend * (min_jerk(u / 0.15) - min_jerk((u - 0.85) / 0.15)),
            "squat": squat * (min_jerk(u / 0.15) - min_jerk((u - 0.85) / 0.15)),
            "twist": 0.0, "gaze": centre,
            f"{other}.w": w_other, f"{other}.obj": -1.0, f"{other}.grip": hold,
            f"{other}.decoy": hold, f"{other}.commit": 1.0})

    def _ahead(self, dist: float, z: float) -> np.ndarray:
        return np.array([*(self.xy + dist * np.array([np.cos(self.yaw), np.sin(self.yaw)])), z])

"""The packaging task (DESIGN.md §2) as a plan of body actions, with its ground truth.

A session: walk from ``human_start`` to the box storage, pick box type k with both hands (hands
on the box's sides), carry it to the table, place it at L or R (the **box** event: the box
rests on the table); then fetch an air-bubble sheet and put it into the box (**bubble** event:
the sheet is placed) or fetch the tape (**wrap** event: the tape is lifted off its table). After
a bubble, bubble or wrap again; after a wrap the person carries the tape to the box, wraps it,
returns the tape, and either fetches another box or stops.

Intent is revealed gradually:
- walks toward one of two alternatives (box types, L/R, sheet/tape) first head for a point
  common to both (``divergence_fraction`` of the way to the pair's middle), then diverge;
- the standing spot lies between the middle of the pair and the chosen object (``spot_blend``);
- a reaching hand (and the gaze) first heads for the middle of the pair and commits to the
  chosen object only after ``reach_commit_fraction`` of the reach;
- some walks hesitate at the divergence point (a slow-down, or a feint toward the other side).

Object sizes that the layout does not give (sheet and tape): a sheet is picked 6 cm above its
stack's table top and laid 2 cm above the box's floor; the tape roll's centre is 2.5 cm above its
table, gripped 6 cm above that; while wrapping, the hands circle the box as if lifted by
``WRAP_LIFT_M`` (the robot lifts it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_sim.layout import Layout
from hrc_sim.mocap.gait import (
    foot_tracks,
    gait_phase,
    min_jerk,
    schedule_steps,
    smooth_path,
    speed_profile,
    wrap_angle,
)
from hrc_sim.mocap.partners import PartnerStyle
from hrc_sim.mocap.pose import HANDS, BodyModel, solve_reach
from hrc_sim.mocap.rotations import rot_z
from hrc_sim.mocap.timeline import Timeline

WRAP_LIFT_M = 0.15
SHEET_GRIP = np.array([0.0, 0.0, 0.06])
TAPE_GRIP = np.array([0.0, 0.0, 0.06])
TAPE_CENTRE_DZ = 0.025
SHEET_DZ = 0.01
PALM = 0.04  # wrist centre outside the box side
APPROACH = 0.35  # the last metres of a walk run straight along the final heading
MAX_TURN_RATE = 2.5  # rad/s, body yaw while walking
ACCEL = 1.8  # m/s^2, gait initiation reaches cruise speed within about two steps


@dataclass
class PlanKnobs:
    """The generator knobs the planner needs (see ``GeneratorConfig`` for their meaning)."""

    divergence_fraction: float
    spot_blend: float
    reach_commit_fraction: float
    hesitation_prob: float
    bubble_prob: float
    max_bubbles: int
    second_box_prob: float


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-9)


def _rate_limited(yaw: np.ndarray, max_step: float) -> np.ndarray:
    """Follow ``yaw`` with at most ``max_step`` rad per frame (a body cannot spin)."""
    out = np.empty_like(yaw)
    cur = float(yaw[0])
    for i, y in enumerate(yaw.tolist()):
        cur += min(max(y - cur, -max_step), max_step)
        out[i] = cur
    return out


class Planner:
    """Appends body actions to a :class:`Timeline` while tracking where the person is."""

    def __init__(self, fps: float, style: PartnerStyle, model: BodyModel, layout: Layout,
                 rng: np.random.Generator, start_xy: np.ndarray, start_yaw: float) -> None:
        self.style, self.model, self.layout, self.rng = style, model, layout, rng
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
                            ("feet_pitch", [0.0, 0.0]),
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
        feet = self.tl.last["feet"]
        pos, fyaw, pitch, _, _ = foot_tracks(n, feet[:, :2], self.tl.last["feet_yaw"], steps,
                                             self.model.ankle_h, 0.055 * self.h, 0.1)
        u = np.linspace(0.0, 1.0, n)
        self.tl.extend(n, {"yaw": yaw0 + d * min_jerk(u), "phi": phi0 + phi,
                           "amp": 0.25 * np.sin(np.pi * u), "feet": pos, "feet_yaw": fyaw,
                           "feet_pitch": pitch})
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
        pts, head = path.at(s)
        t = np.arange(n) / self.tl.fps
        yaw0 = self.yaw
        head = head - 2 * np.pi * np.round((head[0] - yaw0) / (2 * np.pi))
        body_yaw = _rate_limited(head + (yaw0 - head[0]) * (1.0 - min_jerk(t / 0.6)),
                                 MAX_TURN_RATE / self.tl.fps)
        v = np.gradient(s) * self.tl.fps
        st = self.style
        step_len = st.step_length * self.h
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
        pos, fyaw, pitch, _, _ = foot_tracks(n, self.tl.last["feet"][:, :2],
                                             self.tl.last["feet_yaw"], steps, self.model.ankle_h,
                                             0.07 * self.h, 0.2)
        look, _ = path.at(s + 1.5)
        look = np.concatenate([look, np.full((n, 1), 0.6)], 1)
        if gaze_end is not None:
            b = min_jerk((s + 1.5 - path.length) / 1.5)[:, None]
            look = look + b * (np.asarray(gaze_end) - look)
        amp = np.clip(v / st.speed, 0.0, 1.0) ** 0.7
        amp = amp * min_jerk(t / 0.4) * min_jerk((t[-1] - t) / 0.4)
        self.tl.extend(n, {"xy": pts, "yaw": body_yaw, "phi": phi0 + phi, "amp": amp,
                           "feet": pos, "feet_yaw": fyaw, "feet_pitch": pitch, "gaze": look,
                           "bend": self._ramp(n, "bend", 0.0, 2.5),
                           "squat": self._ramp(n, "squat", 0.0, 2.5),
                           "twist": self._ramp(n, "twist", 0.0, 2.5)})
        self.phi = phi0 + float(phi[-1])
        self.turn_to(goal_yaw)

    def _grip_world(self, obj: str | None, grip: np.ndarray) -> np.ndarray:
        if obj is None:
            return np.asarray(grip, dtype=np.float64)
        p, y = self.object_pose(obj)
        return p + rot_z(y) @ grip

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
                  "bend": self._ramp(n, "bend", bend, 1.5),
                  "squat": self._ramp(n, "squat", squat, 1.5),
                  "twist": self._ramp(n, "twist", twist, 1.3)}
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
        self.tl.extend(n, {f"{obj}.c": min_jerk(u * 1.3), "amp": 0.0,
                           "bend": self._ramp(n, "bend", 0.03),
                           "squat": self._ramp(n, "squat", 0),
                           "twist": self._ramp(n, "twist", 0.0),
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
        targets = {h: pos + rot_z(yaw) @ g for h, g in hands.items()}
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
                           "bend": self._ramp(n, "bend", bend, 1.1),
                           "squat": self._ramp(n, "squat", squat, 1.1),
                           "twist": self._ramp(n, "twist", twist, 1.2),
                           "gaze": g0 + min_jerk(u * 2.5)[:, None] * (wpos - g0)})
        return self.tl.n - 1

    def release(self, hands: tuple[str, ...], seconds: float) -> None:
        """Let go with ``hands`` and stand up straight."""
        n = self.tl.frames(seconds)
        values = {"amp": 0.0, "bend": self._ramp(n, "bend", 0.0, 1.0),
                  "squat": self._ramp(n, "squat", 0.0), "twist": self._ramp(n, "twist", 0.0)}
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
        tape_pos = ring - rot_z(tyaw) @ TAPE_GRIP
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


@dataclass
class PhaseRecord:
    """One annotated phase (frames; the annotation is written in seconds)."""

    kind: str
    start: int
    event: int
    box_type: int
    position: str
    next: str


class PackagingPlan:
    """Plans one whole session for a partner: the task logic on top of :class:`Planner`."""

    def __init__(self, planner: Planner, knobs: PlanKnobs) -> None:
        self.p = planner
        self.k = knobs
        self.lay = planner.layout
        self.st = planner.style
        self.rng = planner.rng
        self.reach_d = 0.42 * planner.h
        self.speed = float(np.clip(self.st.speed * self.rng.normal(1.0, 0.04), 0.95, 1.55))
        self.dom = self.st.dominant
        self.phases: list[PhaseRecord] = []

    # ----------------------------------------------------------- geometry
    def _blend(self) -> float:
        return float(np.clip(self.k.spot_blend * self.st.spot_blend + self.rng.normal(0, 0.08),
                             0.0, 1.0))

    def table_spot(self, pos: str, blend: float) -> tuple[np.ndarray, float]:
        lay = self.lay
        edge = lay.table_center[0] + lay.table_half_size[0]
        y_mid = float(np.mean([v[1] for v in lay.box_positions.values()]))
        y = y_mid + blend * (lay.box_position(pos)[1] - y_mid)
        return np.array([edge + self.st.table_clearance * self.p.h, y]), float(np.pi)

    def storage_spot(self, k: int, blend: float) -> tuple[np.ndarray, float]:
        sx, sy, _ = self.lay.storage_position(k)
        y_mid = 0.5 * (self.lay.storage_position(1)[1] + self.lay.storage_position(2)[1])
        return np.array([sx - self.reach_d, y_mid + blend * (sy - y_mid)]), 0.0

    def side_spot(self, target: np.ndarray, other: np.ndarray, blend: float
                  ) -> tuple[np.ndarray, float]:
        mid = 0.5 * (target[:2] + other[:2])
        f = _unit(mid - np.asarray(self.lay.human_work_spot))
        spot = mid + blend * (target[:2] - mid) - f * self.reach_d
        return spot, float(np.arctan2(f[1], f[0]))

    # ----------------------------------------------------------- walking with a choice
    def go(self, goal: np.ndarray, goal_yaw: float, speed: float, gaze: np.ndarray,
           common: tuple[np.ndarray, float] | None = None, wrong: np.ndarray | None = None
           ) -> None:
        """Walk to ``goal``; with ``common`` (the middle spot) the path diverges only partway."""
        f_goal = np.array([np.cos(goal_yaw), np.sin(goal_yaw)])
        route: list[np.ndarray] = []
        dips: tuple[tuple[float, float, float], ...] = ()
        start = self.p.xy
        if common is not None:
            c_xy, c_yaw = common
            c_pre = c_xy - APPROACH * np.array([np.cos(c_yaw), np.sin(c_yaw)])
            df = float(np.clip(self.k.divergence_fraction + self.st.divergence
                               + self.rng.normal(0, 0.06), 0.05, 0.9))
            d = c_pre - start
            normal = np.array([-d[1], d[0]]) / max(float(np.linalg.norm(d)), 1e-9)
            via = start + df * d + normal * self.st.bulge * self.rng.normal(1.0, 0.3) * min(
                1.0, float(np.linalg.norm(d)) / 1.5)
            pre_goal = goal - APPROACH * f_goal
            room = float(np.linalg.norm(pre_goal - via))
            if room > 0.1:
                route.append(via)
            if self.rng.random() < self.k.hesitation_prob * self.st.hesitation:
                if wrong is not None and room > 0.5 and self.rng.random() < 1 / 3:
                    route.append(via + 0.3 * (wrong - via))
                else:
                    dips = ((float(np.linalg.norm(via - start)), 0.15,
                             float(self.rng.uniform(0.45, 0.65))),)
        route += [goal - APPROACH * f_goal, goal]
        self.p.walk(route, goal_yaw, speed, dips, gaze)

    def pause(self) -> None:
        self.p.stand(0.1 + self.rng.exponential(self.st.pause))

    def reach_time(self) -> float:
        return float(self.st.reach_time * np.clip(self.rng.normal(1.0, 0.08), 0.8, 1.2))

    # ----------------------------------------------------------- task steps
    def box_phase(self, name: str, k: int, pos: str) -> int:
        """Fetch box type k from the storage, carry it to the table, place it at ``pos``."""
        p, lay = self.p, self.lay
        size = lay.box_types[k - 1].size
        other = 3 - k
        spot, yaw = self.storage_spot(k, self._blend())
        box_pos, _ = p.object_pose(name)
        other_box = np.array(lay.storage_position(other)) + [0, 0, size[2] / 2]
        self.go(spot, yaw, self.speed, 0.5 * (box_pos + other_box),
                self.storage_spot(k, 0.0), self.storage_spot(other, 1.0)[0])
        self.pause()
        grips = {h: np.array([0.0, s * (size[1] / 2 + PALM), 0.02])
                 for h, s in (("l", 1.0), ("r", -1.0))}
        hands = {h: (name, g, 0.5 * (box_pos + g + other_box + g)) for h, g in grips.items()}
        p.reach(hands, self.reach_time(), self.k.reach_commit_fraction)
        p.stand(0.25)
        p.lift(name, np.array([0.17 * p.h + size[0] / 2 + 0.02, 0.0, 0.07 * p.h]), 0.9)
        spot, yaw = self.table_spot(pos, self._blend())
        other_pos = "R" if pos == "L" else "L"
        target = np.array(lay.box_position(pos)) + [0, 0, size[2] / 2]
        decoy = 0.5 * (target + np.array(lay.box_position(other_pos)) + [0, 0, size[2] / 2])
        decoy = decoy + [0.0, 0.0, 0.05]
        self.go(spot, yaw, 0.92 * self.speed, decoy, self.table_spot(pos, 0.0),
                self.table_spot(other_pos, 1.0)[0])
        box_yaw = float(np.pi * np.round(p.yaw / np.pi))
        event = p.place(name, target, box_yaw, 1.1 * self.reach_time(), decoy,
                        self.k.reach_commit_fraction)
        p.stand(0.3)
        p.release(("l", "r"), 0.7)
        self.pause()
        return event

    def _side_objects(self) -> tuple[np.ndarray, np.ndarray]:
        bubble = np.array(self.lay.bubble_position()) + [0, 0, SHEET_DZ]
        tape = np.array(self.lay.tape_position()) + [0, 0, TAPE_CENTRE_DZ]
        return bubble, tape

    def _fetch_side(self, obj: str, grip: np.ndarray, target: np.ndarray, other: np.ndarray,
                    other_grip: np.ndarray) -> None:
        p = self.p
        spot, yaw = self.side_spot(target, other, self._blend())
        self.go(spot, yaw, self.speed, 0.5 * (target + other), self.side_spot(target, other, 0.0),
                self.side_spot(other, target, 1.0)[0])
        self.pause()
        p.reach({self.dom: (obj, grip, 0.5 * (target + grip + other + other_grip))},
                self.reach_time(), self.k.reach_commit_fraction)
        p.stand(0.2)

    def _carry_local(self) -> np.ndarray:
        side = 1.0 if self.dom == "l" else -1.0
        return np.array([0.28, side * 0.2, 0.12]) * self.p.h

    def bubble_phase(self, sheet: str, box: str, box_type: int, pos: str) -> int:
        """Fetch an air-bubble sheet and put it into the box; the event is the sheet placed."""
        bubble, tape = self._side_objects()
        self._fetch_side(sheet, SHEET_GRIP, bubble, tape, TAPE_GRIP)
        p = self.p
        p.lift(sheet, self._carry_local(), 0.7)
        spot, yaw = self.table_spot(pos, 1.0)
        box_pos, _ = p.object_pose(box)
        size = self.lay.box_types[box_type - 1].size
        self.go(spot, yaw, 0.97 * self.speed, box_pos)
        inside = box_pos + [0.0, 0.0, -size[2] / 2 + 0.02]
        event = p.place(sheet, inside, p.yaw, 0.9 * self.reach_time())
        p.release((self.dom,), 0.55)
        self.pause()
        return event

    def wrap_phase(self, tape: str) -> int:
        """Fetch the tape; the event is the tape lifted off its table."""
        bubble, tape_pos = self._side_objects()
        self._fetch_side(tape, TAPE_GRIP, tape_pos, bubble, SHEET_GRIP)
        event = self.p.tl.n - 1
        self.p.lift(tape, self._carry_local(), 0.7)
        return event

    def after_wrap(self, box: str, box_type: int, pos: str, tape: str) -> None:
        """Carry the tape to the box, wrap it, and put the tape back on its table."""
        p = self.p
        spot, yaw = self.table_spot(pos, 1.0)
        box_pos, _ = p.object_pose(box)
        self.go(spot, yaw, 0.97 * self.speed, box_pos)
        size = self.lay.box_types[box_type - 1].size
        p.wrap_box(box, size[2], size[1], tape, self.dom, float(self.rng.uniform(3.0, 4.2)))
        _, tape_pos = self._side_objects()
        bubble, _ = self._side_objects()
        spot, yaw = self.side_spot(tape_pos, bubble, 1.0)
        self.go(spot, yaw, self.speed, tape_pos)
        p.place(tape, tape_pos, p.object_pose(tape)[1], 0.8 * self.reach_time())
        p.release((self.dom,), 0.5)

    def run(self) -> list[PhaseRecord]:
        """The whole session: 1 or 2 boxes, each followed by bubble phases and a wrap."""
        p, lay, rng = self.p, self.lay, self.rng
        n_boxes = 2 if rng.random() < self.k.second_box_prob else 1
        bubble, tape_pos = self._side_objects()
        p.add_object("tape", tape_pos, 0.0)
        p.stand(float(rng.uniform(0.5, 1.0)))
        start = 0
        n_sheets = 0
        prev: tuple[str, int, str] | None = None
        for b in range(n_boxes):
            k = int(rng.integers(1, 3))
            pos = "L" if rng.random() < 0.5 else "R"
            kinds = []
            while len(kinds) < self.k.max_bubbles and rng.random() < self.k.bubble_prob:
                kinds.append("bubble")
            kinds.append("wrap")
            box = f"box{b}"
            size = lay.box_types[k - 1].size
            p.add_object(box, np.array(lay.storage_position(k)) + [0, 0, size[2] / 2], 0.0)
            if prev is not None:
                self.after_wrap(*prev, "tape")
            event = self.box_phase(box, k, pos)
            self.phases.append(PhaseRecord("box", start, event, k, pos, kinds[0]))
            start = event
            for i, kind in enumerate(kinds):
                if kind == "bubble":
                    sheet = f"sheet{n_sheets}"
                    n_sheets += 1
                    p.add_object(sheet, bubble, 0.0)
                    event = self.bubble_phase(sheet, box, k, pos)
                else:
                    event = self.wrap_phase("tape")
                nxt = kinds[i + 1] if i + 1 < len(kinds) else "wrap"
                self.phases.append(PhaseRecord(kind, start, event, k, pos, nxt))
                start = event
            prev = (box, k, pos)
        assert prev is not None
        self.after_wrap(*prev, "tape")
        p.stand(1.0)
        return self.phases

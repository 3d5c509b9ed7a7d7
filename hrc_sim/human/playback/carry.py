"""The carry plan: when the person grasps and puts down each box, sheet and tape, and where.

Derived from the suit's hands (the clip's wrist keypoints) and the annotation (its phases, not
carry intervals): see :mod:`hrc_sim.human.playback` for the rules. :class:`CarryPlanner` works on
the
props-only scene before anything is retargeted, so a session whose hands never reach an object
fails fast.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import mujoco
import numpy as np

from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.human.playback.errors import PlaybackError
from hrc_sim.human.playback.motion import suit_keypoints
from hrc_sim.human.playback.poses import min_jerk, nlerp, nlerp1, quat_mul, quat_z, rot_z, yaw_of


@dataclasses.dataclass(frozen=True)
class PlaybackConfig:
    """Playback settings.

    Attributes:
        control_dt: seconds per control step (``None``: one clip frame).
        grasp_eps: a hand has arrived at an object once within this of its closest approach (m).
        still_speed: a hand slower than this has stopped (the closest approach counts where it
            stops) (m/s).
        reach_max: the closest approach must be under this, or the session is refused (m).
        place_blend_s: carried pose -> resting pose blend before a placement (s).
        lift_tol: the tape has left its table once this high above its resting pose (m).
        return_radius: the tape is being put back once its hand is this near where it took it (m).
    """

    control_dt: float | None = None
    grasp_eps: float = 0.01
    reach_max: float = 0.15
    place_blend_s: float = 0.4
    still_speed: float = 0.05
    lift_tol: float = 0.01
    return_radius: float = 0.10


@dataclasses.dataclass
class Carry:
    """One object held by the person from ``pick_s`` to ``place_s`` (clip seconds).

    Attributes:
        body: scene body name (``box1``, ``bubble_sheet``, ``tape``, ...).
        kind: ``box``, ``sheet`` or ``tape``.
        phase: index of the annotated phase the carry belongs to.
        hands: ``("l", "r")`` for a box, the grasping hand otherwise.
        pick_s, place_s: grasp and release times (``place_s`` None: held to the end).
        pos, quat: (n, 3) and (n, 4) world pose per clip frame from the pick frame to the place
            frame (inclusive), blended into the resting pose at the end.
        box: for a sheet, the box body it is laid into.
        place_error: distance between the hand-carried pose (without the blend) and the resting
            pose at the placement (m): how far the suit's hands are off the object there.
    """

    body: str
    kind: str
    phase: int
    hands: tuple[str, ...]
    pick_s: float
    place_s: float | None
    pos: np.ndarray
    quat: np.ndarray
    box: str | None = None
    place_error: float = 0.0

    def pose_at(self, t: float, fps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World position, quaternion and linear velocity at clip time ``t``."""
        f = (t - self.pick_s) * fps
        n = len(self.pos)
        # scalar clamps (called at every suit frame of a carry: numpy's clip costs more here)
        i = min(max(int(math.floor(f)), 0), n - 2) if n > 1 else 0
        w = min(max(f - i, 0.0), 1.0) if n > 1 else 0.0
        j = min(i + 1, n - 1)
        pi, pj = self.pos[i], self.pos[j]
        pos = (1 - w) * pi + w * pj
        quat = nlerp1(self.quat[i], self.quat[j], w)
        vel = (pj - pi) * fps if 0.0 <= f <= n - 1 else np.zeros(3)
        return pos, quat, vel


@dataclasses.dataclass(frozen=True)
class Handoff:
    """At ``time_s`` the packed box and its sheets go back to their start poses."""

    time_s: float
    bodies: tuple[str, ...]


class Hands:
    """The suit's hand frames per clip frame: wrist positions, box-hold and hip yaws."""

    def __init__(self, kp: np.ndarray, names: Sequence[str]) -> None:
        ix = {n: i for i, n in enumerate(names)}
        self.wrist = {"l": kp[:, ix["l_wrist"]], "r": kp[:, ix["r_wrist"]]}
        self.mid = 0.5 * (self.wrist["l"] + self.wrist["r"])
        self.box_yaw = self._yaw(self.wrist["l"] - self.wrist["r"])
        self.hip_yaw = self._yaw(kp[:, ix["l_hip"]] - kp[:, ix["r_hip"]])

    @staticmethod
    def _yaw(left: np.ndarray) -> np.ndarray:
        # forward is the left direction turned by -90 degrees about z
        return np.unwrap(np.arctan2(-left[:, 0], left[:, 1]))

    def frame(self, hands: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        if len(hands) == 2:
            return self.mid, self.box_yaw
        return self.wrist[hands[0]], self.hip_yaw


def arrival(d: np.ndarray, speed: np.ndarray, eps: float, still: float) -> tuple[int, float]:
    """Frame (index into ``d``) where a hand arrives to grasp or put down, and its distance there.

    The hand's closest approach while it is still (``speed < still``; a reach that first heads
    between two objects can pass closer to the chosen one than where it stops), or the closest
    approach at all when it never stops; then back to where it first came within ``eps``.
    """
    still_d = np.where(speed < still, d, np.inf)
    k = int(np.argmin(still_d)) if np.isfinite(still_d).any() else int(np.argmin(d))
    i = k
    while i > 0 and d[i - 1] <= d[k] + eps:
        i -= 1
    return i, float(d[k])


class CarryPlanner:
    """Derives the carries of a session from the suit's hands and the annotation."""

    def __init__(self, clip, annotation: dict, model: mujoco.MjModel, sheets: Sequence[str],
                 layout: Layout = DEFAULT_LAYOUT, config: PlaybackConfig = PlaybackConfig()
                 ) -> None:
        kp, names = suit_keypoints(clip)
        self.hands = Hands(kp, names)
        self.fps = float(clip.fps)
        self.n = clip.n_frames
        self.src = clip.source
        self.ann = annotation
        self.lay = layout
        self.cfg = config
        self.start = {}  # body -> (pos, quat) of its start pose in the scene
        for body in ("box1", "box2", "tape", *sheets):
            a = model.jnt_qposadr[model.joint(f"{body}_free").id]
            self.start[body] = (model.qpos0[a:a + 3].copy(), model.qpos0[a + 3:a + 7].copy())
        self.box_centre = {k: layout.box_types[k - 1].size[2] / 2 for k in (1, 2)}
        self.sheets = list(sheets)  # top of the stack last
        sheet = model.geom("bubble_sheet_geom")
        self.sheet_half = float(model.geom_size[sheet.id][2])

    def _frame(self, t: float) -> int:
        return int(np.clip(round(t * self.fps), 0, self.n - 1))

    def _carry(self, body: str, kind: str, phase: int, hands: tuple[str, ...], i0: int,
               i1: int | None, rest: tuple[np.ndarray, float | np.ndarray] | None,
               box: str | None = None) -> Carry:
        """A carry from frame i0 to i1 starting at the body's current pose, ending at ``rest``.

        ``rest`` is (position, yaw or quaternion); a float yaw means: snap the carried yaw at
        the blend start to the nearest quarter turn and add nothing (the yaw given is ignored).
        """
        p0, q0 = self.pose[body]
        origin, yaw = self.hands.frame(hands)
        local = rot_z(-yaw[i0], p0 - origin[i0])
        q_rel = quat_mul(quat_z(-yaw[i0]), q0)
        end = self.n - 1 if i1 is None else i1
        idx = np.arange(i0, end + 1)
        pos = origin[idx] + rot_z(yaw[idx], np.broadcast_to(local, (len(idx), 3)))
        quat = quat_mul(quat_z(yaw[idx]), np.broadcast_to(q_rel, (len(idx), 4)))
        err = 0.0
        if i1 is not None and rest is not None:
            nb = max(1, min(int(round(self.cfg.place_blend_s * self.fps)), len(idx) - 1))
            rpos, rrot = rest
            if isinstance(rrot, float):
                carried_yaw = yaw_of(quat[-nb - 1])
                rrot = quat_z(np.round(carried_yaw / (np.pi / 2)) * (np.pi / 2))
            w = min_jerk(np.arange(1, nb + 1) / nb)
            a = slice(len(idx) - nb, len(idx))
            err = float(np.linalg.norm(pos[-1] - rpos))
            pos[a] = (1 - w)[:, None] * pos[a] + w[:, None] * rpos
            quat[a] = nlerp(quat[a], np.broadcast_to(rrot, (nb, 4)), w)
            self.pose[body] = (np.asarray(rpos, dtype=float), np.asarray(quat[-1]))
        return Carry(body, kind, phase, hands, float(i0 / self.fps),
                     None if i1 is None else float(i1 / self.fps), pos, quat, box, err)

    def _closest(self, hands: tuple[str, ...], target: np.ndarray, lo: int, hi: int, what: str,
                 phase: int) -> tuple[int, float]:
        origin, _ = self.hands.frame(hands)
        d = np.linalg.norm(origin[lo:hi + 1] - target, axis=1)
        i, dmin = arrival(d, self._speed(origin)[lo:hi + 1], self.cfg.grasp_eps,
                           self.cfg.still_speed)
        if dmin > self.cfg.reach_max:
            raise PlaybackError(
                f"{self.src}: phase {phase}: the hands never reach {what} (closest "
                f"{100 * dmin:.0f} cm at t={(lo + int(np.argmin(d))) / self.fps:.2f} s)")
        return lo + i, dmin

    def plan(self) -> tuple[list[Carry], list[Handoff]]:
        """All carries (in time order) and the hand-offs of packed boxes."""
        self.pose = {b: (p.copy(), q.copy()) for b, (p, q) in self.start.items()}
        carries: list[Carry] = []
        handoffs: list[Handoff] = []
        sheets = list(self.sheets)
        box: str | None = None
        in_box: list[str] = []
        lay = self.lay
        for i, ph in enumerate(self.ann["phases"]):
            lo, ev = self._frame(ph["start_s"]), self._frame(ph["event_s"])
            truth = ph["truth"]
            if ph["kind"] == "box":
                k = int(truth["box_type"])
                box = f"box{k}"
                centre = self.pose[box][0] + [0.0, 0.0, self.box_centre[k]]
                if float(np.linalg.norm(self.pose[box][0] - self.start[box][0])) > 1e-6:
                    raise PlaybackError(f"{self.src}: phase {i}: {box} is not in its storage")
                i0, _ = self._closest(("l", "r"), centre, lo, ev, f"{box} in its storage", i)
                rest = np.array(lay.box_position(truth["position"]))
                carries.append(self._carry(box, "box", i, ("l", "r"), i0, ev, (rest, 0.0)))
                in_box = []
            elif ph["kind"] == "bubble":
                if box is None or not sheets:
                    raise PlaybackError(f"{self.src}: phase {i}: no box or no sheet left")
                sheet = sheets.pop()
                target = self.pose[sheet][0]
                hand = min(("l", "r"), key=lambda h: float(np.min(np.linalg.norm(
                    self.hands.wrist[h][lo:ev + 1] - target, axis=1))))
                i0, _ = self._closest((hand,), target, lo, ev, "the sheet stack", i)
                k = int(box[-1])
                bpos, bquat = self.pose[box]
                floor = lay.box_types[k - 1].wall + self.sheet_half
                rest = (bpos + [0.0, 0.0, floor], bquat)
                carries.append(self._carry(sheet, "sheet", i, (hand,), i0, ev, rest, box))
                in_box.append(sheet)
            else:  # wrap: the tape, grasped before its event, put back after the wrapping
                target = self.pose["tape"][0]
                hand = min(("l", "r"), key=lambda h: float(np.min(np.linalg.norm(
                    self.hands.wrist[h][lo:ev + 1] - target, axis=1))))
                i0, _ = self._closest((hand,), target, lo, ev, "the tape", i)
                took = self.hands.wrist[hand][i0]
                i1 = self._tape_return(hand, took, ev)
                rest = self.start["tape"]
                carries.append(self._carry("tape", "tape", i, (hand,), i0, i1, rest))
                if i1 is not None and box is not None:
                    handoffs.append(Handoff(float(i1 / self.fps), (box, *in_box)))
                    for b in (box, *in_box):
                        self.pose[b] = tuple(x.copy() for x in self.start[b])
                    box, in_box = None, []
        return carries, handoffs

    def _tape_return(self, hand: str, took: np.ndarray, ev: int) -> int | None:
        """Frame where the tape's hand arrives back where it took the tape (None: never)."""
        lo = min(ev + int(round(1.0 * self.fps)), self.n - 1)
        d = np.linalg.norm(self.hands.wrist[hand][lo:] - took, axis=1)
        near = np.nonzero(d < self.cfg.return_radius)[0]
        if len(near) == 0:
            return None
        a = near[0]
        b = a + (np.nonzero(d[a:] >= self.cfg.return_radius)[0][:1].tolist() or [len(d) - a])[0]
        speed = self._speed(self.hands.wrist[hand])[lo + a:lo + b]
        i, _ = arrival(d[a:b], speed, self.cfg.grasp_eps, self.cfg.still_speed)
        return lo + a + i

    def _speed(self, track: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.gradient(track, axis=0), axis=1) * self.fps

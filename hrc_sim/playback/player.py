"""Play a session's human motion in the packaging scene: the humanoid, what it carries, the scanner.

One job: turn a session (``session_XXXX.bvh`` + ``.json``) into MuJoCo physics of the packaging
cell in which the person moves, carries the boxes, sheets and tape, and the barcode scanner reads
the boxes, so that a behaviour tree or a physics referee can consume the events with their times.

The humanoid is kinematic. The retargeted ``qpos`` (:func:`hrc_sim.retarget.retarget_clip`,
cached per BVH content) is written before every physics substep, interpolated at the physics
time (joints linearly, the root quaternion by normalised lerp), and its ``qvel`` is zeroed. Its
geoms neither collide nor are collided with (``contype = conaffinity = 0``) and its joint limits
are off (the qpos already respects them), so it is never pushed, never falls, and never pushes
the robot or a prop: it is the person's body for the eye and for keypoint checks, not a force.
The humanoid is attached at the scene's ``human_attach`` frame; its free joint's ``qpos`` is a
world pose, and the retargeted root poses are in the clip's world frame (the layout's), so the
frame's offset only matters at ``qpos0``.

Carrying is kinematic too, following the **suit's** hands (the clip's wrist joints, which the
humanoid's wrists track within the retargeting error): while held, an object's free joint is set
every substep to a pose fixed relative to a hand frame (the pose it had relative to that frame
at the grasp) with the velocity of that motion, and its geoms do not collide. The hand frame of
a box is the midpoint of the two wrists with the yaw across them; that of a sheet or the tape is
the grasping wrist with the yaw of the hips. Why kinematic and not a mocap body with a weld:
the person's hands are data, not a controller, so a weld would only add constraint-solver lag
and softness (a lagging box arrives late: the scanner read would miss the annotated time), and
the weld's reaction would need a body to act on. Over the last ``place_blend_s`` before a
placement the carried pose is blended (minimum jerk) into the resting pose: a box to its
position (L or R) on the table top, flat, its yaw snapped to a quarter turn; a sheet onto the
box's floor; the tape back onto its table. The blend absorbs what the suit's hands are off the
object (see ``place_error`` in :class:`Carry`) so that the
object arrives at rest, at zero speed, and is then handed to the physics: a box and the tape rest
on their tables under gravity and contacts; a sheet is laid into the box and from then on
follows the box (kinematically, without collisions: our sheet is a rigid plate wider than the
box, a real one crumples).

When the person grasps and lets go (the annotation gives phases, not carry intervals):

* a box of a ``box`` phase (type ``truth.box_type``) is grasped when the wrists' midpoint
  arrives at the box in its storage (within ``grasp_eps`` of its closest approach in the phase
  where the hands stop);
  it is put down at the phase's ``event_s`` (the annotated moment it rests at its position);
* a sheet of a ``bubble`` phase: grasped by the wrist that comes closest to the top sheet of the
  stack, on arrival; laid into the box at ``event_s``;
* the tape of a ``wrap`` phase: grasped on the hand's arrival at the roll (the annotated event is
  the moment it leaves the table: :class:`TapePicked` is reported when the carried tape is
  ``lift_tol`` above its table); put back when that hand next arrives where it took the roll.

Without a robot to hand a packed box away, the box and its sheets go back to the storage and the
sheet stack when the person puts the tape back after wrapping (the storage holds a fresh box of
each type, the stack fresh sheets); a session with more bubble phases than the scene has sheets
gets extra sheets stacked on top of the scene's one.

Events (:class:`PlaybackEvent`): ``barcode_read`` by the :class:`Scanner` from the physics state
(a released box resting flat on the table top within tolerance of ``pos_L``/``pos_R`` and
steady), ``sheet_placed`` when a sheet is laid into a box, ``tape_picked`` when the tape leaves
its table. Times are physics times in clip seconds. Rendering is never done in :meth:`step`;
:meth:`ScenePlayer.render` draws the current state on request.

``python -m hrc_sim.playback SESSION.bvh [--start S] [--seconds S]`` plays a session and prints
the events beside the annotated times.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import os
import time
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from hrc_sim.cli import USER_ERRORS, report
from hrc_sim.humanoid import BodyShape, humanoid_spec, keypoint_sites
from hrc_sim.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.mocap.dataset import cache_root
from hrc_sim.retarget import (
    IKConfig,
    RetargetError,
    RetargetResult,
    detect_mapping,
    keypoints_from_joints,
    load_result,
    retarget,
)
from hrc_sim.scene import SceneOptions, build_spec, home_qpos
from hrc_sim.stability import check_stable

HUMAN_PREFIX = "human/"
CACHE_VERSION = 1
"""Bump when the retargeter's output changes, so cached playback motion is recomputed."""


class PlaybackError(ValueError):
    """A session that cannot be played (bad slice, a missing object, hands that never reach)."""


# --- Retargeted motion, cached by the BVH's content -----------------------------------------


def cached_retarget(bvh_path: str | os.PathLike, clip, start: int = 0, stop: int | None = None,
                    config: IKConfig | None = None, cache_dir: str | os.PathLike | None = None
                    ) -> RetargetResult:
    """The retargeted humanoid motion of frames [start, stop) of a BVH, computed once.

    The cache file ``<cache>/retarget/<key>.npz`` is keyed by the BVH file's content hash, the
    frame range, the solver settings and :data:`CACHE_VERSION`; it is written atomically
    (:meth:`RetargetResult.save`), so a crash never leaves a half file.
    """
    stop = clip.n_frames if stop is None else stop
    digest = hashlib.sha256(Path(bvh_path).read_bytes()).hexdigest()
    cfg = config or IKConfig()
    key = hashlib.sha256(f"{digest}|{start}|{stop}|{cfg!r}|{CACHE_VERSION}".encode()).hexdigest()
    folder = (Path(cache_dir) if cache_dir is not None else cache_root()) / "retarget"
    path = folder / f"{key[:24]}.npz"
    if path.is_file():
        try:
            return load_result(path)
        except RetargetError:
            path.unlink(missing_ok=True)  # a foreign or damaged file: recompute
    names = list(clip.skeleton.names)
    kp, kp_names = keypoints_from_joints(np.asarray(clip.positions()), names,
                                         detect_mapping(names))
    result = retarget(kp[start:stop], kp_names, clip.fps, config=cfg)
    folder.mkdir(parents=True, exist_ok=True)
    result.save(path)
    return result


# --- Small pose helpers (quaternions w, x, y, z) ----------------------------------------------


def _quat_z(yaw: np.ndarray) -> np.ndarray:
    yaw = np.asarray(yaw, dtype=float)
    return np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], -1)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw],
                    -1)


def _rot_z(yaw: np.ndarray, v: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], -1)


def _nlerp(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    b = np.where((np.sum(a * b, -1) < 0)[..., None], -b, b)
    q = (1 - w)[..., None] * a + w[..., None] * b
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _yaw_of(q: np.ndarray) -> float:
    """Heading of a quaternion: the yaw of its x axis projected on the floor."""
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return float(np.arctan2(m[3], m[0]))


def _min_jerk(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u ** 2)


# --- The carry plan ---------------------------------------------------------------------------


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
        i = int(np.clip(np.floor(f), 0, n - 2)) if n > 1 else 0
        w = float(np.clip(f - i, 0.0, 1.0)) if n > 1 else 0.0
        j = min(i + 1, n - 1)
        pos = (1 - w) * self.pos[i] + w * self.pos[j]
        quat = _nlerp(self.quat[i], self.quat[j], np.array(w))
        vel = (self.pos[j] - self.pos[i]) * fps if 0.0 <= f <= n - 1 else np.zeros(3)
        return pos, quat, vel


@dataclasses.dataclass(frozen=True)
class Handoff:
    """At ``time_s`` the packed box and its sheets go back to their start poses."""

    time_s: float
    bodies: tuple[str, ...]


def suit_keypoints(clip) -> tuple[np.ndarray, tuple[str, ...]]:
    """Canonical keypoints (T, K, 3) of a clip and their names (the retargeter's mapping)."""
    names = list(clip.skeleton.names)
    kp, kp_names = keypoints_from_joints(np.asarray(clip.positions()), names,
                                         detect_mapping(names))
    return kp, tuple(kp_names)


class _Hands:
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


def _arrival(d: np.ndarray, speed: np.ndarray, eps: float, still: float) -> tuple[int, float]:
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
        self.hands = _Hands(kp, names)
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
        local = _rot_z(-yaw[i0], p0 - origin[i0])
        q_rel = _quat_mul(_quat_z(-yaw[i0]), q0)
        end = self.n - 1 if i1 is None else i1
        idx = np.arange(i0, end + 1)
        pos = origin[idx] + _rot_z(yaw[idx], np.broadcast_to(local, (len(idx), 3)))
        quat = _quat_mul(_quat_z(yaw[idx]), np.broadcast_to(q_rel, (len(idx), 4)))
        err = 0.0
        if i1 is not None and rest is not None:
            nb = max(1, min(int(round(self.cfg.place_blend_s * self.fps)), len(idx) - 1))
            rpos, rrot = rest
            if isinstance(rrot, float):
                carried_yaw = _yaw_of(quat[-nb - 1])
                rrot = _quat_z(np.round(carried_yaw / (np.pi / 2)) * (np.pi / 2))
            w = _min_jerk(np.arange(1, nb + 1) / nb)
            a = slice(len(idx) - nb, len(idx))
            err = float(np.linalg.norm(pos[-1] - rpos))
            pos[a] = (1 - w)[:, None] * pos[a] + w[:, None] * rpos
            quat[a] = _nlerp(quat[a], np.broadcast_to(rrot, (nb, 4)), w)
            self.pose[body] = (np.asarray(rpos, dtype=float), np.asarray(quat[-1]))
        return Carry(body, kind, phase, hands, float(i0 / self.fps),
                     None if i1 is None else float(i1 / self.fps), pos, quat, box, err)

    def _closest(self, hands: tuple[str, ...], target: np.ndarray, lo: int, hi: int, what: str,
                 phase: int) -> tuple[int, float]:
        origin, _ = self.hands.frame(hands)
        d = np.linalg.norm(origin[lo:hi + 1] - target, axis=1)
        i, dmin = _arrival(d, self._speed(origin)[lo:hi + 1], self.cfg.grasp_eps,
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
        i, _ = _arrival(d[a:b], speed, self.cfg.grasp_eps, self.cfg.still_speed)
        return lo + a + i

    def _speed(self, track: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.gradient(track, axis=0), axis=1) * self.fps


# --- The scanner ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class PlaybackEvent:
    """Something the cell's sensors report.

    Attributes:
        kind: ``barcode_read``, ``sheet_placed`` or ``tape_picked``.
        time_s: physics time (clip seconds).
        body: the object's body name.
        box_type: the box's type (barcode reads and sheets), else None.
        position: ``L``/``R`` where the box rests (barcode reads), else None.
    """

    kind: str
    time_s: float
    body: str
    box_type: int | None = None
    position: str | None = None


@dataclasses.dataclass(frozen=True)
class ScannerConfig:
    """When the scanner reads a box: it rests flat, steady, at a box position.

    Attributes:
        xy_tol: horizontal distance of the box's floor centre from ``pos_L``/``pos_R`` (m).
        z_tol: height of the box's floor above the table top (m).
        max_speed: linear speed (m/s).
        max_ang_speed: angular speed (rad/s).
        max_tilt_deg: tilt of the box's z axis from vertical (degrees).
    """

    xy_tol: float = 0.02
    z_tol: float = 0.005
    max_speed: float = 0.05
    max_ang_speed: float = 0.5
    max_tilt_deg: float = 5.0


class Scanner:
    """The barcode scanner: reads a free (not held) box resting at L or R, once per rest."""

    def __init__(self, model: mujoco.MjModel, layout: Layout = DEFAULT_LAYOUT,
                 config: ScannerConfig = ScannerConfig()) -> None:
        self.cfg = config
        self.top = layout.table_top
        self.sites = {p: model.site(f"pos_{p}").id for p in ("L", "R")}
        self.boxes = {}  # box -> (type, qpos address, dof address) of its free joint
        for k in (1, 2):
            j = model.joint(f"box{k}_free").id
            self.boxes[f"box{k}"] = (k, int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]))
        self.read: set[str] = set()

    def at(self, data: mujoco.MjData, box: str) -> str | None:
        """The position (L/R) where ``box`` now rests within tolerance, else None."""
        _, adr, dof = self.boxes[box]
        # a free joint's qpos is the body's world pose (current after mj_step, unlike xpos)
        pos = data.qpos[adr:adr + 3]
        q = data.qpos[adr + 3:adr + 7]
        cos_tilt = 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2) / max(float(q @ q), 1e-12)
        if abs(pos[2] - self.top) > self.cfg.z_tol or \
                cos_tilt < np.cos(np.radians(self.cfg.max_tilt_deg)):
            return None
        if np.linalg.norm(data.qvel[dof:dof + 3]) > self.cfg.max_speed or \
                np.linalg.norm(data.qvel[dof + 3:dof + 6]) > self.cfg.max_ang_speed:
            return None
        for p, sid in self.sites.items():
            if np.linalg.norm(pos[:2] - data.site_xpos[sid][:2]) <= self.cfg.xy_tol:
                return p
        return None

    def update(self, data: mujoco.MjData, t: float, free: set[str]) -> list[PlaybackEvent]:
        """Read every free box that rests at a position and has not been read since it came."""
        events = []
        for box, (k, _, _) in self.boxes.items():
            where = self.at(data, box) if box in free else None
            if where is None:
                self.read.discard(box)
            elif box not in self.read:
                self.read.add(box)
                events.append(PlaybackEvent("barcode_read", t, box, k, where))
        return events


# --- The player -------------------------------------------------------------------------------


def _count_bubbles(annotation: dict) -> int:
    return sum(ph["kind"] == "bubble" for ph in annotation["phases"])


def _add_sheets(spec: mujoco.MjSpec, n: int) -> list[str]:
    """Stack ``n - 1`` copies of the scene's bubble sheet on top of it; names, top last."""
    base = spec.body("bubble_sheet")
    geom = spec.geom("bubble_sheet_geom")
    names = ["bubble_sheet"]
    for i in range(1, n):
        name = f"bubble_sheet_{i}"
        pos = np.asarray(base.pos, dtype=float) + [0.0, 0.0, 2 * geom.size[2] * i]
        b = spec.worldbody.add_body(name=name, pos=pos.tolist())
        b.add_freejoint(name=f"{name}_free")
        b.add_geom(name=f"{name}_geom", type=geom.type, size=list(geom.size),
                   rgba=list(geom.rgba), mass=geom.mass, contype=geom.contype,
                   conaffinity=geom.conaffinity, friction=list(geom.friction))
        names.append(name)
    return names


class HumanPlayback:
    """The humanoid's retargeted motion written into a scene model, kinematically.

    Args:
        model: the scene with the humanoid attached under :data:`HUMAN_PREFIX`.
        result: the retargeted motion (its frame 0 is clip frame ``first_frame``).
        first_frame: clip frame of ``result.qpos[0]``.
    """

    def __init__(self, model: mujoco.MjModel, result: RetargetResult, first_frame: int) -> None:
        self.result = result
        self.fps = result.fps
        self.t0 = first_frame / result.fps
        root = model.joint(HUMAN_PREFIX + "root").id
        jids = [j for j in range(model.njnt) if model.joint(j).name.startswith(HUMAN_PREFIX)]
        self.qadr = np.concatenate([np.arange(model.jnt_qposadr[j], model.jnt_qposadr[j] + (
            7 if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 1)) for j in jids])
        self.dadr = np.concatenate([np.arange(model.jnt_dofadr[j], model.jnt_dofadr[j] + (
            6 if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 1)) for j in jids])
        if len(self.qadr) != result.qpos.shape[1]:
            raise PlaybackError(f"humanoid qpos size {result.qpos.shape[1]} does not match the "
                                f"scene's {len(self.qadr)}")
        self.quat = slice(3, 7)  # the root's quaternion within the humanoid's qpos
        assert model.jnt_qposadr[root] == self.qadr[0]
        self.sites = {k: model.site(HUMAN_PREFIX + s).id for k, s in keypoint_sites().items()}

    @property
    def end_s(self) -> float:
        """Clip time of the last retargeted frame."""
        return self.t0 + (len(self.result.qpos) - 1) / self.fps

    def qpos_at(self, t: float) -> np.ndarray:
        """Humanoid qpos at clip time ``t`` (clamped to the retargeted range)."""
        q = self.result.qpos
        f = float(np.clip((t - self.t0) * self.fps, 0.0, len(q) - 1))
        i = min(int(f), len(q) - 2) if len(q) > 1 else 0
        w = f - i
        out = (1 - w) * q[i] + w * q[min(i + 1, len(q) - 1)]
        out[self.quat] = _nlerp(q[i, self.quat], q[min(i + 1, len(q) - 1), self.quat],
                                np.array(w))
        return out

    def apply(self, data: mujoco.MjData, t: float) -> None:
        """Write the pose at ``t`` and zero the humanoid's velocities."""
        data.qpos[self.qadr] = self.qpos_at(t)
        data.qvel[self.dadr] = 0.0


class ScenePlayer:
    """A session played in the packaging scene (see the module docstring).

    Args:
        bvh_path: ``session_XXXX.bvh`` with its ``.json`` annotation beside it.
        start_s, stop_s: the clip range to play (objects start where the plan has them at
            ``start_s``); only that range is retargeted.
        with_robot: include YuMi (held at its ``home`` pose by its position actuators).
        layout: the cell.
        config, scanner: settings.
        cache_dir: retarget cache folder (default :func:`cache_root`).

    Attributes:
        model, data: the MuJoCo scene and its state.
        clip, annotation: the session.
        carries, handoffs: the carry plan.
        events: every event so far, in time order.
    """

    def __init__(self, bvh_path: str | os.PathLike, start_s: float = 0.0,
                 stop_s: float | None = None, with_robot: bool = True,
                 layout: Layout = DEFAULT_LAYOUT, config: PlaybackConfig = PlaybackConfig(),
                 scanner: ScannerConfig = ScannerConfig(),
                 cache_dir: str | os.PathLike | None = None) -> None:
        from hrc_sim.mocap import load_session

        self.clip, self.annotation = load_session(bvh_path)
        fps = self.fps = float(self.clip.fps)
        n = self.clip.n_frames
        stop_s = self.clip.duration_s if stop_s is None else stop_s
        if not (np.isfinite(start_s) and np.isfinite(stop_s)):
            raise PlaybackError(f"{bvh_path}: bad range start_s={start_s} stop_s={stop_s} "
                                "(not finite)")
        f0, f1 = int(round(start_s * fps)), min(int(round(stop_s * fps)) + 1, n)
        if not 0 <= f0 < f1 - 1:
            raise PlaybackError(f"{bvh_path}: bad range start_s={start_s} stop_s={stop_s} for a "
                                f"{self.clip.duration_s:.2f} s clip")
        n_sheets = max(1, _count_bubbles(self.annotation))
        self.sheets: list[str] = []
        # plan the carries first, on the props alone (fails fast, before the retargeting)
        props = build_spec(SceneOptions(layout, False, lambda spec, _: self.sheets.extend(
            _add_sheets(spec, n_sheets)))).compile()
        planner = CarryPlanner(self.clip, self.annotation, props, self.sheets, layout, config)
        self.carries, self.handoffs = planner.plan()
        result = cached_retarget(bvh_path, self.clip, f0, f1, cache_dir=cache_dir)
        self._specs: list[mujoco.MjSpec] = []  # attached specs must outlive the compile

        def attach(spec: mujoco.MjSpec, frame: mujoco.MjsFrame) -> None:
            _add_sheets(spec, n_sheets)
            self._attach_humanoid(frame, result.shape)

        self.model = build_spec(SceneOptions(layout, with_robot, attach)).compile()
        self.data = mujoco.MjData(self.model)
        self.human = HumanPlayback(self.model, result, f0)
        self.layout = layout
        self.config = config
        self.control_dt = config.control_dt or 1.0 / fps
        self.substeps = max(1, int(round(self.control_dt / self.model.opt.timestep)))
        self.scanner = Scanner(self.model, layout, scanner)
        self.events: list[PlaybackEvent] = []
        self.stop_s = f1 / fps - 1.0 / fps
        self._objects = sorted({c.body for c in self.carries} | {"box1", "box2", "tape"})
        self._jnt = {b: self.model.joint(f"{b}_free").id for b in self._objects + self.sheets}
        self._geoms = {b: np.nonzero(self.model.geom_bodyid == self.model.body(b).id)[0]
                       for b in self._jnt}
        self._contype = self.model.geom_contype.copy()
        self._conaff = self.model.geom_conaffinity.copy()
        self._box_of = {c.body: c.box for c in self.carries if c.kind == "sheet"}
        self.mode: dict[str, tuple] = {b: ("rest",) for b in self._jnt}
        self.tape_lifted = False
        self._done: set[Handoff] = set()
        self._tape_rest_z = float(planner.start["tape"][0][2])
        self._reset(start_s)

    def _attach_humanoid(self, frame: mujoco.MjsFrame, shape: BodyShape) -> None:
        h = humanoid_spec(shape)
        for g in h.geoms:
            g.contype = 0
            g.conaffinity = 0
        for j in h.joints:
            j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        frame.attach_body(h.body("root"), HUMAN_PREFIX, "")
        self._specs.append(h)

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Current clip time (s)."""
        return float(self.data.time)

    def _free_adr(self, body: str) -> tuple[int, int]:
        j = self._jnt[body]
        return int(self.model.jnt_qposadr[j]), int(self.model.jnt_dofadr[j])

    def _set_pose(self, body: str, pos: np.ndarray, quat: np.ndarray,
                  vel: np.ndarray | None = None) -> None:
        q, d = self._free_adr(body)
        self.data.qpos[q:q + 3] = pos
        self.data.qpos[q + 3:q + 7] = quat
        self.data.qvel[d:d + 6] = 0.0
        if vel is not None:
            self.data.qvel[d:d + 3] = vel

    def _collide(self, body: str, on: bool) -> None:
        g = self._geoms[body]
        self.model.geom_contype[g] = self._contype[g] if on else 0
        self.model.geom_conaffinity[g] = self._conaff[g] if on else 0

    def _reset(self, t0: float) -> None:
        m, d = self.model, self.data
        d.qpos[:] = home_qpos(m)
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key >= 0 and m.nu:
            d.ctrl[:] = m.key_ctrl[key]
        d.time = t0
        # objects that were put down or handed off before t0 are where the plan left them
        for c in self.carries:
            if c.place_s is not None and c.place_s < t0:
                self._set_pose(c.body, c.pos[-1], c.quat[-1])
        for h in self.handoffs:
            if h.time_s < t0:
                self._done.add(h)
                for b in h.bodies:
                    q, _ = self._free_adr(b)
                    self._set_pose(b, m.qpos0[q:q + 3], m.qpos0[q + 3:q + 7])
        for c in self.carries:
            if c.kind == "sheet" and c.place_s is not None and c.place_s < t0 and \
                    not any(c.body in h.bodies and h.time_s < t0 for h in self.handoffs):
                self._enter_box(c.body)
        self._kinematics(t0)  # its events are dropped: they happened before the slice
        # a tape already off its table at t0 was picked before the slice
        tape_z = d.qpos[self._free_adr("tape")[0] + 2]
        self.tape_lifted = self.mode["tape"][0] == "held" and \
            tape_z > self._tape_rest_z + self.config.lift_tol
        mujoco.mj_forward(m, d)
        # a box that was put down before t0 was read then: the slice does not read it again
        self.scanner.read = {b for b in ("box1", "box2")
                             if self.mode[b] == ("rest",) and self.scanner.at(d, b) is not None}

    def _enter_box(self, sheet: str) -> None:
        box = self._box_of[sheet]
        mujoco.mj_kinematics(self.model, self.data)
        bid, sid = self.model.body(box).id, self.model.body(sheet).id
        inv_p, inv_q = np.empty(3), np.empty(4)
        mujoco.mju_negPose(inv_p, inv_q, self.data.xpos[bid], self.data.xquat[bid])
        rel_p, rel_q = np.empty(3), np.empty(4)
        mujoco.mju_mulPose(rel_p, rel_q, inv_p, inv_q, self.data.xpos[sid], self.data.xquat[sid])
        self.mode[sheet] = ("in_box", box, rel_p, rel_q)
        self._collide(sheet, False)

    def _kinematics(self, t: float) -> list[PlaybackEvent]:
        """Write every kinematic pose at time ``t``; apply the plan's transitions due by ``t``."""
        events: list[PlaybackEvent] = []
        eps = 1e-9
        self.human.apply(self.data, t)
        for h in self.handoffs:
            if h.time_s <= t + eps and h not in self._done:
                self._done.add(h)
                for b in h.bodies:
                    q, _ = self._free_adr(b)
                    self._set_pose(b, self.model.qpos0[q:q + 3], self.model.qpos0[q + 3:q + 7])
                    self.mode[b] = ("rest",)
                    self._collide(b, True)
        for c in self.carries:
            held = c.pick_s <= t + eps and (c.place_s is None or t < c.place_s - eps)
            if held:
                pos, quat, vel = c.pose_at(t, self.fps)
                if self.mode[c.body][0] != "held":
                    self.mode[c.body] = ("held", c)
                    self._collide(c.body, False)
                self._set_pose(c.body, pos, quat, vel)
                if c.kind == "tape" and not self.tape_lifted and \
                        pos[2] > self._tape_rest_z + self.config.lift_tol:
                    self.tape_lifted = True
                    events.append(PlaybackEvent("tape_picked", t, c.body))
            elif self.mode[c.body][0] == "held" and self.mode[c.body][1] is c:  # put down now
                self._set_pose(c.body, c.pos[-1], c.quat[-1])
                if c.kind == "sheet":
                    self._enter_box(c.body)
                    box = self._box_of[c.body]
                    events.append(PlaybackEvent("sheet_placed", t, c.body, int(box[-1])))
                else:
                    self.mode[c.body] = ("rest",)
                    self._collide(c.body, True)
                    if c.kind == "tape":
                        self.tape_lifted = False
        for b, mode in self.mode.items():
            if mode[0] == "in_box":
                _, box, rel_p, rel_q = mode
                bid = self.model.body(box).id
                p, q = np.empty(3), np.empty(4)
                mujoco.mju_mulPose(p, q, self.data.xpos[bid], self.data.xquat[bid], rel_p, rel_q)
                self._set_pose(b, p, q)
        return events

    # ------------------------------------------------------------------ stepping
    def step(self) -> list[PlaybackEvent]:
        """Advance one control step; returns the events it produced (also kept in ``events``)."""
        m, d = self.model, self.data
        events: list[PlaybackEvent] = []
        for _ in range(self.substeps):
            events += self._kinematics(float(d.time))
            mujoco.mj_step(m, d)
            free = {b for b in ("box1", "box2") if self.mode[b] == ("rest",)}
            events += self.scanner.update(d, float(d.time), free)
        check_stable(d, f"playback of {self.clip.source}")
        events += self._kinematics(float(d.time))
        mujoco.mj_kinematics(m, d)
        self.events += events
        return events

    def run(self, until_s: float | None = None) -> list[PlaybackEvent]:
        """Step until clip time ``until_s`` (default: the end of the played range)."""
        until = self.stop_s if until_s is None else min(until_s, self.stop_s)
        events: list[PlaybackEvent] = []
        while self.time < until - 1e-9:
            events += self.step()
        return events

    # ------------------------------------------------------------------ inspection
    def humanoid_keypoints(self) -> dict[str, np.ndarray]:
        """World positions of the humanoid's keypoint sites now."""
        return {k: self.data.site_xpos[s].copy() for k, s in self.human.sites.items()}

    def body_pose(self, body: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and quaternion of a body now."""
        b = self.model.body(body).id
        return self.data.xpos[b].copy(), self.data.xquat[b].copy()

    def render(self, camera: str = "overview", width: int = 640, height: int = 480
               ) -> np.ndarray:
        """An RGB image of the current state (never called by :meth:`step`)."""
        from hrc_sim.scene import render

        return render(self.model, self.data, camera, width, height)


def annotated_events(annotation: dict) -> list[tuple[str, float, dict]]:
    """The annotation's events as (our event kind, event_s, truth)."""
    kinds = {"box": "barcode_read", "bubble": "sheet_placed", "wrap": "tape_picked"}
    return [(kinds[ph["kind"]], float(ph["event_s"]), ph["truth"]) for ph in annotation["phases"]]


def main(argv: list[str] | None = None) -> int:
    """Play a session in the packaging scene and print its events beside the annotated ones."""
    parser = argparse.ArgumentParser(prog="python -m hrc_sim.playback", description=main.__doc__)
    parser.add_argument("session", type=Path, help="session_XXXX.bvh (its .json beside it)")
    parser.add_argument("--start", type=float, default=0.0, help="clip time to start at (s)")
    parser.add_argument("--seconds", type=float, default=None, help="how long to play (s)")
    parser.add_argument("--no-robot", action="store_true", help="leave YuMi out of the scene")
    args = parser.parse_args(argv)
    try:
        t_build = time.perf_counter()
        stop = None if args.seconds is None else args.start + args.seconds
        player = ScenePlayer(args.session, args.start, stop, with_robot=not args.no_robot)
        t_play = time.perf_counter()
        player.run()
        wall = time.perf_counter() - t_play
    except USER_ERRORS as e:  # PlaybackError, MocapError, RetargetError (ValueErrors), OSError
        report(e)
        return 2
    sim = player.time - args.start
    print(f"played {sim:.2f} s in {wall:.2f} s (real-time factor {sim / max(wall, 1e-9):.1f}; "
          f"setup {t_play - t_build:.1f} s)")
    ann = [e for e in annotated_events(player.annotation)
           if args.start <= e[1] <= player.time + 1e-9]
    for e in player.events:
        match = min(ann, key=lambda a: abs(a[1] - e.time_s) if a[0] == e.kind else np.inf,
                    default=None)
        note = ""
        if match is not None and match[0] == e.kind:
            note = f"  annotated {match[1]:.3f} s (diff {1000 * (e.time_s - match[1]):+.0f} ms)"
        extra = f" type {e.box_type} at {e.position}" if e.kind == "barcode_read" else ""
        print(f"{e.time_s:8.3f} s  {e.kind:<13} {e.body}{extra}{note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The session played in the packaging scene: :class:`ScenePlayer` (see
:mod:`hrc_sim.human.playback`)."""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.cell.scene import SceneOptions, build_spec, home_qpos
from hrc_sim.human.mocap.clip import Clip
from hrc_sim.human.playback.carry import Carry, CarryPlanner, Handoff, PlaybackConfig
from hrc_sim.human.playback.errors import PlaybackError
from hrc_sim.human.playback.motion import cached_retarget
from hrc_sim.human.playback.person import HumanPlayback, add_person
from hrc_sim.human.playback.scanner import PlaybackEvent, Scanner, ScannerConfig
from hrc_sim.util.stability import check_stable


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


def props_planner(clip: Clip, annotation: dict, layout: Layout = DEFAULT_LAYOUT,
                  config: PlaybackConfig = PlaybackConfig()) -> CarryPlanner:
    """The session's carry planner on the props-only scene (no robot, no person; as many
    sheets as it has bubble phases): cheap, so a session whose hands never reach what a phase
    needs fails before anything is retargeted."""
    sheets: list[str] = []
    n_sheets = max(1, _count_bubbles(annotation))
    props = build_spec(SceneOptions(layout, False, lambda spec, _: sheets.extend(
        _add_sheets(spec, n_sheets)))).compile()
    return CarryPlanner(clip, annotation, props, sheets, layout, config)


def check_reach(bvh_path: str | os.PathLike, annotation: dict,
                layout: Layout = DEFAULT_LAYOUT) -> None:
    """Refuse an annotation of ``bvh_path`` whose phases the hands cannot play: a box not
    reached in its storage, a sheet or the tape never reached (the carry plan playback makes;
    ``python -m hrc_sim.mocap annotate`` checks every annotation with it before writing it).

    Raises:
        PlaybackError: one line naming the file and the phase.
    """
    from hrc_sim.human.mocap import read_bvh
    from hrc_sim.human.mocap.suit import Placement, place_clip

    clip = read_bvh(bvh_path)
    if "placement" in annotation:
        clip = place_clip(clip, Placement.from_dict(annotation["placement"]))
    props_planner(clip, annotation, layout).plan()


class ScenePlayer:
    """A session played in the packaging scene (docs/design.md §11).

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
        clip, annotation: the session (``clip`` is read again from ``bvh_path`` on first use
            after the build: see :attr:`clip`).
        carries, handoffs: the carry plan.
        events: every event so far, in time order.
        path, n_frames: the BVH file (absolute) and its frame count.
    """

    def __init__(self, bvh_path: str | os.PathLike, start_s: float = 0.0,
                 stop_s: float | None = None, with_robot: bool = True,
                 layout: Layout = DEFAULT_LAYOUT, config: PlaybackConfig = PlaybackConfig(),
                 scanner: ScannerConfig = ScannerConfig(),
                 cache_dir: str | os.PathLike | None = None) -> None:
        from hrc_sim.human.mocap import load_session

        self.path = Path(bvh_path).absolute()
        clip, self.annotation = load_session(bvh_path)
        self._clip: Clip | None = None
        self._source = clip.source
        fps = self.fps = float(clip.fps)
        n = self.n_frames = clip.n_frames
        stop_s = clip.duration_s if stop_s is None else stop_s
        if not (np.isfinite(start_s) and np.isfinite(stop_s)):
            raise PlaybackError(f"{bvh_path}: bad range start_s={start_s} stop_s={stop_s} "
                                "(not finite)")
        f0, f1 = int(round(start_s * fps)), min(int(round(stop_s * fps)) + 1, n)
        if not 0 <= f0 < f1 - 1:
            raise PlaybackError(f"{bvh_path}: bad range start_s={start_s} stop_s={stop_s} for a "
                                f"{clip.duration_s:.2f} s clip")
        n_sheets = max(1, _count_bubbles(self.annotation))
        # plan the carries first, on the props alone (fails fast, before the retargeting)
        planner = props_planner(clip, self.annotation, layout, config)
        self.sheets = list(planner.sheets)
        self.carries, self.handoffs = planner.plan()
        result = cached_retarget(bvh_path, clip, f0, f1, cache_dir=cache_dir)
        del clip  # not kept: see the clip property

        def attach(spec: mujoco.MjSpec, frame: mujoco.MjsFrame) -> None:
            _add_sheets(spec, n_sheets)
            add_person(spec, result.shape)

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
        self._adr = {b: (int(self.model.jnt_qposadr[j]), int(self.model.jnt_dofadr[j]))
                     for b, j in self._jnt.items()}  # per free body: its qpos and dof address
        self._body_id: dict[str, int] = {}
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

    # ------------------------------------------------------------------ state
    @property
    def clip(self) -> Clip:
        """The session's clip, read again from ``path`` on first use (then kept).

        Not kept from the build: nothing that plays the scene needs it, and its rotations are a
        world's largest array (docs/design.md §11). A reader that needs the suit pays one BVH read.

        Raises:
            PlaybackError: the file no longer holds the clip the scene was built from.
        """
        if self._clip is None:
            from hrc_sim.human.mocap import load_session

            clip = load_session(self.path)[0]
            if clip.n_frames != self.n_frames or float(clip.fps) != self.fps:
                raise PlaybackError(f"{self.path}: the clip changed since the scene was built "
                                    f"({clip.n_frames} frames at {clip.fps:g} fps, built from "
                                    f"{self.n_frames} at {self.fps:g})")
            self._clip = clip
        return self._clip

    @property
    def time(self) -> float:
        """Current clip time (s)."""
        return float(self.data.time)

    def _free_adr(self, body: str) -> tuple[int, int]:
        return self._adr[body]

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

    def rewind(self, t0: float, play_handoffs: bool = True) -> None:
        """Put the cell in its state at clip time ``t0`` as if freshly built from ``t0``.

        Args:
            t0: clip time (s).
            play_handoffs: whether the hand-offs after ``t0`` (a packed box and its sheets going
                back to the storage once the tape is put back) are still played. A closed loop
                in which the robot holds the packed box passes False.
        """
        m = self.model
        mujoco.mj_resetData(m, self.data)
        m.geom_contype[:] = self._contype
        m.geom_conaffinity[:] = self._conaff
        self.mode = {b: ("rest",) for b in self._jnt}
        self.tape_lifted = False
        self._done = set() if play_handoffs else set(self.handoffs)
        self.events = []
        self.scanner.read = set()
        self._reset(t0)

    def free_boxes(self) -> set[str]:
        """The boxes the person is not holding (the scanner may read them)."""
        return {b for b in ("box1", "box2") if self.mode[b] == ("rest",)}

    def _reset(self, t0: float) -> None:
        m, d = self.model, self.data
        d.qpos[:] = home_qpos(m)
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key >= 0 and m.nu:
            d.ctrl[:] = m.key_ctrl[key]
        d.time = t0
        self._place_before(t0)
        self.kinematics(t0)  # its events are dropped: they happened before the slice
        # a tape already off its table at t0 was picked before the slice
        tape_z = d.qpos[self._free_adr("tape")[0] + 2]
        self.tape_lifted = self.mode["tape"][0] == "held" and \
            tape_z > self._tape_rest_z + self.config.lift_tol
        mujoco.mj_forward(m, d)
        # a box that was put down before t0 was read then: the slice does not read it again
        self.scanner.read = {b for b in ("box1", "box2")
                             if self.mode[b] == ("rest",) and self.scanner.at(d, b) is not None}

    def _place_before(self, t0: float) -> None:
        """Every object where the plan has it at ``t0``: the put-downs and hand-offs before
        ``t0`` applied in time order (a box type used by a second box phase is on the table
        again after the first box's hand-off), then the sheets that lie in a box entered."""
        qpos0 = self.model.qpos0
        steps: list[tuple[float, int, Carry | Handoff]] = [
            (c.place_s, 0, c) for c in self.carries if c.place_s is not None and c.place_s < t0]
        steps += [(h.time_s, 1, h) for h in self.handoffs if h.time_s < t0]
        for _, _, step in sorted(steps, key=lambda s: (s[0], s[1])):
            if isinstance(step, Carry):
                self._set_pose(step.body, step.pos[-1], step.quat[-1])
                continue
            self._done.add(step)
            for b in step.bodies:
                q, _ = self._free_adr(b)
                self._set_pose(b, qpos0[q:q + 3], qpos0[q + 3:q + 7])
        for c in self.carries:
            if c.kind == "sheet" and c.place_s is not None and c.place_s < t0 and \
                    not any(c.body in h.bodies and h.time_s < t0 for h in self.handoffs):
                self._enter_box(c.body)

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

    def kinematics(self, t: float) -> list[PlaybackEvent]:
        """Write every kinematic pose at time ``t`` (the person, what they carry, the sheets in
        a box); apply the plan's transitions due by ``t``; return their events."""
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
                bid = self._body_id.get(box)
                if bid is None:
                    bid = self._body_id[box] = self.model.body(box).id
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
            events += self.kinematics(float(d.time))
            mujoco.mj_step(m, d)
            events += self.scanner.update(d, float(d.time), self.free_boxes())
        check_stable(d, f"playback of {self._source}")
        events += self.kinematics(float(d.time))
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
        from hrc_sim.cell.scene import render

        return render(self.model, self.data, camera, width, height)


def annotated_events(annotation: dict) -> list[tuple[str, float, dict]]:
    """The annotation's events as (our event kind, event_s, truth)."""
    kinds = {"box": "barcode_read", "bubble": "sheet_placed", "wrap": "tape_picked"}
    return [(kinds[ph["kind"]], float(ph["event_s"]), ph["truth"]) for ph in annotation["phases"]]

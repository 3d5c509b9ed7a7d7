"""Joint paths for YuMi's arms from TCP waypoints, solved with mink's differential IK.

The planner works on a static copy of the cell (every free joint removed, boxes where the skill
expects them); each IK step solves one mink QP with the joint ranges, YuMi's axis speeds and
collision avoidance as limits. A target out of reach raises :class:`IKUnreachable` quickly.
Arm vectors are the right arm's 7 joints then the left arm's (:data:`ARM_ORDER`). The tasks and
limits: docs/design.md §17.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from hrc_sim.assets.yumi import (
    ARM_JOINTS,
    GRIPPER_JOINTS,
    HOME_KEYFRAME,
    MIRROR_SIGNS,
    SIDES,
    TCP_SITES,
    VELOCITY_LIMITS,
    YUMI_XML,
)
from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.cell.scene import SceneOptions, build_spec
from hrc_sim.robot.errors import IKUnreachable

ARM_ORDER: tuple[str, ...] = ARM_JOINTS["r"] + ARM_JOINTS["l"]
SIDE_SLICE: dict[str, slice] = {"r": slice(0, 7), "l": slice(7, 14)}
VMAX: np.ndarray = np.array([VELOCITY_LIMITS[j] for j in ARM_ORDER])
"""Axis speed limits (rad/s) in ``ARM_ORDER``."""

CONVERGED_POS = 2e-4  # m: the IK stops once every TCP is this close ...
CONVERGED_ORI_DEG = 0.05  # ... and this well aligned
STALL_GAIN = 1e-4  # m: less progress than this ...
STALL_ITERS = 30  # ... over this many steps in a row means the goal is blocked or out of reach

CART_STEP = 0.01  # m: the TCP goal moves this far per IK step on its straight line ...
ANGLE_STEP = np.radians(4.0)  # ... and turns at most this much
JOINT_STEP = 0.03  # rad: a joint-space goal moves this far per IK step (largest joint)
CONVERGED_JOINT = 1e-3  # rad: a joint-space goal counts as reached this close ...
JOINT_TOL = 0.01  # rad: ... and as unreachable when farther than this at the end

WORK_POSTURE_R = np.array([2.26, -0.91, -2.03, 0.26, -2.11, 1.30, -1.51])
"""The right arm's work posture (rad, chain order): TCP down over the far box position.

It fixes the IK branch (wrist axis 5 positive, elbow out) from which the arm reaches its bin and
both box positions without crossing a wrist singularity or running axis 7 into its limit; the
home pose's own branch cannot reach the far position. Found by a seeded random-restart IK search
in this scene; the left arm uses its mirror image (``MIRROR_SIGNS``). Joint-space moves solve
their goal from here, and the low-cost posture task pulls toward it."""

BOX_MARGIN = 0.015  # m: the arms keep this far from box walls (a box stands up to 1 cm off)
WALL_PAD = 0.03  # m: box walls are planned this much taller: a fast arm sags below its plan

HOME = "home"
"""A waypoint target that means "this arm's home posture" (joint space, not a TCP pose)."""


@dataclass(frozen=True)
class TcpTarget:
    """A TCP pose with the tool pointing straight down.

    Attributes:
        pos: TCP position in the world frame (m).
        yaw: angle (rad) about world z of the jaw's closing axis (the TCP site's x axis);
            0 closes along world x.
    """

    pos: tuple[float, float, float]
    yaw: float = 0.0

    def rotation(self) -> np.ndarray:
        """The TCP site's world orientation (3x3): x = jaw axis, z = straight down."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])

    def se3(self) -> mink.SE3:
        return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(self.rotation()),
                                                      np.asarray(self.pos, dtype=float))


Goal = TcpTarget | str  # a TcpTarget or HOME


@dataclass(frozen=True)
class Segment:
    """A planned joint path between two waypoints.

    Attributes:
        path: arm joint angles (n, 14) in ``ARM_ORDER``; ``path[0]`` is the start.
        goals: what each active arm was sent to.
        pos_err_m: largest TCP position residual at the end (m) over the TCP goals.
        ori_err_deg: largest TCP orientation residual at the end (degrees).
    """

    path: np.ndarray
    goals: Mapping[str, Goal]
    pos_err_m: float
    ori_err_deg: float

    @property
    def end(self) -> np.ndarray:
        return self.path[-1]

    @property
    def step_times(self) -> np.ndarray:
        """Fastest time (s) of each path step under the velocity limits, shape (n - 1,)."""
        return step_times(self.path)

    @property
    def lower_bound_s(self) -> float:
        """Time-optimal traversal of this path under the axis speed limits (s)."""
        return float(self.step_times.sum())


def step_times(path: np.ndarray) -> np.ndarray:
    """Per-step minimum durations (s): each step as fast as its slowest joint allows."""
    if len(path) < 2:
        return np.zeros(0)
    return np.max(np.abs(np.diff(path, axis=0)) / VMAX, axis=1)


def load_home() -> np.ndarray:
    """YuMi's ``home`` keyframe as an arm vector (14,), read from ``assets/yumi/yumi.xml``."""
    model = mujoco.MjModel.from_xml_path(str(YUMI_XML))
    key = model.key(HOME_KEYFRAME)
    return np.array([key.qpos[model.joint(j).qposadr[0]] for j in ARM_ORDER])


def _subtree_bodies(model: mujoco.MjModel, root: int) -> set[int]:
    out = {root}
    for b in range(root + 1, model.nbody):
        if model.body_parentid[b] in out:
            out.add(b)
    return out


def _colliding_geoms(model: mujoco.MjModel, bodies: set[int]) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


class Planner:
    """Differential-IK planner for both arms in the (static) packaging cell.

    Args:
        layout: the cell's coordinates.
        dt: IK integration step (s); each path step moves at most ``VMAX * dt``.
        max_iters: IK steps per segment before giving up.
        pos_tol: accepted TCP position residual (m).
        ori_tol_deg: accepted TCP orientation residual (degrees).
        posture_cost: weight of the posture task relative to the frame task.
    """

    def __init__(self, layout: Layout = DEFAULT_LAYOUT, dt: float = 0.02, max_iters: int = 400,
                 pos_tol: float = 5e-3, ori_tol_deg: float = 3.0,
                 posture_cost: float = 1e-3) -> None:
        self.layout = layout
        self.dt = dt
        self.max_iters = max_iters
        self.pos_tol = pos_tol
        self.ori_tol_deg = ori_tol_deg
        spec = build_spec(SceneOptions(layout=layout))
        for joint in list(spec.joints):
            if joint.type == mujoco.mjtJoint.mjJNT_FREE:
                spec.delete(joint)
        for key in list(spec.keys):
            spec.delete(key)
        self.model = spec.compile()
        m = self.model
        self.home = load_home()
        self._qadr = np.array([m.joint(j).qposadr[0] for j in ARM_ORDER])
        self._dadr = np.array([m.joint(j).dofadr[0] for j in ARM_ORDER])
        self._q = m.qpos0.copy()
        for side in SIDES:
            for j in GRIPPER_JOINTS[side]:
                self._q[m.joint(j).qposadr[0]] = m.jnt_range[m.joint(j).id][1]  # open
        self._q[self._qadr] = self.home
        self.configuration = mink.Configuration(m, self._q.copy())
        self._frame_tasks = {s: mink.FrameTask(TCP_SITES[s], "site", position_cost=1.0,
                                               orientation_cost=1.0, lm_damping=1e-3)
                             for s in SIDES}
        self.work = np.concatenate([WORK_POSTURE_R, np.asarray(MIRROR_SIGNS) * WORK_POSTURE_R])
        work_q = self._q.copy()
        work_q[self._qadr] = self.work
        self._posture = mink.PostureTask(m, cost=posture_cost)
        self._posture.set_target(work_q)
        self._joint_posture = mink.PostureTask(m, cost=1.0)
        self._joint_posture.set_target(self._q)
        finger_dofs = [m.joint(j).dofadr[0] for s in SIDES for j in GRIPPER_JOINTS[s]]
        self._freeze = {
            active: mink.DofFreezingTask(
                m, dof_indices=finger_dofs + [int(self._dadr[i]) for s in SIDES
                                              if s not in active
                                              for i in range(14)[SIDE_SLICE[s]]])
            for active in ("r", "l", "rl")
        }
        arms = {s: _colliding_geoms(m, _subtree_bodies(m, m.body(f"yumi_link_1_{s}").id))
                for s in SIDES}
        fixed = [g for g in range(m.ngeom) if m.geom(g).name.startswith(("bin", "work_table_top",
                                                                         "scanner_base"))]
        fixed += _colliding_geoms(m, {m.body("yumi_body").id})
        boxes = [g for g in range(m.ngeom) if m.geom(g).name.startswith("box")]
        for g in boxes:  # the planner sees the box walls taller than they are (see WALL_PAD)
            if "_wall_" in m.geom(g).name:
                m.geom_size[g, 2] += WALL_PAD / 2
                m.geom_pos[g, 2] += WALL_PAD / 2
                m.geom_rbound[g] += WALL_PAD
        self.arm_geoms = arms
        pairs = [(arms["r"], arms["l"]), (arms["r"], fixed), (arms["l"], fixed)]
        for s in SIDES:  # the wrist can fold the hand onto the forearm
            forearm = _colliding_geoms(m, {m.body(f"yumi_link_{i}_{s}").id for i in (3, 4, 5)})
            hand = _colliding_geoms(m, _subtree_bodies(m, m.body(f"gripper_{s}_base").id))
            pairs.append((forearm, hand))
        common = dict(minimum_distance_from_collisions=0.003, collision_detection_distance=0.03)
        self._limits_base = [
            mink.ConfigurationLimit(m),
            mink.VelocityLimit(m, {j: VELOCITY_LIMITS[j] for j in ARM_ORDER}),
            mink.CollisionAvoidanceLimit(m, pairs, **common),
        ]
        # The box stands wherever the person put it (the skills plan on its nominal pose and
        # bend the plan to the real one): keep a margin that covers that jitter.
        self._limit_boxes = mink.CollisionAvoidanceLimit(
            m, [(arms["r"], boxes), (arms["l"], boxes)],
            minimum_distance_from_collisions=BOX_MARGIN,
            collision_detection_distance=BOX_MARGIN + 0.03)

    # -- the static world -------------------------------------------------------------------

    def set_box(self, k: int, pos: Sequence[float] | None, yaw: float = 0.0) -> None:
        """Put box ``k`` (1 or 2) at ``pos`` (floor centre, world) with ``yaw``; ``None``: away."""
        body = self.model.body(f"box{k}").id
        if pos is None:
            x, y, z = self.layout.storage_position(k)
            pos, yaw = (x, y, z), 0.0
        self.model.body_pos[body] = pos
        self.model.body_quat[body] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]

    # -- kinematics -------------------------------------------------------------------------

    def tcp_pose(self, arm_q: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation (3, 3) of ``side``'s TCP at arm vector ``arm_q``."""
        self._set(arm_q)
        d = self.configuration.data
        site = d.site(TCP_SITES[side])
        return site.xpos.copy(), site.xmat.reshape(3, 3).copy()

    def residual(self, arm_q: np.ndarray, side: str, goal: TcpTarget) -> tuple[float, float]:
        """(position error in m, orientation error in degrees) of ``side``'s TCP to ``goal``."""
        pos, rot = self.tcp_pose(arm_q, side)
        return _pose_error(pos, rot, goal)

    def _set(self, arm_q: np.ndarray) -> None:
        q = self._q.copy()
        q[self._qadr] = arm_q
        self.configuration.update(q)

    # -- planning ---------------------------------------------------------------------------

    def plan(self, start: np.ndarray, goals: Mapping[str, Goal], *, joint: bool = False,
             avoid_boxes: bool = True, name: str = "segment") -> Segment:
        """A path from ``start`` (14,) that brings every arm in ``goals`` to its goal.

        Args:
            start: arm vector to start from.
            goals: per side ("r", "l") a :class:`TcpTarget` or ``HOME``; other arms stay still.
            joint: move in joint space (like RAPID's MoveJ): solve the goal configuration from
                the arm's work posture, then follow the straight joint-space line to it (bent
                by the collision limits). Otherwise the TCP follows a straight line (MoveL).
                ``HOME`` goals always move in joint space.
            avoid_boxes: keep the arms away from the box walls (off while the arms hold the box).
            name: the waypoint's name, for the error message.

        Raises:
            IKUnreachable: a goal stays farther than the tolerances after ``max_iters`` steps.
        """
        for side, goal in goals.items():
            if side not in SIDES:
                raise ValueError(f"goals must name arm 'r' and/or 'l', got {sorted(goals)}")
            if not isinstance(goal, TcpTarget) and goal != HOME:
                raise ValueError(f"unknown goal {goal!r} for arm {side}")
        frames = {s: g for s, g in goals.items() if isinstance(g, TcpTarget) and not joint}
        joints = {s: self.home[SIDE_SLICE[s]] for s, g in goals.items() if g == HOME}
        for side, goal in goals.items():
            if isinstance(goal, TcpTarget) and joint:
                seed = start.copy()
                seed[SIDE_SLICE[side]] = self.work[SIDE_SLICE[side]]
                # only the goal configuration matters here, not the way from the seed to it
                q_goal = self._integrate(seed, {side: goal}, {}, False, name)
                joints[side] = q_goal[-1][SIDE_SLICE[side]]
        path = self._integrate(start, frames, joints, avoid_boxes, name)
        pos_err, ori_err = self._errors(path[-1], goals)
        return Segment(_trim(np.array(path)), dict(goals), pos_err, ori_err)

    def _integrate(self, start: np.ndarray, frames: Mapping[str, TcpTarget],
                   joints: Mapping[str, np.ndarray], avoid_boxes: bool, name: str,
                   ) -> list[np.ndarray]:
        """Differential IK from ``start``: TCP goals along straight lines, joint goals along
        straight joint-space lines; raises ``IKUnreachable`` when a goal is not reached."""
        active = "".join(s for s in SIDES if s in frames or s in joints)
        self._set(start)
        d = self.configuration.data
        lines: dict[str, tuple[np.ndarray, mink.SO3, np.ndarray, np.ndarray]] = {}
        q_from = self._q.copy()
        q_from[self._qadr] = start
        q_to = q_from.copy()
        n_sub = 1
        for side, goal in frames.items():
            site = d.site(TCP_SITES[side])
            r0 = mink.SO3.from_matrix(site.xmat.reshape(3, 3).copy())
            turn = r0.inverse().multiply(mink.SO3.from_matrix(goal.rotation())).log()
            p0, p1 = site.xpos.copy(), np.asarray(goal.pos, dtype=float)
            lines[side] = (p0, r0, p1 - p0, turn)
            n_sub = max(n_sub, int(np.ceil(max(np.linalg.norm(p1 - p0) / CART_STEP,
                                               np.linalg.norm(turn) / ANGLE_STEP))))
        for side, q_goal in joints.items():
            sl = self._qadr[SIDE_SLICE[side]]
            q_to[sl] = q_goal
            n_sub = max(n_sub, int(np.ceil(np.max(np.abs(q_to[sl] - q_from[sl])) / JOINT_STEP)))
        tasks: list[mink.Task] = [self._frame_tasks[s] for s in frames]
        if joints:
            tasks.append(self._joint_posture)
        tasks.append(self._posture)
        limits = self._limits_base + ([self._limit_boxes] if avoid_boxes else [])
        constraints = [self._freeze[active]]
        cfg = self.configuration
        path = [start.copy()]
        best = np.inf
        stall = 0
        for it in range(self.max_iters + n_sub):
            alpha = min(1.0, (it + 1) / n_sub)  # the goals move along their lines first
            for side, (p0, r0, dp, turn) in lines.items():
                rot = r0.multiply(mink.SO3.exp(alpha * turn))
                self._frame_tasks[side].set_target(
                    mink.SE3.from_rotation_and_translation(rot, p0 + alpha * dp))
            if joints:
                self._joint_posture.set_target(q_from + alpha * (q_to - q_from))
            v = mink.solve_ik(cfg, tasks, self.dt, "daqp", damping=1e-4, limits=limits,
                              constraints=constraints)
            cfg.integrate_inplace(v, self.dt)
            q = cfg.q[self._qadr].copy()
            path.append(q)
            if alpha < 1.0:
                continue
            pos_err, ori_err = self._errors(q, frames)
            joint_err = max((float(np.max(np.abs(q[SIDE_SLICE[s]] - g))) for s, g in
                             joints.items()), default=0.0)
            if (pos_err < CONVERGED_POS and ori_err < CONVERGED_ORI_DEG
                    and joint_err < CONVERGED_JOINT):
                break
            score = pos_err + 0.01 * np.radians(ori_err) + 0.1 * joint_err
            if score < best - STALL_GAIN:
                best, stall = score, 0
            else:
                stall += 1
                if stall >= STALL_ITERS:  # blocked or out of reach: no progress any more
                    break
        pos_err, ori_err = self._errors(path[-1], frames)
        joint_err = max((float(np.max(np.abs(path[-1][SIDE_SLICE[s]] - g))) for s, g in
                         joints.items()), default=0.0)
        if pos_err > self.pos_tol or ori_err > self.ori_tol_deg or joint_err > JOINT_TOL:
            where = ", ".join(f"{s}: {np.round(g.pos, 3).tolist()}" for s, g in frames.items())
            where = where or "joint goal " + ", ".join(joints)
            raise IKUnreachable(
                f"waypoint {name!r} ({where}) unreachable: TCP residual {pos_err * 1e3:.1f} mm, "
                f"{ori_err:.1f} deg, joints {np.degrees(joint_err):.1f} deg (tolerance "
                f"{self.pos_tol * 1e3:.0f} mm, {self.ori_tol_deg:.0f} deg); "
                f"{self._blockers(active, avoid_boxes)}")
        return path

    def _blockers(self, active: str, avoid_boxes: bool) -> str:
        """What holds the arms back at the current configuration (for error messages)."""
        m, d = self.model, self.configuration.data
        found: list[str] = []
        limits = [self._limits_base[2]] + ([self._limit_boxes] if avoid_boxes else [])
        fromto = np.zeros(6)
        for lim in limits:
            near = lim.minimum_distance_from_collisions + 1e-3
            for g1, g2 in lim.geom_id_pairs:
                dist = mujoco.mj_geomDistance(m, d, g1, g2, near + 0.01, fromto)
                if dist < near:
                    names = [m.geom(g).name or m.body(m.geom_bodyid[g]).name for g in (g1, g2)]
                    if any(n for n in names):
                        found.append(" vs ".join(names))
        q = self.configuration.q
        for j in ARM_ORDER:
            if j[-1] in active:
                jid = m.joint(j).id
                lo, hi = m.jnt_range[jid]
                v = q[m.jnt_qposadr[jid]]
                if min(v - lo, hi - v) < 0.02:
                    found.append(f"{j} at its limit")
        if not found:
            return "out of reach (no collision or joint limit active)"
        return "held back by " + ", ".join(sorted(set(found))[:4])

    def _errors(self, arm_q: np.ndarray, goals: Mapping[str, Goal]) -> tuple[float, float]:
        """Largest TCP (position m, orientation deg) error over the TCP goals at ``arm_q``."""
        self._set(arm_q)
        pos_err = ori_err = 0.0
        d = self.configuration.data
        for side, goal in goals.items():
            if isinstance(goal, TcpTarget):
                site = d.site(TCP_SITES[side])
                p, o = _pose_error(site.xpos, site.xmat.reshape(3, 3), goal)
                pos_err, ori_err = max(pos_err, p), max(ori_err, o)
        return pos_err, ori_err


def _pose_error(pos: np.ndarray, rot: np.ndarray, goal: TcpTarget) -> tuple[float, float]:
    dp = float(np.linalg.norm(np.asarray(goal.pos) - pos))
    r = goal.rotation().T @ rot
    angle = float(np.degrees(np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))))
    return dp, angle


def _trim(path: np.ndarray, eps: float = 1e-5) -> np.ndarray:
    """Drop the converged tail's negligible steps (keeps the first and last point)."""
    keep = [0]
    for i in range(1, len(path)):
        if np.max(np.abs(path[i] - path[keep[-1]])) > eps:
            keep.append(i)
    if keep[-1] != len(path) - 1:
        keep.append(len(path) - 1)
    return path[keep]

"""The retargeter's IK: humanoid keypoint sites onto target points, frame after frame.

Given a humanoid model, the keypoint sites to drive and one (K, 3) target per frame, finds the
configuration whose sites meet the targets: a damped Gauss-Newton step with the joint limits as
a box QP (:func:`box_qp`), warm-started from frame to frame (:class:`ClipSolver`). The method
and why it replaces mink: docs/design.md §10.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np
from scipy.linalg.lapack import dposv

from hrc_sim.human.humanoid import keypoint_sites


@dataclasses.dataclass(frozen=True)
class IKConfig:
    """Solver settings. Costs are relative to a keypoint's position cost of 1 (per metre); each
    field's docstring says what it sets and why."""

    posture_cost: float = 1e-2
    """Posture cost per hinge: pulls each hinge towards the relaxed pose. Small, so that the
    keypoints dominate; it enters the objective squared."""
    damping: float = 1e-4
    """Levenberg-Marquardt damping added to every step's normal equations: keeps steps short
    and the motion smooth near singular poses."""
    first_iterations: int = 60
    """Iterations on a clip's first frame, which starts from the aligned rest pose (no previous
    frame to warm-start from)."""
    iterations: int = 1
    """Minimum iterations per later frame (warm-started from the previous frame's solution)."""
    max_iterations: int = 8
    """Cap on the iterations of a later frame while the error keeps falling by more than
    :attr:`tol`."""
    tol: float = 1e-6
    """m^2: a frame stops iterating once an iteration lowers the summed squared keypoint error
    by less than this."""
    backtracks: int = 4
    """Halvings of a step that raised the error (without them a step at a singular shoulder
    overshoots and the solution jumps branch)."""
    limit_gain: float = 0.95
    """Fraction of the distance to a joint limit that one step may cover (the box QP's bounds),
    so that a joint approaches its limit without landing on it in one step."""
    rescue_err: float = 0.03
    """m: a limb whose keypoint error exceeds this after a frame's iterations is re-solved from
    the seeds of :data:`TWIST_SEEDS`."""
    rescue_iterations: int = 20
    """Iterations per rescue seed."""
    rescue_margin: float = 0.01
    """m: after a rescue that leaves a limb above :attr:`rescue_err`, the next rescue waits until
    the limb's error has grown by this much (a pose the limits make unreachable would otherwise
    be re-tried every frame)."""


TWIST_SEEDS: dict[str, tuple[str, tuple[str, ...], tuple[float, ...]]] = {
    "l_arm": ("lhumerusry", ("l_elbow", "l_wrist"), (-1.2, -0.4, 0.0, 0.4, 1.2)),
    "r_arm": ("rhumerusry", ("r_elbow", "r_wrist"), (-1.2, -0.4, 0.0, 0.4, 1.2)),
    "l_leg": ("lfemurry", ("l_knee", "l_ankle", "l_toe"), (-0.8, 0.0, 0.8)),
    "r_leg": ("rfemurry", ("r_knee", "r_ankle", "r_toe"), (-0.8, 0.0, 0.8)),
}
"""Limb -> (twist joint, its keypoints, twist values to restart from). Warm-started IK can stick
with the upper arm or thigh twisted against a joint limit while another twist reaches the target
(the elbow and knee are hinges, so the twist decides where they can point); when a limb's error
stays above ``IKConfig.rescue_err`` the frame is re-solved from these twists and the best kept."""


def _frame(left: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Rotation whose columns are forward, left, up, from a left vector and a rough up vector."""
    y = left / np.linalg.norm(left)
    z = up - y * (up @ y)
    z /= np.linalg.norm(z)
    return np.stack([np.cross(y, z), y, z], axis=1)


def initial_root(
    model: mujoco.MjModel, pose: np.ndarray, target: Mapping[str, np.ndarray]
) -> np.ndarray:
    """``pose`` with the root turned and moved so its pelvis and trunk meet the targets."""
    data = mujoco.MjData(model)
    data.qpos[:] = pose
    mujoco.mj_kinematics(model, data)
    sites = keypoint_sites()
    rest = {k: data.site(s).xpos.copy() for k, s in sites.items()}
    q = pose.copy()
    if {"l_hip", "r_hip"} <= target.keys():
        up_kp = next((k for k in ("neck", "chest", "spine", "head") if k in target), None)
        up_src = target[up_kp] - target["pelvis"] if up_kp and "pelvis" in target else (
            np.array([0.0, 0.0, 1.0]))
        up_rest = rest[up_kp] - rest["pelvis"] if up_kp else np.array([0.0, 0.0, 1.0])
        rot = _frame(target["l_hip"] - target["r_hip"], up_src) @ _frame(
            rest["l_hip"] - rest["r_hip"], up_rest).T
    else:
        rot = np.eye(3)
    quat_rot = np.empty(4)
    mujoco.mju_mat2Quat(quat_rot, rot.ravel())
    mujoco.mju_mulQuat(q[3:7], quat_rot, pose[3:7].copy())
    anchor = "pelvis" if "pelvis" in target else next(iter(target))
    q[:3] = target[anchor] - rot @ (rest[anchor] - pose[:3])
    return q


def relaxed_pose(model: mujoco.MjModel) -> np.ndarray:
    """A relaxed standing pose: legs straight under the hips, arms down, knees and elbows bent a
    little (the posture target; joint limits respected)."""
    q = model.qpos0.copy()
    # (the femur bodies are turned 20 degrees out in the XML: rz -/+0.35 brings the legs under
    # the hips; the humerus frames are mirrored, so the right arm comes down with rz < 0)
    bends = {"lfemurrz": -0.35, "rfemurrz": 0.35, "ltibiarx": 0.1, "rtibiarx": 0.1,
             "lhumerusrz": 1.3, "rhumerusrz": -1.3, "lradiusrx": 0.3, "rradiusrx": 0.3}
    for joint, value in bends.items():
        jnt = model.joint(joint)
        lo, hi = jnt.range
        q[jnt.qposadr[0]] = np.clip(value, lo, hi)
    for j in range(model.njnt):  # every hinge inside its range (qpos0 is 0, not always legal)
        if model.jnt_limited[j] and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            adr = model.jnt_qposadr[j]
            lo, hi = model.jnt_range[j]
            q[adr] = np.clip(q[adr], lo + 1e-3, hi - 1e-3)
    return q


def _solve_spd(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x = b`` for a symmetric positive definite ``a`` (LAPACK dposv; overwrites ``a``)."""
    _, x, info = dposv(a, b, overwrite_a=1)
    if info:
        raise np.linalg.LinAlgError(f"dposv: matrix not positive definite (info {info})")
    return x


def box_qp(h: np.ndarray, g: np.ndarray, lo: np.ndarray, hi: np.ndarray,
           side: np.ndarray, rounds: int = 12) -> np.ndarray:
    """``argmin 0.5 x'hx - g'x`` subject to ``lo <= x <= hi`` (``h`` positive definite).

    A primal active-set method: solve on the free variables with the fixed ones at their
    bounds, fix the free ones that leave the box, free the fixed ones whose gradient points
    inside. ``side`` is the warm start and comes back updated (-1: at ``lo``, +1: at ``hi``,
    0: free). After ``rounds`` the best iterate is clipped into the box (always feasible).
    """
    x = np.where(side < 0, lo, np.where(side > 0, hi, 0.0))
    for _ in range(rounds):
        free = side == 0
        if free.all():
            x = _solve_spd(h.copy(), g)
        else:
            f, c = np.flatnonzero(free), np.flatnonzero(~free)
            hf = h[f]
            x[f] = _solve_spd(hf[:, f], g[f] - hf[:, c] @ x[c])
        low, high = free & (x < lo), free & (x > hi)
        if low.any() or high.any():
            side[low], side[high] = -1, 1
            np.clip(x, lo, hi, out=x)
            continue
        grad = h @ x - g
        release = ((side < 0) & (grad < 0)) | ((side > 0) & (grad > 0))
        if not release.any():
            break
        side[release] = 0
    return np.clip(x, lo, hi, out=x)


class ClipSolver:
    """The IK of one clip, frame after frame (docs/design.md §10).

    Args:
        model: the humanoid (one free root joint, every other joint a limited hinge).
        names: the K keypoints the targets give, in their order.
        kp0: (K, 3) the first frame's targets (to place the root).
        config: solver settings.
    """

    def __init__(self, model: mujoco.MjModel, names: Sequence[str], kp0: np.ndarray,
                 config: IKConfig) -> None:
        sites = keypoint_sites()
        self.model, self.config = model, config
        self.data = mujoco.MjData(model)
        self.site_ids = np.array([model.site(sites[n]).id for n in names])
        self.jac = np.zeros((len(names), 3, model.nv))
        self.relaxed = relaxed_pose(model)
        hinges = np.arange(1, model.njnt)  # joint 0 is the free root
        if model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or not model.jnt_limited[1:].all():
            raise ValueError("ClipSolver needs a free root and limited hinges")
        self.qadr, self.dadr = model.jnt_qposadr[hinges], model.jnt_dofadr[hinges]
        self.q_lo, self.q_hi = model.jnt_range[hinges, 0], model.jnt_range[hinges, 1]
        self.posture_w = np.zeros(model.nv)
        self.posture_w[self.dadr] = config.posture_cost ** 2
        self.diag = config.damping + self.posture_w
        self.lo, self.hi = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
        self.side = np.zeros(model.nv, dtype=int)  # the active set, warm from step to step
        self._post = np.empty(model.nv)
        self.q = initial_root(model, self.relaxed, dict(zip(names, kp0, strict=True)))
        self._kinematics()
        index = {n: i for i, n in enumerate(names)}
        self.rescues = [(model.joint(joint).qposadr[0], [index[k] for k in kps if k in index],
                         seeds) for joint, kps, seeds in TWIST_SEEDS.values()]
        self.stuck = [0.0] * len(self.rescues)  # per limb: its error after a failed rescue

    def _kinematics(self) -> None:
        self.data.qpos[:] = self.q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)  # cdof and subtree_com for the Jacobians

    def set_q(self, q: np.ndarray) -> None:
        """Move the solution to ``q``."""
        self.q[:] = q
        self._kinematics()

    def step(self, target: np.ndarray) -> float:
        """One damped Gauss-Newton step towards ``target``; the summed squared error after."""
        m, d, sites = self.model, self.data, self.site_ids
        for k, sid in enumerate(sites):
            mujoco.mj_jacSite(m, d, self.jac[k], None, sid)
        jac = self.jac.reshape(-1, m.nv)
        e = (target - d.site_xpos[sites]).ravel()
        h = jac.T @ jac
        h.flat[::m.nv + 1] += self.diag
        mujoco.mj_differentiatePos(m, self._post, 1.0, self.q, self.relaxed)
        g = jac.T @ e + self.posture_w * self._post
        qh = self.q[self.qadr]
        gain = self.config.limit_gain
        self.lo[self.dadr] = np.minimum(gain * (self.q_lo - qh), 0.0)
        self.hi[self.dadr] = np.maximum(gain * (self.q_hi - qh), 0.0)
        dq = box_qp(h, g, self.lo, self.hi, self.side)
        sq0, q0, alpha = float(e @ e), self.q.copy(), 1.0
        for _ in range(self.config.backtracks + 1):
            self.q[:] = q0
            mujoco.mj_integratePos(m, self.q, dq, alpha)
            self._kinematics()
            sq = float(np.sum((d.site_xpos[sites] - target) ** 2))
            if sq <= sq0:
                break
            alpha *= 0.5
        return sq

    def solve(self, target: np.ndarray, min_it: int, max_it: int) -> float:
        """Iterate on one frame; returns the summed squared keypoint error."""
        prev = np.inf
        for it in range(max_it):
            sq = self.step(target)
            if it + 1 >= min_it and prev - sq < self.config.tol:
                break
            prev = sq
        return sq

    def error(self, target: np.ndarray) -> np.ndarray:
        """Per-keypoint distance (m) of the current solution from ``target``."""
        return np.linalg.norm(self.data.site_xpos[self.site_ids] - target, axis=1)

    def frame(self, t: int, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Solve frame ``t`` from the previous solution: (qpos, per-keypoint error)."""
        config = self.config
        if t == 0:
            sq = self.solve(target, config.first_iterations, config.first_iterations)
        else:
            sq = self.solve(target, config.iterations, config.max_iterations)
        err = self.error(target)
        for i in range(len(self.rescues)):
            sq, err = self._rescue(i, t, target, sq, err)
        q = self.q.copy()
        q[3:7] /= np.linalg.norm(q[3:7])
        return q, err

    def _rescue(self, i: int, t: int, target: np.ndarray, sq: float,
                err: np.ndarray) -> tuple[float, np.ndarray]:
        """Retry limb ``i`` from its twist seeds when its error is large; keep the best."""
        config = self.config
        adr, kp_ids, seeds = self.rescues[i]
        limb_err = err[kp_ids].max() if kp_ids else 0.0
        if limb_err <= config.rescue_err:
            self.stuck[i] = 0.0
            return sq, err
        if limb_err <= self.stuck[i] + config.rescue_margin:
            return sq, err  # the last rescue of this limb found nothing better; the pose is hard
        best_q, best_sq = self.q.copy(), sq
        for seed in seeds:
            q_try = best_q.copy()
            q_try[adr] = seed
            self.set_q(q_try)
            n_it = config.first_iterations if t == 0 else config.rescue_iterations
            sq_try = self.solve(target, n_it, n_it)
            if sq_try < best_sq:
                best_q, best_sq = self.q.copy(), sq_try
        self.set_q(best_q)
        err = self.error(target)
        limb_err = err[kp_ids].max()
        self.stuck[i] = limb_err if limb_err > config.rescue_err else 0.0
        return best_sq, err


__all__ = ["TWIST_SEEDS", "ClipSolver", "IKConfig", "box_qp", "initial_root", "relaxed_pose"]

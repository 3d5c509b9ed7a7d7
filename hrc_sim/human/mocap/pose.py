"""From planned channels to joint rotations: trunk, gaze, analytic two-bone IK for arms and legs.

The planner (:mod:`hrc_sim.human.mocap.session`) decides where things are; this module turns
that into a ROKOKO21 clip whose forward kinematics reproduces every IK target, with slow suit
noise on top. The steps: docs/design.md §7, "From plan to pose".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_sim.human.mocap.clip import Clip
from hrc_sim.human.mocap.gait import gaussian_smooth, smooth_noise, wrap_angle
from hrc_sim.human.mocap.partners import PartnerStyle
from hrc_sim.human.mocap.rotations import (
    aligning_rotation,
    apply,
    matmul,
    norm,
    normalize,
    rot_x,
    rot_y,
    rot_z,
    rotvec_to_matrix,
)
from hrc_sim.human.mocap.skeleton import Skeleton
from hrc_sim.human.mocap.styles import V1, MotionStyle
from hrc_sim.human.mocap.timeline import Timeline

BEND_SHARES = (0.45, 0.30, 0.25)
"""How a trunk bend splits over pelvis (hip flexion), spine and chest."""

HANDS = ("l", "r")

ELBOW_POLE = (-0.8, 0.4, -1.0)
"""Where the elbows point (body-heading frame: x forward, y out for either arm, z up): back, down
and a little out. Two-bone IK keeps the part of it across the shoulder-wrist line, so a hanging
or swinging arm has its elbow behind the line and a little out (the forearm bends forward), an
arm that carries or reaches forward has its elbow below the line (elbows below the shoulders,
hands in front of the torso), and a reach across the body or over a bent trunk keeps the elbow
down and out. An older pole of (-0.4, 0.8, -1) put the elbow of a hanging arm out to the side
with the forearm crossing inward, about 60 degrees of upper-arm twist: more than relaxed arms
show, and beyond the CMU humanoid's shoulder range (retargeting errors of 9 to 13 cm at the
wrists). A pole in the chest frame fails the other way: over a deeply bent trunk the arms point
toward the head in that frame, where a chest-fixed pole flips the elbows above the shoulders."""


@dataclass(frozen=True)
class BodyModel:
    """Lengths of one (scaled) ROKOKO21 body that the generator plans with."""

    skeleton: Skeleton
    stand_z: float  # pelvis height, straight legs, feet flat
    ankle_h: float  # ankle height above the floor with the foot flat
    arm: tuple[float, float]  # upper arm, forearm
    leg: tuple[float, float]  # thigh, shin
    hip_back: float  # how far the pelvis moves back per unit sin(bend)

    @classmethod
    def of(cls, skeleton: Skeleton) -> BodyModel:
        n = skeleton.index
        off = skeleton.offsets
        ankle_h = -off[n("l_toe"), 2] + 0.02 * norm(off[n("l_shin")]) / 0.44
        thigh = float(norm(off[n("l_shin")]))
        shin = float(norm(off[n("l_foot")]))
        stand = -off[n("l_thigh"), 2] + thigh + shin + ankle_h
        arm = (float(norm(off[n("l_forearm")])), float(norm(off[n("l_hand")])))
        return cls(skeleton, float(stand), float(ankle_h), arm, (thigh, shin), 0.12 * thigh / 0.44)

    def idx(self, name: str) -> int:
        return self.skeleton.index(name)


def _fk_chain(sk: Skeleton, root_pos: np.ndarray, glob: dict[int, np.ndarray],
              pos: dict[int, np.ndarray], local: dict[int, np.ndarray], joints: list[int]) -> None:
    """Extend global rotations/positions (dicts by joint) down ``joints`` with local rotations."""
    for j in joints:
        p = sk.parents[j]
        pos[j] = pos[p] + apply(glob[p], sk.offsets[j])
        glob[j] = matmul(glob[p], local[j]) if j in local else glob[p]


def trunk(model: BodyModel, pelvis_pos: np.ndarray, pelvis_rot: np.ndarray,
          spine_loc: np.ndarray, chest_loc: np.ndarray,
          clav_loc: dict[int, np.ndarray] | None = None
          ) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
    """Globals of hips..chest, the clavicles and the shoulder (upper_arm) joints, batched."""
    sk = model.skeleton
    n = sk.index
    glob = {0: pelvis_rot}
    pos = {0: pelvis_pos}
    local = {n("spine"): spine_loc, n("chest"): chest_loc, **(clav_loc or {})}
    _fk_chain(sk, pelvis_pos, glob, pos, local, [n("spine"), n("chest"), n("l_shoulder"),
                                                  n("r_shoulder"), n("l_upper_arm"),
                                                  n("r_upper_arm")])
    return glob, pos


def _trunk_from_bend(model: BodyModel, xy: np.ndarray, yaw: np.ndarray, bend: np.ndarray,
                     squat: np.ndarray, twist: np.ndarray, lean: np.ndarray | float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pelvis position/rotation and spine/chest local rotations for a bend (no gait, no noise)."""
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], -1)
    pxy = xy - fwd * (model.hip_back * np.sin(bend))[..., None]
    pz = model.stand_z - 0.015 - squat
    ppos = np.concatenate([pxy, np.broadcast_to(pz, pxy.shape[:-1])[..., None]], -1)
    prot = matmul(rot_z(yaw), rot_y(BEND_SHARES[0] * bend + 0.4 * lean))
    spine = matmul(rot_y(BEND_SHARES[1] * bend + 0.35 * lean), rot_z(0.5 * twist))
    chest = matmul(rot_y(BEND_SHARES[2] * bend + 0.25 * lean), rot_z(0.5 * twist))
    return ppos, prot, spine, chest


def solve_reach(model: BodyModel, style: PartnerStyle, xy: np.ndarray, yaw: float,
                targets: dict[str, np.ndarray]) -> tuple[float, float, float]:
    """Trunk bend (rad), squat (m) and twist (rad) that bring the shoulders within reach.

    ``targets[hand]`` is one wrist point (3,) or several (K, 3) that must all be reachable.
    A grid search over bend in [0, 83] deg and squat in [0, 0.3] m (scaled): among poses with
    every target wrist within 92 % of the arm's length of its shoulder, the one with the least
    effort, where stoopers (``style.stoop`` near 1) pay less for bending than for squatting.
    """
    targets = {h: np.atleast_2d(t) for h, t in targets.items()}
    arm = sum(model.arm)
    bends = np.linspace(0.0, 1.45, 30)
    squats = np.linspace(0.0, 0.3 * model.leg[0] / 0.44, 7)
    b, s = np.meshgrid(bends, squats, indexing="ij")
    b, s = b.ravel(), s.ravel()
    mean_t = np.concatenate(list(targets.values())).mean(axis=0)
    rel = mean_t[:2] - xy
    ang = wrap_angle(np.arctan2(rel[1], rel[0]) - yaw)
    twist = float(np.clip(0.6 * ang, -0.6, 0.6))
    m = len(b)
    ppos, prot, spine, chest = _trunk_from_bend(
        model, np.broadcast_to(xy, (m, 2)), np.full(m, yaw), b, s, np.full(m, twist))
    _, pos = trunk(model, ppos, prot, spine, chest)
    dist = []
    for h, pts in targets.items():
        for t in pts:
            dist.append(np.linalg.norm(pos[model.idx(f"{h}_upper_arm")] - t, axis=1) / arm)
    dist = np.max(dist, axis=0)
    cost = (1.2 - style.stoop) * b**2 + (0.25 + style.stoop) * (s / 0.25) ** 2
    cost = cost + 0.5 * (dist - 0.8) ** 2
    ok = dist <= 0.92
    k = int(np.argmin(np.where(ok, cost, np.inf))) if ok.any() else int(np.argmin(dist))
    return float(b[k]), float(s[k]), twist


def two_bone_ik(root: np.ndarray, target: np.ndarray, a: float, b: float, pole: np.ndarray,
                soft: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Analytic two-bone IK, batched over (N, 3).

    Returns the unit directions of the first and second bone, the unit hinge normal
    (``pole x reach direction``, the same for both bones) and the distance by which the target
    was out of reach (0 where reachable).

    ``soft`` > 0 (a fraction of ``a + b``) is "soft IK": over the last ``soft * (a + b)`` of
    the reach the limb extends exponentially toward straight instead of reaching it at the
    target. A hard clamp makes the middle joint's speed unbounded where a target crosses full
    extension (the knee jumps by ~sqrt(2 * a * dd) in one frame: 9 m/s at 100 fps); the soft
    zone bounds it, at the cost of the end stopping short by up to ``soft * (a + b)``.
    """
    d_vec = target - root
    dist = np.linalg.norm(d_vec, axis=-1)
    reach = a + b
    d = dist
    if soft > 0.0:
        zone = soft * reach
        start = reach - zone
        d = np.where(dist > start, start + zone * (1.0 - np.exp(-(dist - start) / zone)), dist)
    dc = np.clip(d, abs(a - b) + 1e-4, reach * (1.0 - 1e-6))
    e = d_vec / np.maximum(d, 1e-9)[..., None]
    q = pole - np.sum(pole * e, -1, keepdims=True) * e
    qn = np.linalg.norm(q, axis=-1)
    alt = np.cross(e, [0.0, 0.0, 1.0]) + 1e-3
    q = np.where((qn < 1e-6)[..., None], alt, q)
    q = normalize(q)
    cos_a = np.clip((a * a + dc * dc - b * b) / (2 * a * dc), -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a**2)
    u = cos_a[..., None] * e + sin_a[..., None] * q
    mid = root + a * u
    f = normalize(root + dc[..., None] * e - mid)
    n = normalize(np.cross(q, e))
    return u, f, n, dist - dc


def assemble(tl: Timeline, model: BodyModel, style: PartnerStyle, objects: list[str],
             rng: np.random.Generator, noise_deg: float, noise_pos: float,
             motion: MotionStyle = V1
             ) -> tuple[Clip, dict[str, tuple[np.ndarray, np.ndarray]], dict[str, np.ndarray]]:
    """Build the clip from the planned channels (trunk pitch and pelvis drop as ``motion``
    says: :mod:`hrc_sim.human.mocap.styles`).

    Returns (clip, object poses {name: (pos (T, 3), yaw (T,))}, diagnostics) where diagnostics
    holds the wrist and ankle IK targets and how far each was out of reach.
    """
    a = _Assembly(tl, model, style, rng, noise_deg, noise_pos, motion)
    a.trunk_and_legs()
    a.head()
    obj_pos, obj_yaw = a.object_poses(objects)
    shift = np.zeros_like(obj_pos)
    count = np.zeros(obj_pos.shape[:2])
    for hand, side in zip(HANDS, (1.0, -1.0), strict=True):
        a.arm(hand, side, objects, obj_pos, obj_yaw, shift, count)
    # a held object follows its hands where a wrist had to be pulled back into reach
    obj_pos = obj_pos + shift / np.maximum(count, 1)[..., None]
    for k, hand in enumerate(HANDS):
        a.leg(k, hand)
    poses = {o: (obj_pos[i], obj_yaw[i]) for i, o in enumerate(objects)}
    return a.clip(), poses, a.diag


class _Assembly:
    """The state :func:`assemble` builds up, one body part per method (called in a fixed
    order: the noise is drawn from one generator)."""

    def __init__(self, tl: Timeline, model: BodyModel, style: PartnerStyle,
                 rng: np.random.Generator, noise_deg: float, noise_pos: float,
                 motion: MotionStyle = V1) -> None:
        self.tl, self.model, self.style, self.rng = tl, model, style, rng
        self.motion = motion
        self.sk = model.skeleton
        self.t_n, self.fps = tl.n, tl.fps
        self.noise_pos = noise_pos
        self.rad = np.radians(noise_deg)
        self.diag: dict[str, np.ndarray] = {}
        phi, amp = tl["phi"], tl["amp"]
        self.amp, self.c1, self.s1 = amp, np.cos(np.pi * phi), np.sin(np.pi * phi)
        self.yaw = tl["yaw"]
        self.yaw_osc = 0.07 * amp * self.c1
        self.rz_yaw = rot_z(self.yaw)

    def rnoise(self, scale: float = 1.0) -> np.ndarray:
        return rotvec_to_matrix(smooth_noise(self.rng, self.t_n, 3, self.fps, self.rad * scale,
                                             0.8))

    def trunk_and_legs(self) -> None:
        """Pelvis, spine and chest (gait sway, bob, lean, noise), lowered wherever a foothold
        is out of reach; the trunk's forward kinematics."""
        tl, model, sk, n_ = self.tl, self.model, self.sk, self.sk.index
        t_n, fps, rng, amp, s1 = self.t_n, self.fps, self.rng, self.amp, self.s1
        xy, yaw, bend, squat, twist = tl["xy"], self.yaw, tl["bend"], tl["squat"], tl["twist"]
        h = model.leg[0] / 0.44
        yaw_osc = self.yaw_osc
        sway = -0.02 * h * amp * s1
        roll = -0.05 * amp * s1
        bob = -0.008 * h * amp * np.cos(2 * np.pi * tl["phi"])
        lean = self.style.lean * amp + 0.02
        if self.motion.name != V1.name:
            lean = lean + self._walking_pitch(xy, yaw)
        lat = np.stack([-np.sin(yaw), np.cos(yaw)], -1)
        ppos, _, spine_loc, chest_loc = _trunk_from_bend(model, xy + lat * sway[:, None], yaw,
                                                         bend, squat, twist, lean)
        ppos[:, 2] += bob
        ppos += smooth_noise(rng, t_n, 3, fps, self.noise_pos, 1.0)
        prot = matmul(matmul(matmul(rot_z(yaw + yaw_osc),
                                    rot_y(BEND_SHARES[0] * bend + 0.4 * lean)), rot_x(roll)),
                      self.rnoise())
        spine_loc = matmul(rot_y(BEND_SHARES[1] * bend + 0.35 * lean),
                           rot_z(0.5 * twist - 0.5 * yaw_osc))
        self.spine_loc = matmul(spine_loc, self.rnoise())
        chest_loc = matmul(rot_y(BEND_SHARES[2] * bend + 0.25 * lean),
                           rot_z(0.5 * twist - 0.4 * yaw_osc))
        self.chest_loc = matmul(chest_loc, self.rnoise())
        # legs: lower the pelvis wherever a foothold is out of reach
        feet = tl["feet"] + smooth_noise(rng, t_n, 6, fps, 0.15 * self.noise_pos,
                                         1.5).reshape(t_n, 2, 3)
        a_l, b_l = model.leg
        reach = 0.99 * (a_l + b_l)
        if self.motion.walk_leg_reach < 0.99:  # knees bent while walking (no straight-knee
            reach = (0.99 - (0.99 - self.motion.walk_leg_reach) * amp) * (a_l + b_l)  # snap)
            reach = reach[:, None]
        hip_off = np.stack([sk.offsets[n_("l_thigh")], sk.offsets[n_("r_thigh")]])
        hips = ppos[:, None] + np.einsum("tij,kj->tki", prot, hip_off)
        dxy = np.linalg.norm(hips[..., :2] - feet[..., :2], axis=-1)
        allowed = feet[..., 2] + np.sqrt(np.maximum(reach**2 - dxy**2, 0.0))
        need = np.maximum(hips[..., 2] - allowed, 0.0)
        if self.motion.foot_roll:  # a swinging leg bends: only feet on the floor hold the hips
            need = need * (1.0 - tl["feet_swing"])
        need = need.max(axis=1)
        w = max(1, int(self.motion.drop_window_s * fps))
        padded = np.pad(need, w, mode="edge")
        win = np.lib.stride_tricks.sliding_window_view(padded, 2 * w + 1).max(axis=1)
        drop = np.maximum(gaussian_smooth(win, self.motion.drop_smooth_s * fps), need)
        if self.motion.impact_m > 0.0:
            drop = drop + self._heel_strike_jolt()
        ppos[:, 2] -= drop
        hips[..., 2] -= drop[:, None]
        self.ppos, self.feet, self.hips = ppos, feet, hips
        self.clav = {n_("l_shoulder"): self.rnoise(0.7), n_("r_shoulder"): self.rnoise(0.7)}
        self.glob, self.pos = trunk(model, ppos, prot, self.spine_loc, self.chest_loc,
                                    self.clav)

    def _heel_strike_jolt(self) -> np.ndarray:
        """(T,) pelvis lowering of ``impact_m`` at each landing (a foot's swing ends), a
        gaussian of ``impact_s`` just after it: the loading response."""
        swing = self.tl["feet_swing"]
        lands = np.flatnonzero(((swing[:-1] > 0.5) & (swing[1:] < 0.5)).any(axis=1)) + 1
        t = np.arange(self.t_n) / self.fps
        out = np.zeros(self.t_n)
        sd = self.motion.impact_s
        for f in lands:
            c = f / self.fps + sd
            lo, hi = max(0, f - int(4 * sd * self.fps)), min(self.t_n, f + int(6 * sd * self.fps))
            out[lo:hi] += self.motion.impact_m * np.exp(-0.5 * ((t[lo:hi] - c) / sd) ** 2)
        return out

    def _walking_pitch(self, xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """The trunk pitch a style adds while walking: an offset, a lean into the forward
        acceleration (rad per m/s^2, smoothed over 0.1 s) and an oscillation once per step."""
        m, fps, amp = self.motion, self.fps, self.amp
        vel = np.gradient(xy, axis=0) * fps
        acc = np.gradient(vel, axis=0) * fps
        a_fwd = gaussian_smooth(acc[:, 0] * np.cos(yaw) + acc[:, 1] * np.sin(yaw), 0.1 * fps)
        osc = np.cos(2 * np.pi * self.tl["phi"])
        return m.lean_offset * amp + m.lean_per_accel * a_fwd + m.pitch_osc * amp * osc

    def head(self) -> None:
        """Neck and head look at the gaze point."""
        sk, n_, glob, pos, fps = self.sk, self.sk.index, self.glob, self.pos, self.fps
        chest_g = glob[n_("chest")]
        neck_pos = pos[n_("chest")] + apply(chest_g, sk.offsets[n_("neck")])
        v = np.einsum("tji,tj->ti", chest_g, self.tl["gaze"] - neck_pos)
        g_yaw = np.clip(np.arctan2(v[:, 1], v[:, 0]), -1.1, 1.1)
        g_pitch = np.clip(np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1])), -0.4, 0.9)
        g_yaw, g_pitch = gaussian_smooth(g_yaw, 0.08 * fps), gaussian_smooth(g_pitch, 0.08 * fps)
        local = {
            n_("spine"): self.spine_loc, n_("chest"): self.chest_loc, **self.clav,
            n_("neck"): matmul(matmul(rot_z(0.4 * g_yaw), rot_y(0.4 * g_pitch)), self.rnoise()),
            n_("head"): matmul(matmul(rot_z(0.6 * g_yaw), rot_y(0.6 * g_pitch)), self.rnoise()),
        }
        _fk_chain(sk, self.ppos, glob, pos, local, [n_("neck"), n_("head")])

    def object_poses(self, objects: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """Each object's pose: a blend of its world pose and its pose carried by the pelvis."""
        tl, yaw = self.tl, self.yaw
        obj_pos, obj_yaw = [], []
        for o in objects:
            c = tl[f"{o}.c"]
            carried = self.ppos + np.einsum("tij,tj->ti", self.rz_yaw, tl[f"{o}.lpos"])
            wy = tl[f"{o}.wyaw"]
            obj_pos.append(tl[f"{o}.wpos"] + c[:, None] * (carried - tl[f"{o}.wpos"]))
            obj_yaw.append(wy + c * wrap_angle(yaw + tl[f"{o}.lyaw"] - wy))
        return (np.array(obj_pos) if objects else np.zeros((0, self.t_n, 3)),
                np.array(obj_yaw) if objects else np.zeros((0, self.t_n)))

    def arm(self, hand: str, side: float, objects: list[str], obj_pos: np.ndarray,
            obj_yaw: np.ndarray, shift: np.ndarray, count: np.ndarray) -> None:
        """One arm: the wrist's target (free swing, or the grip on its object), pulled back
        into reach (the pull is added to ``shift`` of the held object), then two-bone IK."""
        tl, sk, n_, t_n, fps = self.tl, self.sk, self.sk.index, self.t_n, self.fps
        a_a, b_a = self.model.arm
        frames = np.arange(t_n)
        ua = self.pos[n_(f"{hand}_upper_arm")]
        r = 0.95 * (a_a + b_a)
        swing_x = 0.03 + self.style.arm_swing * self.amp * self.c1 * side
        free_local = np.stack([swing_x, np.full(t_n, side * 0.04),
                               -np.sqrt(np.maximum(r**2 - swing_x**2 - 0.04**2, 0.01))], -1)
        free = ua + np.einsum("tij,tj->ti", self.rz_yaw, free_local)
        obj = tl[f"{hand}.obj"].astype(int)
        grip = tl[f"{hand}.grip"]
        has = obj >= 0
        oi = np.where(has, obj, 0)
        if len(objects):
            op, oy = obj_pos[oi, frames], obj_yaw[oi, frames]
            on_obj = op + np.einsum("tij,tj->ti", rot_z(oy), grip)
            goal = np.where(has[:, None], on_obj, grip)
        else:
            goal = grip
        decoy, commit, wgt = tl[f"{hand}.decoy"], tl[f"{hand}.commit"], tl[f"{hand}.w"]
        goal = decoy + commit[:, None] * (goal - decoy)
        # blend the offsets from the shoulder (stays within reach when both ends are)
        target = free + wgt[:, None] * (goal - free)
        target = target + smooth_noise(self.rng, t_n, 3, fps, self.noise_pos, 0.8)
        off = target - ua
        dist = np.linalg.norm(off, axis=1)
        limit = 0.985 * (a_a + b_a)
        scale = np.minimum(1.0, limit / np.maximum(dist, 1e-9))
        correction = off * (scale - 1.0)[:, None]
        target = target + correction
        if len(objects):
            carried_c = np.array([tl[f"{o}.c"] for o in objects])[oi, frames]
            held = has & (wgt > 0.5) & (carried_c > 1e-3)
            shift[oi[held], frames[held]] += correction[held]
            count[oi[held], frames[held]] += 1
        pole = np.einsum("tij,j->ti", self.rz_yaw,
                         normalize(np.array([ELBOW_POLE[0], side * ELBOW_POLE[1], ELBOW_POLE[2]])))
        u, f, nrm, miss = two_bone_ik(ua, target, a_a, b_a, pole)
        u0 = normalize(sk.offsets[n_(f"{hand}_forearm")])
        f0 = normalize(sk.offsets[n_(f"{hand}_hand")])
        n0 = np.array([0.0, 0.0, -side])
        glob = self.glob
        glob[n_(f"{hand}_upper_arm")] = aligning_rotation(u0, n0, u, nrm)
        glob[n_(f"{hand}_forearm")] = aligning_rotation(f0, n0, f, nrm)
        glob[n_(f"{hand}_hand")] = glob[n_(f"{hand}_forearm")]
        self.diag[f"{hand}_wrist_target"] = target
        self.diag[f"{hand}_wrist_miss"] = miss
        self.diag[f"{hand}_wrist_pull"] = np.linalg.norm(correction, axis=1)

    def leg(self, k: int, hand: str) -> None:
        """Leg ``k`` (side ``hand``): two-bone IK from the hip to its foothold."""
        tl, sk, n_, glob = self.tl, self.sk, self.sk.index, self.glob
        a_l, b_l = self.model.leg
        fy, fp = tl["feet_yaw"][:, k], tl["feet_pitch"][:, k]
        pole = np.stack([np.cos(fy), np.sin(fy), np.zeros(self.t_n)], -1)
        u, f, nrm, miss = two_bone_ik(self.hips[:, k], self.feet[:, k], a_l, b_l, pole,
                                      self.motion.leg_soft_reach)
        u0 = normalize(sk.offsets[n_(f"{hand}_shin")])
        f0 = normalize(sk.offsets[n_(f"{hand}_foot")])
        n0 = np.array([0.0, 1.0, 0.0])
        glob[n_(f"{hand}_thigh")] = aligning_rotation(u0, n0, u, nrm)
        glob[n_(f"{hand}_shin")] = aligning_rotation(f0, n0, f, nrm)
        glob[n_(f"{hand}_foot")] = matmul(rot_z(fy), rot_y(fp))
        glob[n_(f"{hand}_toe")] = glob[n_(f"{hand}_foot")]
        self.diag[f"{hand}_ankle_target"] = self.feet[:, k]
        self.diag[f"{hand}_ankle_miss"] = miss

    def clip(self) -> Clip:
        """The clip: every joint's rotation relative to its parent."""
        sk, glob = self.sk, self.glob
        rotations = np.empty((self.t_n, sk.n_joints, 3, 3))
        rotations[:, 0] = glob[0]
        for j in range(1, sk.n_joints):
            rotations[:, j] = matmul(np.swapaxes(glob[sk.parents[j]], -1, -2), glob[j])
        return Clip(sk, self.fps, self.ppos, rotations)

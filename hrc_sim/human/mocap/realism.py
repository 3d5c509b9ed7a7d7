"""Motion realism measures, computed the same way on synthetic sessions and on real mocap.

Every measure takes a :class:`Motion`: the 17 keypoints of
:data:`~hrc_sim.human.mocap.skeleton.KEYPOINTS`, resampled to :data:`RATE` and low-passed, so any
capture rate is differentiated alike. Walking, steps, foot sliding, joint derivatives, reaches,
trunk pitch and the Fréchet distance; every definition and threshold: docs/design.md §9.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg
from scipy.ndimage import minimum_filter1d

from hrc_sim.human.mocap.gait import gaussian_smooth
from hrc_sim.human.mocap.skeleton import KEYPOINTS

RATE = 100.0
SMOOTH_S = 0.02
SPEED_STEP_S = 0.1
MOVING_V = 0.2
WALK_V = 0.5
BOUT_MIN_S = 1.0
SWING_V = 0.3
SWING_MIN_S = 0.15
STEP_S = (0.25, 1.2)
CONTACT_M = 0.02
FLOOR_PERCENTILE = 1.0
FLOOR_WINDOW_S = 2.0
REACH_START_V = 0.15
REACH_PEAK_V = 0.4
REACH_S = (0.3, 2.5)
REACH_PELVIS_V = 0.25
REACH_STRAIGHT = 0.7
REACH_SPLIT = 0.5
REACH_REST = 0.2
MIN_JERK_PEAK_OVER_MEAN = 1.875

BODY_PARTS: dict[str, tuple[str, ...]] = {
    "trunk": ("hips", "spine", "head", "l_upper_arm", "r_upper_arm"),
    "arms": ("l_forearm", "l_hand", "r_forearm", "r_hand"),
    "legs": ("l_shin", "l_foot", "l_toe", "r_shin", "r_foot", "r_toe"),
}
"""Keypoints per body part for the derivative percentiles (the hip joints move with the pelvis
and are left to ``hips``)."""

FEET = {"l": ("l_foot", "l_toe"), "r": ("r_foot", "r_toe")}

_K = {name: i for i, name in enumerate(KEYPOINTS)}


@dataclass(frozen=True)
class Motion:
    """Keypoints (T, 17, 3), metres, z up, at ``fps`` after :func:`prepare`; ``name`` for tables.

    ``raw`` is the same motion resampled but not low-passed (the reach profiles use it: a
    low-pass widens a rest-to-rest speed profile's tails and so lowers its mean speed)."""

    kp: np.ndarray
    fps: float
    name: str = "<motion>"
    raw: np.ndarray | None = None

    def joint(self, name: str) -> np.ndarray:
        """(T, 3) positions of one keypoint."""
        return self.kp[:, _K[name]]

    @property
    def pelvis(self) -> np.ndarray:
        """(T, 3) hip-joint midpoint."""
        return 0.5 * (self.joint("l_thigh") + self.joint("r_thigh"))

    @property
    def duration_s(self) -> float:
        return self.kp.shape[0] / self.fps


def resample(x: np.ndarray, fps: float, rate: float = RATE) -> np.ndarray:
    """Linear resampling along axis 0 from ``fps`` to ``rate`` over the clip's span."""
    n = x.shape[0]
    t_src = np.arange(n) / fps
    t_new = np.arange(int(np.floor(t_src[-1] * rate + 1e-9)) + 1) / rate
    flat = x.reshape(n, -1)
    out = np.empty((len(t_new), flat.shape[1]))
    for c in range(flat.shape[1]):
        out[:, c] = np.interp(t_new, t_src, flat[:, c])
    return out.reshape((len(t_new),) + x.shape[1:])


def prepare(kp: np.ndarray, fps: float, name: str = "<motion>", rate: float = RATE,
            smooth_s: float = SMOOTH_S) -> Motion:
    """Keypoints (T, 17, 3) at ``fps`` -> a :class:`Motion` at ``rate``, low-passed."""
    kp = np.asarray(kp, dtype=np.float64)
    if kp.ndim != 3 or kp.shape[1:] != (len(KEYPOINTS), 3):
        raise ValueError(f"{name}: keypoints must be (T, {len(KEYPOINTS)}, 3), got {kp.shape}")
    if kp.shape[0] < 3:
        raise ValueError(f"{name}: needs at least 3 frames, got {kp.shape[0]}")
    x = resample(kp, fps, rate) if abs(fps - rate) > 1e-6 * rate else kp.copy()
    return Motion(gaussian_smooth(x, smooth_s * rate), float(rate), name, x)


def derivative(x: np.ndarray, fps: float, order: int = 1) -> np.ndarray:
    """``order``-th time derivative along axis 0 by repeated central differences."""
    for _ in range(order):
        x = np.gradient(x, axis=0) * fps
    return x


# --- walking ------------------------------------------------------------------------------------

def pelvis_speed(m: Motion, step_s: float = SPEED_STEP_S) -> np.ndarray:
    """(T,) horizontal pelvis speed over ``step_s`` steps (centred; ends use one-sided steps)."""
    p = m.pelvis[:, :2]
    h = max(1, int(round(0.5 * step_s * m.fps)))
    idx = np.arange(len(p))
    a, b = np.clip(idx - h, 0, len(p) - 1), np.clip(idx + h, 0, len(p) - 1)
    dt = np.maximum(b - a, 1) / m.fps
    return np.linalg.norm(p[b] - p[a], axis=1) / dt


def walking_speed(m: Motion, v_min: float = MOVING_V) -> dict[str, float]:
    """Median and 95th percentile of the 0.1 s pelvis speed over samples above ``v_min``."""
    v = pelvis_speed(m)
    v = v[v > v_min]
    if v.size == 0:
        return {"median": float("nan"), "p95": float("nan"), "moving_s": 0.0}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "moving_s": v.size / m.fps}


def walking_bouts(m: Motion, v_min: float = WALK_V, min_s: float = BOUT_MIN_S
                  ) -> list[tuple[int, int]]:
    """Frame ranges [a, b) where the pelvis walks faster than ``v_min`` for ``min_s`` or more."""
    moving = np.concatenate([[False], pelvis_speed(m) > v_min, [False]])
    edges = np.flatnonzero(np.diff(moving.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)
            if b - a >= min_s * m.fps]


def walking_mask(m: Motion) -> np.ndarray:
    """(T,) True on the frames of walking bouts."""
    mask = np.zeros(m.kp.shape[0], dtype=bool)
    for a, b in walking_bouts(m):
        mask[a:b] = True
    return mask


def landings(m: Motion, v_swing: float = SWING_V, min_s: float = SWING_MIN_S
             ) -> list[tuple[int, int]]:
    """(frame, foot) of every foot landing, in time order: the end of a stretch of at least
    ``min_s`` where the toe joint moves horizontally faster than ``v_swing`` (foot 0 left, 1
    right). The toe joint, not the ankle: a rolling foot's ankle moves on the ground (heel
    strike, heel-off), its toe joint hardly does."""
    out = []
    for foot, name in enumerate(("l_toe", "r_toe")):
        v = np.linalg.norm(derivative(m.joint(name)[:, :2], m.fps), axis=1)
        moving = np.concatenate([[False], v > v_swing, [False]])
        edges = np.flatnonzero(np.diff(moving.astype(np.int8)))
        out += [(int(b) - 1, foot) for a, b in zip(edges[::2], edges[1::2], strict=True)
                if b - a >= min_s * m.fps and b < len(v)]
    return sorted(out)


def steps(m: Motion) -> list[dict[str, float]]:
    """Walking steps: consecutive landings of opposite feet 0.25-1.2 s apart with the pelvis
    faster than :data:`WALK_V` between them. Per step: ``speed`` (pelvis path / time),
    ``cadence`` (60 / step time, steps/min), ``step_length`` (pelvis path length over the step)
    and ``walk_ratio`` (step length / cadence)."""
    land = landings(m)
    p = m.pelvis[:, :2]
    path = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    out = []
    for (f0, foot0), (f1, foot1) in zip(land[:-1], land[1:], strict=True):
        dt = (f1 - f0) / m.fps
        if foot0 == foot1 or not STEP_S[0] <= dt <= STEP_S[1]:
            continue
        speed = (path[f1] - path[f0]) / dt
        if speed < WALK_V:
            continue
        length = float(path[f1] - path[f0])
        cadence = 60.0 / dt
        out.append({"speed": float(speed), "cadence": cadence, "step_length": length,
                    "walk_ratio": length / cadence, "frame": f1})
    return out


# --- feet ---------------------------------------------------------------------------------------

def lowest_foot_point(m: Motion, side: str, floor_window_s: float | None = FLOOR_WINDOW_S
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(T,) height above the floor and (T,) horizontal speed of one foot's lowest point.

    The point is whichever of the foot's ankle and toe is lower in that frame; the floor is the
    lowest height of that point within ``floor_window_s`` around the frame (a rolling minimum),
    or its 1st percentile over the whole clip when ``floor_window_s`` is None."""
    pts = np.stack([m.joint(n) for n in FEET[side]], axis=1)  # (T, P, 3)
    low = np.argmin(pts[:, :, 2], axis=1)
    rows = np.arange(len(pts))
    height = pts[rows, low, 2]
    speed = np.linalg.norm(derivative(pts[:, :, :2], m.fps), axis=2)[rows, low]
    if floor_window_s is None:
        floor = np.percentile(height, FLOOR_PERCENTILE)
    else:
        floor = minimum_filter1d(height, max(1, int(round(floor_window_s * m.fps))),
                                 mode="nearest")
    return height - floor, speed


def foot_sliding(m: Motion, frames: np.ndarray | None = None, contact_m: float = CONTACT_M,
                 floor_window_s: float | None = FLOOR_WINDOW_S) -> dict[str, float]:
    """Median (and p90) horizontal speed, m/s, of each foot's lowest point while it is within
    ``contact_m`` of the floor (:func:`lowest_foot_point`), and the share of foot-frames in
    contact; ``frames`` (bool mask) restricts the frames."""
    speeds, n_contact, n_total = [], 0, 0
    for side in FEET:
        height, speed = lowest_foot_point(m, side, floor_window_s)
        contact = height < contact_m
        if frames is not None:
            contact &= frames
        n_total += int(frames.sum()) if frames is not None else len(height)
        speeds.append(speed[contact])
        n_contact += int(contact.sum())
    v = np.concatenate(speeds)
    if v.size == 0:
        return {"median": float("nan"), "p90": float("nan"), "contact_share": 0.0}
    return {"median": float(np.median(v)), "p90": float(np.percentile(v, 90)),
            "contact_share": n_contact / max(n_total, 1)}


# --- joint derivatives --------------------------------------------------------------------------

def derivative_percentiles(m: Motion, frames: np.ndarray | None = None,
                           q: tuple[float, ...] = (50, 95, 99)) -> dict[str, dict[str, float]]:
    """``{part: {"speed_p50": .., "acc_p95": .., "jerk_p99": ..}}`` over ``frames``."""
    out: dict[str, dict[str, float]] = {}
    for part, names in BODY_PARTS.items():
        x = m.kp[:, [_K[n] for n in names]]
        row = {}
        for order, label in ((1, "speed"), (2, "acc"), (3, "jerk")):
            mag = np.linalg.norm(derivative(x, m.fps, order), axis=2)
            mag = (mag if frames is None else mag[frames]).ravel()
            for p in q:
                row[f"{label}_p{int(p)}"] = float(np.percentile(mag, p)) if mag.size else \
                    float("nan")
        out[part] = row
    return out


# --- reaches ------------------------------------------------------------------------------------

def min_jerk_speed(tau: np.ndarray) -> np.ndarray:
    """Speed of a minimum-jerk rest-to-rest movement of unit length and duration at ``tau``."""
    tau = np.clip(tau, 0.0, 1.0)
    return 30.0 * tau ** 2 * (1.0 - tau) ** 2


def reach_profile(speed: np.ndarray, fps: float) -> dict[str, float]:
    """Peak/mean, time to peak (fraction) and bell-shape R^2 of one rest-to-rest speed profile.

    ``speed`` runs from one rest frame to the next (both included); the movement lies strictly
    between them (a central difference is already non-zero one frame before a movement starts),
    so its duration is two frames less than the profile's span."""
    n = len(speed)
    duration = (n - 3) / fps
    mean = float(np.trapezoid(speed, dx=1.0 / fps)) / duration
    peak = float(speed.max())
    tau = (np.arange(n) - 1.0) / max(n - 3, 1)
    ref = min_jerk_speed(tau) / MIN_JERK_PEAK_OVER_MEAN
    y = speed / peak
    r2 = 1.0 - float(np.sum((y - ref) ** 2) / np.sum((y - y.mean()) ** 2))
    return {"peak_over_mean": peak / mean, "time_to_peak": float(tau[np.argmax(speed)]),
            "bell_r2": r2, "duration_s": duration, "peak_v": peak}


def _extend_to_rest(v: np.ndarray, i: int, step: int) -> int:
    """From index ``i``, walk by ``step`` while the speed keeps falling; the last index."""
    while 0 <= i + step < len(v) and v[i + step] < v[i]:
        i += step
    return i


def _split_at_dips(v: np.ndarray, a: int, b: int) -> list[tuple[int, int]]:
    """[a, b) split at its deepest interior local minimum while that dips below
    :data:`REACH_SPLIT` of the smaller of the peaks on its two sides (two movements in a row)."""
    if b - a < 5:
        return [(a, b)]
    x = v[a:b]
    inner = np.flatnonzero((x[1:-1] <= x[:-2]) & (x[1:-1] <= x[2:])) + 1
    best, depth = None, 1.0
    for i in inner:
        ratio = x[i] / min(x[:i].max(), x[i + 1:].max())
        if ratio < REACH_SPLIT and ratio < depth:
            best, depth = int(i), ratio
    if best is None:
        return [(a, b)]
    return _split_at_dips(v, a, a + best + 1) + _split_at_dips(v, a + best, b)


def reaches(m: Motion) -> list[dict[str, float]]:
    """Point-to-point hand movements with the body nearly still (docs/design.md §9)."""
    out = []
    pv = pelvis_speed(m)
    kp = m.kp if m.raw is None else m.raw
    for side in ("l", "r"):
        hand = kp[:, _K[f"{side}_hand"]]
        v = np.linalg.norm(derivative(hand, m.fps), axis=1)
        above = np.concatenate([[False], v > REACH_START_V, [False]])
        edges = np.flatnonzero(np.diff(above.astype(np.int8)))
        pieces = [p for a, b in zip(edges[::2], edges[1::2], strict=True)
                  for p in _split_at_dips(v, int(a), int(b))]
        for a, b in pieces:
            if v[a:b].max() < REACH_PEAK_V:
                continue
            s = _extend_to_rest(v, a, -1)
            e = _extend_to_rest(v, b - 1, +1)
            dur = (e - s - 2) / m.fps
            if not REACH_S[0] <= dur <= REACH_S[1]:
                continue
            if max(v[s], v[e]) > REACH_REST * v[s:e + 1].max():
                continue  # cut out of a longer movement, not from rest to rest
            if np.median(pv[s:e + 1]) > REACH_PELVIS_V:
                continue
            seg = hand[s:e + 1]
            length = float(np.sum(np.linalg.norm(np.diff(seg, axis=0), axis=1)))
            if np.linalg.norm(seg[-1] - seg[0]) < REACH_STRAIGHT * length:
                continue
            row = reach_profile(v[s:e + 1], m.fps)
            row.update(side=side, start_s=s / m.fps, frames=(int(s), int(e)), length_m=length)
            out.append(row)
    return out


# --- posture ------------------------------------------------------------------------------------

def trunk_pitch(m: Motion) -> np.ndarray:
    """(T,) forward trunk lean in degrees (pelvis -> shoulder midpoint vs vertical)."""
    up = 0.5 * (m.joint("l_upper_arm") + m.joint("r_upper_arm")) - m.pelvis
    left = m.joint("l_thigh") - m.joint("r_thigh")
    fwd = np.cross(left, np.array([0.0, 0.0, 1.0]))
    fwd[:, 2] = 0.0
    fwd /= np.maximum(np.linalg.norm(fwd, axis=1, keepdims=True), 1e-9)
    return np.degrees(np.arctan2(np.sum(up * fwd, axis=1), up[:, 2]))


# --- latent-space distance ----------------------------------------------------------------------

def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Fréchet distance between gaussian fits of two sample sets (N, D) and (M, D)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or min(len(a), len(b)) < 2:
        raise ValueError(f"frechet_distance: need (N, D) and (M, D) sets, got {a.shape}, "
                         f"{b.shape}")
    mu1, mu2 = a.mean(0), b.mean(0)
    s1, s2 = np.atleast_2d(np.cov(a, rowvar=False)), np.atleast_2d(np.cov(b, rowvar=False))
    covmean = linalg.sqrtm(s1 @ s2)
    if not np.isfinite(covmean).all():
        eps = 1e-6 * np.eye(len(s1))
        covmean = linalg.sqrtm((s1 + eps) @ (s2 + eps))
    covmean = np.real(covmean)
    return float(np.sum((mu1 - mu2) ** 2) + np.trace(s1 + s2 - 2.0 * covmean))


# --- all of it ----------------------------------------------------------------------------------

def measure(m: Motion) -> dict:
    """Every measure of one motion (NaN where it has no walking bout or no reach)."""
    walk = walking_mask(m)
    walk_steps = steps(m)
    pitch = trunk_pitch(m)
    nan = float("nan")
    return {
        "name": m.name, "seconds": m.duration_s, "walking_s": float(walk.sum() / m.fps),
        "walking_speed": walking_speed(m),
        "steps": walk_steps,
        "foot_sliding_walking": foot_sliding(m, walk) if walk.any() else
        {"median": nan, "p90": nan, "contact_share": 0.0},
        "foot_sliding_all": foot_sliding(m),
        "foot_sliding_walking_clip_floor": foot_sliding(m, walk, floor_window_s=None)
        if walk.any() else {"median": nan, "p90": nan, "contact_share": 0.0},
        "derivatives_walking": derivative_percentiles(m, walk),  # NaN without a walk
        "trunk_pitch_walking": float(np.median(pitch[walk])) if walk.any() else nan,
        "trunk_pitch_swing_walking": float(np.percentile(pitch[walk], 95)
                                           - np.percentile(pitch[walk], 5)) if walk.any() else nan,
        "reaches": reaches(m),
    }

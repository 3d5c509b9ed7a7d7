"""Locomotion building blocks: smooth paths, speed profiles, footstep schedules, foot tracks.

The gait model: a continuous gait phase ``phi`` counts steps; during step k (``floor(phi) = k``)
foot ``k % 2`` (0 = left, 1 = right) swings while ``phi`` runs from k + 0.07 to k + 0.93, so both
feet are on the ground for 14 % of each step. A foot lands where the pelvis will be at its
mid-stance (half a step later) plus half the step width to its side, and stays there, exactly,
until it lifts again: the stance foot is planted by construction. Cadence rises with speed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hrc_sim.human.mocap.rotations import norm

SWING_START, SWING_END = 0.07, 0.93


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Minimum-jerk blend 0 -> 1 for u in [0, 1] (clipped outside): zero speed and acceleration
    at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u * u)


def swing_progress(u: np.ndarray, start: float = 0.1, end: float = 0.96, ramp: float = 0.25
                   ) -> np.ndarray:
    """Horizontal progress 0 -> 1 of a swinging foot over swing time u in [0, 1].

    The foot moves only within [start, end] (it rises before moving forward, toe-off, and sets
    down after, heel strike) with a trapezoidal speed whose ramps are sine-squared and take
    ``ramp`` of the window each: a peak speed of 1/(1 - ramp) times the mean, like a real
    swing, rather than min-jerk's 1.875.
    """
    x = np.clip((np.asarray(u, dtype=np.float64) - start) / (end - start), 0.0, 1.0)

    def f(y: np.ndarray) -> np.ndarray:
        y = np.minimum(y, ramp)
        return y / 2 - ramp / (2 * np.pi) * np.sin(np.pi * y / ramp)

    mid = np.clip(x - ramp, 0.0, 1.0 - 2 * ramp)
    total = 1.0 - ramp
    out = np.where(x <= 1.0 - ramp, f(x) + mid, total - f(1.0 - x))
    return out / total


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def smooth_noise(rng: np.random.Generator, n: int, dims: int, fps: float, sigma: float,
                 corr_s: float = 0.6) -> np.ndarray:
    """Slowly varying gaussian noise (n, dims): knots every ``corr_s`` s, linearly interpolated
    and box-filtered over ``corr_s`` (C1-smooth), scaled to standard deviation ``sigma``."""
    if sigma == 0.0 or n == 0:
        return np.zeros((n, dims))
    step = max(2, int(round(corr_s * fps)))
    n_knots = n // step + 3
    knots = rng.standard_normal((n_knots, dims))
    t = np.arange(n + step) / step
    lin = np.stack([np.interp(t, np.arange(n_knots), knots[:, d]) for d in range(dims)], 1)
    c = np.cumsum(np.vstack([np.zeros((1, dims)), lin]), axis=0)
    box = (c[step:] - c[:-step]) / step
    out = box[:n]
    # box filtering of a linear interpolation of unit gaussians keeps about 0.72 of the std
    return out * (sigma / 0.72)


@dataclass
class Path2D:
    """A smooth planar path sampled every ``spacing`` metres of arc length."""

    points: np.ndarray  # (M, 2)
    s: np.ndarray  # (M,) arc length
    heading: np.ndarray  # (M,) tangent angle, unwrapped

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points (..., 2) and headings (...) at arc lengths ``s`` (clipped to the path)."""
        s = np.clip(s, 0.0, self.length)
        x = np.interp(s, self.s, self.points[:, 0])
        y = np.interp(s, self.s, self.points[:, 1])
        return np.stack([x, y], -1), np.interp(s, self.s, self.heading)


def smooth_path(route: list[np.ndarray], spacing: float = 0.01, sigma_m: float = 0.12
                ) -> Path2D:
    """A smooth path through a polyline's neighbourhood: Chaikin corner cutting, then a gaussian
    of ``sigma_m`` metres of arc length (bounded curvature), resampled by arc length. Both
    endpoints are kept exactly."""
    pts = np.asarray(route, dtype=np.float64)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6])
    pts = pts[keep]
    for _ in range(4):
        if len(pts) < 3:
            break
        q = 0.75 * pts[:-1] + 0.25 * pts[1:]
        r = 0.25 * pts[:-1] + 0.75 * pts[1:]
        mid = np.empty((2 * len(q), 2))
        mid[0::2], mid[1::2] = q, r
        pts = np.vstack([pts[:1], mid[1:-1], pts[-1:]])
    xy = pts
    for smooth in (True, False):
        seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        n = max(2, int(np.ceil(s[-1] / spacing)) + 1)
        ss = np.linspace(0.0, s[-1], n)
        xy = np.stack([np.interp(ss, s, xy[:, 0]), np.interp(ss, s, xy[:, 1])], -1)
        if smooth:
            xy = gaussian_smooth(xy, min(sigma_m / spacing, 0.25 * n))
    d = np.gradient(xy, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    return Path2D(xy, ss, heading)


def gaussian_smooth(x: np.ndarray, sigma_frames: float) -> np.ndarray:
    """Gaussian filter along axis 0 with odd-symmetric padding (end values are kept)."""
    if sigma_frames < 0.5 or len(x) < 3:
        return x
    r = int(3 * sigma_frames)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_frames) ** 2)
    k /= k.sum()
    r = min(r, len(x) - 1)
    k = k[len(k) // 2 - r: len(k) // 2 + r + 1]
    k /= k.sum()
    head = 2 * x[:1] - x[1: r + 1][::-1]
    tail = 2 * x[-1:] - x[-r - 1: -1][::-1]
    xp = np.concatenate([head, x, tail])
    windows = np.lib.stride_tricks.sliding_window_view(xp, len(k), axis=0)
    return np.einsum("...l,l->...", windows, k)  # k is symmetric; np.convolve would use BLAS


def speed_profile(length: float, v_cruise: float, accel: float, fps: float,
                  dips: tuple[tuple[float, float, float], ...] = ()) -> np.ndarray:
    """Arc length per frame s(t) from rest to rest along ``length`` metres.

    Speed is limited by the cruise speed, by constant acceleration from the start and
    deceleration to the end, and by ``dips`` (arc length, half width m, speed factor): a
    hesitation slows the walk there. The result is smoothed over 0.12 s.
    """
    m = max(50, int(length / 0.002))
    s = np.linspace(0.0, length, m)
    v = np.minimum(v_cruise, np.sqrt(2 * accel * s + 0.04))
    v = np.minimum(v, np.sqrt(2 * accel * (length - s) + 0.04))
    for centre, width, factor in dips:
        v = v * (1.0 - (1.0 - factor) * np.exp(-0.5 * ((s - centre) / width) ** 2))
    dt = np.diff(s) / (0.5 * (v[1:] + v[:-1]))
    t = np.concatenate([[0.0], np.cumsum(dt)])
    n = max(2, int(np.ceil(t[-1] * fps)) + 1)
    tf = np.linspace(0.0, t[-1], n)
    out = gaussian_smooth(np.interp(tf, t, s), 0.12 * fps)
    out[0], out[-1] = 0.0, length
    return np.maximum.accumulate(np.clip(out, 0.0, length))


@dataclass
class Step:
    """One foot's swing: lift and land frame, where to, and the foot's yaw there."""

    foot: int
    lift: int
    land: int
    pos: np.ndarray  # (2,) landing point
    yaw: float


def gait_phase(speed: np.ndarray, fps: float, cadence: float, v_cruise: float,
               min_steps: int = 2) -> np.ndarray:
    """Step count phi per frame (0 at the first frame, an integer N >= min_steps at the last).

    The cadence (steps/s) scales from 55 % at standstill to 100 % at cruise speed."""
    f = cadence * (0.55 + 0.45 * np.clip(speed / v_cruise, 0.0, 1.0))
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) / fps)])
    n_steps = max(min_steps, int(round(phi[-1])))
    return phi * (n_steps / max(phi[-1], 1e-9))


def walk_ratio_phase(speed: np.ndarray, fps: float, step_length: float, v_cruise: float,
                     min_steps: int = 2) -> np.ndarray:
    """Step count phi per frame from a constant walk ratio (motion style v2).

    People keep step length / cadence nearly constant over their walking speeds, so cadence
    f = sqrt(v / w) with w = step_length^2 / v_cruise (steps/s; ``step_length`` at cruise).
    The walk takes as many steps as that gives, rounded (at least ``min_steps``), and phi is
    rescaled to end on that integer.
    """
    w = step_length**2 / v_cruise
    f = np.sqrt(np.maximum(speed, 0.0) / w)
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) / fps)])
    n_steps = max(min_steps, int(round(phi[-1])))
    return phi * (n_steps / max(phi[-1], 1e-9))


def schedule_steps(phi: np.ndarray, first_foot: int, foothold: Callable) -> list[Step]:
    """Steps of one walk: step k swings foot (first_foot + k) % 2 between phi = k+0.07 and k+0.93.

    ``foothold(k, phi_mid, foot) -> (pos (2,), yaw)`` gives the landing point of step k, for a
    foot whose mid-stance falls at gait phase ``phi_mid`` (clipped to the walk's end).
    """
    n_steps = int(round(phi[-1]))
    frames = np.arange(len(phi))
    steps = []
    for k in range(n_steps):
        lift = int(np.searchsorted(phi, k + SWING_START))
        land = int(np.searchsorted(phi, k + SWING_END))
        land = min(max(land, lift + 2), len(phi) - 1)
        foot = (first_foot + k) % 2
        pos, yaw = foothold(k, min(k + 1.5, float(n_steps)), foot)
        steps.append(Step(foot, int(frames[min(lift, len(phi) - 1)]), land, pos, yaw))
    return steps


def foot_tracks(n: int, start_pos: np.ndarray, start_yaw: np.ndarray, steps: list[Step],
                ankle_height: float, clearance: float, pitch_amp: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame ankle positions (n, 2, 3), yaws (n, 2), pitches (n, 2) and the end state.

    A foot is exactly still between its steps; during a swing it lifts by ``clearance`` (sine
    profile), moves forward with :func:`swing_progress`, and pitches toe-down then toe-up.
    Returns (pos, yaw, pitch, end_pos (2, 2), end_yaw (2,)).
    """
    pos = np.zeros((n, 2, 3))
    yaw = np.zeros((n, 2))
    pitch = np.zeros((n, 2))
    cur_p = np.array(start_pos, dtype=np.float64).reshape(2, 2).copy()
    cur_y = np.array(start_yaw, dtype=np.float64).reshape(2).copy()
    pos[:, :, :2] = cur_p
    pos[:, :, 2] = ankle_height
    yaw[:] = cur_y
    for st in steps:
        f = st.foot
        m = st.land - st.lift
        u = (np.arange(m + 1)) / m
        b = swing_progress(u)[:, None]
        tgt_yaw = cur_y[f] + wrap_angle(st.yaw - cur_y[f])
        sl = slice(st.lift, st.land + 1)
        pos[sl, f, :2] = cur_p[f] + b * (st.pos - cur_p[f])
        dist = float(norm(st.pos - cur_p[f]))
        lift = clearance * min(1.0, 0.75 + dist / 0.6)
        pos[sl, f, 2] = ankle_height + lift * np.sin(np.pi * u) ** 0.7
        yaw[sl, f] = cur_y[f] + b[:, 0] * (tgt_yaw - cur_y[f])
        pitch[sl, f] = pitch_amp * min(1.0, dist / 0.6) * np.sin(2 * np.pi * u)
        pos[st.land + 1:, f, :2] = st.pos
        pos[st.land + 1:, f, 2] = ankle_height
        yaw[st.land + 1:, f] = tgt_yaw
        cur_p[f], cur_y[f] = st.pos, tgt_yaw
    return pos, yaw, pitch, cur_p, cur_y

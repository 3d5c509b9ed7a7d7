"""Small pose helpers of the playback (quaternions w, x, y, z; yaw about the world z axis)."""

from __future__ import annotations

import mujoco
import numpy as np


def quat_z(yaw: np.ndarray) -> np.ndarray:
    yaw = np.asarray(yaw, dtype=float)
    return np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], -1)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw],
                    -1)


def rot_z(yaw: np.ndarray, v: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], -1)


def nlerp(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    b = np.where((np.sum(a * b, -1) < 0)[..., None], -b, b)
    q = (1 - w)[..., None] * a + w[..., None] * b
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def nlerp1(a: np.ndarray, b: np.ndarray, w: float) -> np.ndarray:
    """:func:`nlerp` of two single quaternions at a scalar weight: the same arithmetic (so the
    same numbers to the last bit) without the broadcasting, for the per-frame playback."""
    if (a * b).sum() < 0:
        b = -b
    q = (1 - w) * a + w * b
    return q / np.sqrt((q * q).sum())


def yaw_of(q: np.ndarray) -> float:
    """Heading of a quaternion: the yaw of its x axis projected on the floor."""
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return float(np.arctan2(m[3], m[0]))


def min_jerk(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u ** 3 * (10 - 15 * u + 6 * u ** 2)

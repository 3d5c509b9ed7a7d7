"""Realism figures computed the same way for any clip (ours or real): walking speed, foot skate,
joint speeds.

All take keypoints (T, K, 3) in :data:`~hrc_sim.human.mocap.skeleton.KEYPOINTS` order, metres,
z up. Definitions: docs/design.md §9.
"""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap.gait import gaussian_smooth
from hrc_sim.human.mocap.skeleton import KEYPOINTS

FOOT_JOINTS = ("l_foot", "l_toe", "r_foot", "r_toe")


def _velocity(x: np.ndarray, fps: float) -> np.ndarray:
    return np.gradient(x, axis=0) * fps


def foot_skate(kp: np.ndarray, fps: float, contact_m: float = 0.025) -> dict[str, float]:
    """Horizontal speed (m/s) of the foot joints while in contact: mean, p95, contact share."""
    speeds = []
    n_contact, n_total = 0, 0
    for name in FOOT_JOINTS:
        p = kp[:, KEYPOINTS.index(name)]
        floor = np.percentile(p[:, 2], 2)
        contact = p[:, 2] < floor + contact_m
        v = np.linalg.norm(_velocity(p[:, :2], fps), axis=1)
        speeds.append(v[contact])
        n_contact += int(contact.sum())
        n_total += len(p)
    allv = np.concatenate(speeds) if speeds else np.zeros(1)
    return {"mean": float(allv.mean()), "p95": float(np.percentile(allv, 95)),
            "contact_share": n_contact / max(n_total, 1)}


def walking_bouts(kp: np.ndarray, fps: float, min_s: float = 1.0, v_min: float = 0.3
                  ) -> list[float]:
    """Cruise speed (m/s) of each walking bout of the pelvis."""
    hips = kp[:, KEYPOINTS.index("hips"), :2]
    v = np.linalg.norm(_velocity(hips, fps), axis=1)
    v = gaussian_smooth(v, 0.25 * fps)
    moving = np.concatenate([[False], v > v_min, [False]])
    edges = np.flatnonzero(np.diff(moving.astype(int)))
    bouts = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if b - a >= min_s * fps:
            bouts.append(float(np.percentile(v[a:b], 90)))
    return bouts


def joint_speed_percentiles(kp: np.ndarray, fps: float, q: tuple[float, ...] = (50, 95, 99),
                            joints: tuple[str, ...] = KEYPOINTS,
                            frames: np.ndarray | None = None) -> dict[str, float]:
    """Percentiles of joint speed (m/s) over frames and the given keypoints.

    Speeds are differentiated over the whole clip and then restricted to ``frames`` (a boolean
    mask or indices), so gaps between selected frames never count as motion.
    """
    idx = [KEYPOINTS.index(j) for j in joints]
    v = np.linalg.norm(_velocity(kp[:, idx], fps), axis=2)
    v = (v if frames is None else v[frames]).ravel()
    return {f"p{int(x)}": float(np.percentile(v, x)) for x in q}

"""The rolling foot of motion style v2: heel strike, foot flat, heel-off, toe-off.

A foot's pose is its footprint, its yaw and its pitch (toe down > 0): with the toe up it turns
about its heel, with the toe down it rolls on a forefoot rocker, and the pose is continuous
through a whole step. The phases of a step: docs/design.md §7, "The rolling foot".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_sim.human.mocap.gait import Step, min_jerk, swing_progress, wrap_angle
from hrc_sim.human.mocap.rotations import norm
from hrc_sim.human.mocap.styles import MotionStyle

FULL_STEP_M = 0.5
"""Step length (footprint to footprint of one foot) at which the roll reaches its full angles."""


@dataclass(frozen=True)
class FootShape:
    """Where a flat foot touches the floor, relative to its ankle (along the foot)."""

    ankle_h: float  # ankle height over the floor, foot flat
    toe_x: float  # toe joint ahead of the ankle (the forefoot rocker lies under it)
    heel_x: float  # heel contact behind the ankle


def ankle_pose(footprint: np.ndarray, yaw: np.ndarray, pitch: np.ndarray, shape: FootShape,
               radius: float) -> np.ndarray:
    """Ankle positions (..., 3) of feet with these footprints (..., 2), yaws and pitches."""
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], -1)
    ph, pb = np.minimum(pitch, 0.0), np.maximum(pitch, 0.0)
    # about the heel: the ankle sits (heel_x, ankle_h) from the heel point, turned by ph
    h_along = -shape.heel_x + shape.heel_x * np.cos(ph) + shape.ankle_h * np.sin(ph)
    h_z = -shape.heel_x * np.sin(ph) + shape.ankle_h * np.cos(ph)
    # rolling on the forefoot: centre radius above the ball point, advancing radius * pb
    dz = shape.ankle_h - radius
    b_along = shape.toe_x + radius * pb - shape.toe_x * np.cos(pb) + dz * np.sin(pb)
    b_z = radius + shape.toe_x * np.sin(pb) + dz * np.cos(pb)
    along = np.where(pitch < 0.0, h_along, b_along)
    z = np.where(pitch < 0.0, h_z, b_z)
    xy = np.asarray(footprint) + fwd * along[..., None]
    return np.concatenate([xy, z[..., None]], -1)


def _frame_at(phi: np.ndarray, value: float) -> int:
    return int(np.clip(np.searchsorted(phi, value), 0, len(phi) - 1))


def _stance(fp: np.ndarray, creep_step: np.ndarray, a: int, b: int, p0: np.ndarray, y: float
            ) -> np.ndarray:
    """Fill ``fp[a..b]``, a stance from footprint p0 creeping forward (heading y) by
    ``creep_step`` per frame; returns the footprint at b."""
    c = np.concatenate([[0.0], np.cumsum(creep_step[a + 1:b + 1])])
    fp[a:b + 1] = p0 + c[:, None] * np.array([np.cos(y), np.sin(y)])
    return fp[b].copy()


def rolling_foot_tracks(n: int, phi: np.ndarray, start_pos: np.ndarray, start_yaw: np.ndarray,
                        steps: list[Step], shape: FootShape, clearance: float,
                        style: MotionStyle, advance: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame ankle positions (n, 2, 3), yaws (n, 2), pitches (n, 2) and the end state.

    The same contract as :func:`hrc_sim.human.mocap.gait.foot_tracks` (the end state is each foot's
    footprint and yaw; every foot ends flat), over the walk's gait phase ``phi`` (n,). A foot
    on the floor creeps forward by ``style.stance_creep`` times the pelvis's ``advance`` along
    its path in each frame (n,) m (none without it).
    """
    pos = np.zeros((n, 2, 3))
    yaw = np.zeros((n, 2))
    pitch = np.zeros((n, 2))
    end_p = np.array(start_pos, dtype=np.float64).reshape(2, 2).copy()
    end_y = np.array(start_yaw, dtype=np.float64).reshape(2).copy()
    frames = np.arange(n)
    creep_step = (np.zeros(n) if advance is None
                  else style.stance_creep * np.maximum(np.asarray(advance), 0.0))
    r = style.roll_radius
    for f in (0, 1):
        mine = [st for st in steps if st.foot == f]
        fp = np.zeros((n, 2))  # footprint per frame (stance)
        fy = np.full(n, end_y[f])
        fpitch = np.zeros(n)
        flat_from = 0  # the first frame the heel may rise
        seg = 0  # first frame of the current stance
        cur_p, cur_y = end_p[f].copy(), float(end_y[f])

        for st in mine:
            cur_p = _stance(fp, creep_step, seg, st.lift, cur_p, cur_y)
            dist = float(norm(st.pos - cur_p))
            scale = min(1.0, dist / FULL_STEP_M)
            h0 = max(flat_from, _frame_at(phi, phi[st.lift] - style.heel_off_steps))
            p_off = style.toe_off * scale
            if st.lift > h0:
                u = (frames[h0:st.lift + 1] - h0) / (st.lift - h0)
                fpitch[h0:st.lift + 1] = p_off * min_jerk(u)
            else:
                p_off = 0.0
            a0 = ankle_pose(cur_p, np.array(cur_y), np.array(p_off), shape, r)
            # landing: heel strike, flattened by the next frames (all within the walk)
            tgt_y = cur_y + float(wrap_angle(st.yaw - cur_y))
            k_end = _frame_at(phi, phi[st.land] + style.flatten_steps)
            k_full = max(k_end - st.land, 1)
            k_end = min(k_end, n - 1)
            p_hs = -style.heel_strike * scale * min(1.0, (k_end - st.land) / k_full)
            a1 = ankle_pose(st.pos, np.array(tgt_y), np.array(p_hs), shape, r)
            m = st.land - st.lift
            u = np.arange(m + 1) / m
            b = swing_progress(u, ramp=style.swing_ramp)
            sl = slice(st.lift, st.land + 1)
            lift = style.swing_lift * clearance * min(1.0, 0.75 + dist / 0.6)
            pos[sl, f, :2] = a0[:2] + b[:, None] * (a1[:2] - a0[:2])
            pos[sl, f, 2] = a0[2] + (a1[2] - a0[2]) * min_jerk(u) + lift * np.sin(np.pi * u) ** 2
            yaw[sl, f] = cur_y + b * (tgt_y - cur_y)
            pitch[sl, f] = p_off + (p_hs - p_off) * min_jerk(u / style.swing_pitch_share)
            fy[st.land:] = tgt_y
            fpitch[st.land:] = 0.0
            if k_end > st.land:
                u = (frames[st.land:k_end + 1] - st.land) / (k_end - st.land)
                fpitch[st.land:k_end + 1] = p_hs * (1.0 - min_jerk(u))
            flat_from, seg = k_end, st.land
            cur_p, cur_y = np.array(st.pos, dtype=np.float64), tgt_y
        cur_p = _stance(fp, creep_step, seg, n - 1, cur_p, cur_y)
        on_floor = np.ones(n, dtype=bool)
        for st in mine:
            on_floor[st.lift + 1:st.land] = False
        pos_st = ankle_pose(fp, fy, fpitch, shape, r)
        pos[on_floor, f] = pos_st[on_floor]
        pitch[on_floor, f] = fpitch[on_floor]
        yaw[on_floor, f] = fy[on_floor]
        end_p[f], end_y[f] = cur_p, cur_y
    return pos, yaw, pitch, end_p, end_y

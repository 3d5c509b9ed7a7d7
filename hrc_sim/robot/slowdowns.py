"""The PFL cap's slowdowns predicted without physics: the path rate left to a swept tool.

The safety layer (:mod:`hrc_sim.robot.guard`) caps the path rate where a robot geom moving near
the person is faster than ISO/TS 15066's permissible speed for the body region there, less that
region's own speed, and ramps it back up. :func:`pfl_rate` and :func:`ramped` take that for
every grid sample of a skill's swept tool against the person's capsules at every frame, so that
the safe timing model (:mod:`hrc_sim.robot.holds`) lets the arm fall behind its sweep where the
referee's does. The rules kept and those left out: docs/design.md §19.
"""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap.capsules import CAPSULES
from hrc_sim.robot.pfl import SafetyConfig, permissible_speed
from hrc_sim.robot.sweep import FRAME_S  # the suit's frame: the layer takes the cap once a frame

ROBOT_MASS_KG = 4.2934
"""m_R of ISO/TS 15066 eq. A.5 for a YuMi arm: half its moving mass (``safety.arm_masses`` of
assets/yumi/yumi.xml; a test keeps the two equal)."""
MIN_RATE = 0.02
"""The slowest rate the model lets a sample go at (a cap of 0 stops the arm until it rises)."""


def region_speeds(config: SafetyConfig) -> np.ndarray:
    """(C,) the cap within the PFL clearance for each of :data:`CAPSULES` (m/s): ``margin``
    times its region's permissible speed."""
    return np.array([permissible_speed(c.region, ROBOT_MASS_KG) * config.speed_margin
                     for c in CAPSULES])


def free_beyond_m(config: SafetyConfig) -> float:
    """The gap beyond which no capsule's cap binds, a frame's travel included."""
    return max(config.free_beyond_m(permissible_speed(c.region, ROBOT_MASS_KG))
               for c in CAPSULES) + config.top_speed_m_s * FRAME_S


def ramped(rate: np.ndarray, step: float) -> np.ndarray:
    """``rate`` (K, T) as the layer's ramp lets it rise: by at most ``step`` a frame (a cap
    takes the rate down at once; back up it ramps at ``1 / ramp_s``)."""
    out = rate.copy()
    for j in range(1, int(np.ceil(1.0 / step)) + 1):
        np.minimum(out[:, j:], rate[:, :-j] + j * step, out=out[:, j:])
    return out


def tool_speeds(spheres: np.ndarray, stride: int) -> np.ndarray:
    """(K, S) each sphere's speed (m/s) at every ``stride``-th sample of ``spheres`` ((n, S, 4),
    one a suit frame), over the frame that follows (the layer's planned speed a frame ahead)."""
    at = np.arange(0, len(spheres), stride)
    ahead = spheres[np.minimum(at + 1, len(spheres) - 1)]
    return np.linalg.norm(ahead[:, :, :3] - spheres[at, :, :3], axis=2) / FRAME_S


def pfl_rate(gaps: np.ndarray, speeds: np.ndarray, person_speed: np.ndarray,
             config: SafetyConfig) -> np.ndarray:
    """(K, T) the path rate the cap leaves (in [:data:`MIN_RATE`, 1]): ``SafetyConfig.speed_cap``
    over arrays, less a frame's travel at the top speed, as the layer takes it.

    Args:
        gaps: (K, S, C, T) each sphere's gap to each capsule at each frame (m).
        speeds: (K, S) the spheres' speeds at the full rate (:func:`tool_speeds`).
        person_speed: (C, T) each capsule's speed (m/s).
        config: the layer's clearance, braking rate and margin.
    """
    v0 = region_speeds(config)[None, None, :, None]
    d = gaps - config.top_speed_m_s * FRAME_S - config.pfl_clearance_m
    cap = np.sqrt(v0 * v0 + 2.0 * config.brake_m_s2 * np.maximum(d, 0.0))
    # beyond the region's free gap (the cap above the top speed) the layer takes no cap at all,
    # however fast the person moves there
    cap = np.where(cap < config.top_speed_m_s,
                   np.maximum(cap - person_speed[None, None], 0.0), np.inf)
    rate = (cap / np.maximum(speeds, 1e-9)[:, :, None, None]).min(axis=(1, 2))
    return np.clip(rate, MIN_RATE, 1.0).astype(np.float32)


__all__ = ["MIN_RATE", "ROBOT_MASS_KG", "free_beyond_m", "pfl_rate", "ramped",
           "region_speeds", "tool_speeds"]

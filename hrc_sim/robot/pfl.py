"""ISO/TS 15066 power and force limiting (PFL): the permissible speed per body region and the
clearance profile the safety layer (:mod:`hrc_sim.robot.guard`) caps the robot with.

One job: the numbers. Annex A's transient-contact model gives the force of a contact at relative
speed ``v`` as ``F = v sqrt(k mu)`` (eq. A.5/A.6, :func:`~hrc_sim.robot.safety.
transient_force`), so the permissible relative speed of a region is ``v_max = F_max / sqrt(k
mu)``, ``F_max`` the region's transient limit (Table A.2, :data:`TRANSIENT_LIMIT_N`), ``k`` and
``m_H`` from Table A.3 (:data:`REGIONS`). Sources and the profile's derivation: docs/facts.md
section 13.
"""

from __future__ import annotations

import dataclasses
import math

REGIONS: dict[str, tuple[float, float]] = {
    "skull": (4.4, 150.0), "neck": (1.2, 50.0), "back": (40.0, 35.0), "chest": (40.0, 25.0),
    "abdomen": (40.0, 10.0), "pelvis": (40.0, 25.0), "upper_arm": (3.0, 30.0),
    "lower_arm": (2.0, 40.0), "hand": (0.6, 75.0), "thigh": (75.0, 50.0),
    "lower_leg": (75.0, 60.0)}
"""Body region -> (effective mass m_H [kg], spring constant k [N/mm]) of ISO/TS 15066:2016
Annex A's body model, Table A.3 (the masses for a 75 kg body). Every row as the public
transcription in davideferrari95/blind_handover_controller gives it; the masses and the skull,
neck, back, chest and abdomen spring constants also as [A3-m] and [A3-k] of
:mod:`hrc_sim.robot.safety` give them (docs/facts.md section 13). The neck takes its sides'
50 N/mm (the front, the larynx, is 10 N/mm: the higher force for the same speed)."""

TRANSIENT_LIMIT_N: dict[str, float] = {
    "skull": 130.0, "neck": 300.0, "back": 420.0, "chest": 280.0, "abdomen": 220.0,
    "pelvis": 360.0, "upper_arm": 300.0, "lower_arm": 320.0, "hand": 280.0, "thigh": 440.0,
    "lower_leg": 260.0}
"""Body region -> the largest transient contact force (N): twice Table A.2's quasi-static value
(Table A.2 note c). The skull has no transient value in the sources read: its quasi-static
130 N is taken (docs/facts.md section 13)."""


def permissible_speed(region: str, robot_mass: float) -> float:
    """The largest relative speed (m/s) whose Annex A transient force stays within the region's
    limit: ``F_max / sqrt(k mu)``, ``mu = (1/m_H + 1/m_R)^-1`` (``robot_mass`` is m_R)."""
    m_h, k_n_mm = REGIONS[region]
    mu = 1.0 / (1.0 / m_h + 1.0 / robot_mass)
    return TRANSIENT_LIMIT_N[region] / math.sqrt(k_n_mm * 1e3 * mu)


@dataclasses.dataclass(frozen=True)
class SafetyConfig:
    """The layer's clearances and rates (docs/facts.md section 13 says why each value).

    Attributes:
        pfl_clearance_m: inside this separation the robot moves at most at the nearest
            region's permissible speed (less the person's own speed there).
        brake_m_s2: beyond the clearance the cap rises as ``sqrt(v_max^2 + 2 a (d - c))``, the
            speed from which the robot brakes to ``v_max`` by the clearance at this rate.
        top_speed_m_s: YuMi's top TCP speed: where the profile exceeds it the robot is free.
        yield_clearance_m: the next stretch of the path passing this close to the person
            (the gripper's sphere to the person's geoms) makes the robot hold.
        resume_margin_m: the hold ends once the stretch is this much farther than the yield
            clearance (hysteresis).
        lookahead_s: the stretch checked, in seconds of the path at its full rate.
        hold_max_s: the bound of one hold; then the robot goes on under the PFL cap and holds
            again only after the path was clear once.
        backoff_clearance_m: the person this close to a robot that holds still (a hold, or the
            wait for the event) makes it back away along its last path, until the person is
            the resume margin farther.
        backoff_rate: the backing-away rate, as a fraction of the path's full rate.
        wait_clearance_m: while waiting at a path's end for the person's event, the robot
            backs away already when the person comes this close: it waits outside the space
            the person works in.
        evade_speed: where backing along the path gains no distance (at the path's start, or
            the way back is no farther from the person), the arm leaves the path toward its
            home posture (its TCP kept from dipping below its height on the path) with its
            fastest joint at this fraction of the axis speed limit, and comes back to the path
            once the person is clear.
        evade_share: how far toward home the arm goes at most (0 on the path, 1 home).
        evade_floor_m: the arm leaves its path only where its TCP is this far above the
            tallest box's top (never from inside a box or a bin).
    """

    pfl_clearance_m: float = 0.10
    brake_m_s2: float = 4.0
    top_speed_m_s: float = 1.5
    yield_clearance_m: float = 0.10
    resume_margin_m: float = 0.03
    lookahead_s: float = 0.4
    hold_max_s: float = 6.0
    backoff_clearance_m: float = 0.20
    backoff_rate: float = 1.0
    wait_clearance_m: float = 0.45
    evade_speed: float = 0.5
    evade_share: float = 0.6
    evade_floor_m: float = 0.04
    ramp_s: float = 0.1
    check_stride: int = 20
    speed_margin: float = 0.9

    def speed_cap(self, separation_m: float, v_max: float) -> float:
        """The robot's speed cap (m/s) at ``separation_m`` from a region of permissible speed
        ``v_max``: ``v = margin v_max`` within the clearance, the braking curve beyond it."""
        v = v_max * self.speed_margin
        extra = separation_m - self.pfl_clearance_m
        if extra <= 0.0:
            return v
        return math.sqrt(v * v + 2.0 * self.brake_m_s2 * extra)

    def free_beyond_m(self, v_max: float) -> float:
        """The separation beyond which the cap exceeds the top speed (the robot is free)."""
        v = v_max * self.speed_margin
        return self.pfl_clearance_m + max(self.top_speed_m_s ** 2 - v * v, 0.0) / (
            2.0 * self.brake_m_s2)


SAFETY_MODES = ("pfl", "off")
"""``--safety``: the PFL and yielding layer (the default) or none (the robot as before)."""
DEFAULT_SAFETY = "pfl"

"""Motion styles of the generator: how the body moves, apart from what the person does.

A style changes the gait, the feet and the trunk, never the task: every choice, path and event
frame is the same, so twin sessions of two styles carry the same annotation. ``v1`` is the
first motion (run folders without a ``motion`` key read as v1); ``v2``, the default
(:data:`DEFAULT_MOTION`), is held to real mocap by ``benchmarks/studies/realism.py``. Each v2
knob and the figure it moves: docs/design.md §7, "Motion styles".
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MotionStyle:
    """The knobs of one motion style (the ``v1`` values reproduce the first motion exactly).

    Attributes:
        name: the style's id ("v1", "v2"), as ``GeneratorConfig.motion`` names it.
        walk_ratio_cadence: cadence f = sqrt(v / w) from the partner's walk ratio
            w = step_length^2 / speed, and as many steps as that gives (at least 2); v1 forces
            ceil(path / step length) + 1 steps and ramps cadence from 55 % to 100 %.
        step_length_scale: factor on ``PartnerStyle.step_length``.
        max_step_ratio: with ``walk_ratio_cadence``, a walk takes at least
            ceil(path / (max_step_ratio * step length)) + 1 steps (no giant stride in a short walk).
        foot_roll: heel strike, heel-off and toe-off (:mod:`hrc_sim.human.mocap.foot`); v1 keeps the
            stance foot still and pitches it only in the swing.
        heel_strike: foot pitch at landing, toe up, rad (full step).
        toe_off: foot pitch at lift, toe down, rad (full step).
        roll_radius: radius of the forefoot rocker the heel-off rolls on, m.
        heel_off_steps: how long before the lift the heel rises, in steps.
        flatten_steps: how long after landing the foot is flat, in steps.
        stance_creep: a foot on the floor creeps forward by this share of the pelvis's advance.
        swing_pitch_share: share of the swing within which the foot turns from toe-off to
            heel-strike pitch.
        swing_ramp: share of the swing window each speed ramp of the swinging foot takes
            (:func:`~hrc_sim.human.mocap.gait.swing_progress`; 0.5 = no cruise, a bell).
        swing_lift: factor on the walk's foot clearance bump of the rolling foot.
        walk_leg_reach: the longest hip-to-ankle distance a leg may take while walking, in leg
            lengths (standing: 0.99); the pelvis is lowered where a foothold needs more, which
            bounds the knee's jerk near a straight knee.
        drop_window_s: half width of the running maximum of the pelvis drop a foothold needs.
        drop_smooth_s: gaussian smoothing of that drop, s.
        impact_m: depth of the pelvis's jolt at each heel strike (loading response), m.
        impact_s: its duration (gaussian standard deviation), s.
        lean_offset: added to the walking lean at full gait amplitude, rad.
        lean_per_accel: trunk lean per m/s^2 of forward acceleration, rad.
        pitch_osc: trunk pitch oscillation once per step, amplitude rad (at full amplitude).
        peak_blend: blend of each walk's arc length s(t) toward L * min_jerk(t / T) (same
            length L and duration T).
        reach_sync: trunk bend, squat and twist of reach, place, lift and release follow the
            hand's min_jerk(u) (v1 lets them lead it).
        leg_soft_reach: the legs' two-bone IK extends softly over this last fraction of the
            reach (:func:`hrc_sim.human.mocap.pose.two_bone_ik`); 0 is v1's hard clamp.
    """

    name: str
    walk_ratio_cadence: bool = False
    step_length_scale: float = 1.0
    max_step_ratio: float = 1.0
    foot_roll: bool = False
    heel_strike: float = 0.0
    toe_off: float = 0.0
    roll_radius: float = 0.0
    heel_off_steps: float = 0.0
    flatten_steps: float = 0.0
    stance_creep: float = 0.0
    swing_pitch_share: float = 0.7
    swing_ramp: float = 0.25
    swing_lift: float = 1.0
    walk_leg_reach: float = 0.99
    drop_window_s: float = 0.08
    drop_smooth_s: float = 0.04
    impact_m: float = 0.0
    impact_s: float = 0.03
    lean_offset: float = 0.0
    lean_per_accel: float = 0.0
    pitch_osc: float = 0.0
    peak_blend: float = 0.0
    reach_sync: bool = False
    leg_soft_reach: float = 0.0


V1 = MotionStyle("v1")

V2 = MotionStyle(
    "v2", walk_ratio_cadence=True, step_length_scale=1.1, max_step_ratio=1.6,
    foot_roll=True, heel_strike=0.42, toe_off=0.7, roll_radius=0.03, heel_off_steps=0.55,
    flatten_steps=0.3, stance_creep=0.05, swing_ramp=0.4, walk_leg_reach=0.95,
    drop_window_s=0.15, drop_smooth_s=0.08, impact_m=0.008, lean_offset=-0.04,
    lean_per_accel=0.03, pitch_osc=0.015, peak_blend=0.5, leg_soft_reach=0.03)
"""The style held to real mocap; each value and the figure it moves: docs/design.md §7."""

MOTION_STYLES: dict[str, MotionStyle] = {s.name: s for s in (V1, V2)}
"""Every motion style by name."""

DEFAULT_MOTION = "v2"
"""The style of the default data set (``GeneratorConfig.motion``'s default)."""


def motion_style(name: str) -> MotionStyle:
    """The style called ``name``; a one-line error naming the known ones otherwise."""
    try:
        return MOTION_STYLES[name]
    except KeyError:
        raise ValueError(f"unknown motion style {name!r}; known: "
                         f"{', '.join(MOTION_STYLES)}") from None

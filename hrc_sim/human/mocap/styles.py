"""Motion styles of the generator: how the body moves, apart from what the person does.

A style changes the gait, the feet, the trunk and the timing of the trunk within a reach, never
the task: the person goes to the same places at the same moments, makes the same choices (the
random draws of the plan are the same), shows them by the same paths, and every phase event falls
on the same frame. So a session of one style and its twin of another (same seed, same index)
carry the same annotation.

- ``"v1"``: the first motion; run folders without a ``motion`` key read as v1.
- ``"v2"``: the default, held to real mocap by ``benchmarks/realism.py`` (the section "Motion
  realism" of ``benchmarks/RESULTS.md`` gives both against the real clips' ranges):

  - cadence from each partner's walk ratio (step length / cadence, nearly constant over speed
    in people) instead of a forced step count, with 10 % longer steps: 140 -> 99 steps/min in
    the cell's short walks, steps 0.38 -> 0.51 m;
  - a rolling foot: heel strike (toe up), foot flat, heel-off about a curved forefoot, toe-off,
    and the slow forward creep of the forefoot through the stance that the real clips show (a
    foot planted exactly still is a tell of synthetic data);
  - a smooth pelvis drop where long steps need one (instead of an 80 ms kink);
  - trunk pitch: less forward lean while walking, a lean into accelerations and a small
    oscillation with the steps;
  - each walk's speed profile peaks higher within the same duration (a blend toward minimum
    jerk), so the walks take as long as in v1 and no event moves;
  - within reaches, placements and releases, the trunk bend, squat and twist follow the hand's
    minimum-jerk blend instead of leading it.

Which style the default data set uses is :data:`DEFAULT_MOTION`: v2 since issue 17, with every
learning result in ``benchmarks/RESULTS.md`` regenerated on it (the section "Motion and
learning" pairs v2 with v1 by seed).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MotionStyle:
    """The knobs of one motion style (the ``v1`` values reproduce the old motion exactly).

    Attributes:
        name: the style's id ("v1", "v2"), as ``GeneratorConfig.motion`` names it.
        walk_ratio_cadence: cadence f = sqrt(v / w) from the partner's walk ratio
            w = step_length^2 / speed, and as many steps as that gives (at least 2); v1 forces
            ceil(path / step length) + 1 steps and ramps cadence from 55 % to 100 %.
        step_length_scale: factor on ``PartnerStyle.step_length`` (the partners' cruise walk
            ratios are 5.0-5.7 mm per step/min, real walks 6.0-9.6).
        max_step_ratio: with ``walk_ratio_cadence``, a walk takes at least
            ceil(path / (max_step_ratio * step length)) + 1 steps (no giant first or last
            stride in a short walk).
        foot_roll: heel strike, heel-off and toe-off (:mod:`hrc_sim.human.mocap.foot`); v1 keeps the
            stance foot exactly still and pitches it only in the swing.
        heel_strike: foot pitch at landing, toe up, rad (full step).
        toe_off: foot pitch at lift, toe down, rad (full step).
        roll_radius: radius of the forefoot rocker the heel-off rolls on, m.
        heel_off_steps: how long before the lift the heel rises, in steps.
        flatten_steps: how long after landing the foot is flat, in steps.
        stance_creep: a foot on the floor creeps forward by this share of the pelvis's advance
            (the real clips' toe joint travels 2-11 cm per contact, typically 4-5).
        swing_pitch_share: share of the swing within which the foot turns from toe-off to
            heel-strike pitch.
        swing_ramp: share of the swing window each speed ramp of the swinging foot takes
            (:func:`~hrc_sim.human.mocap.gait.swing_progress`; 0.5 = no cruise, a bell).
        swing_lift: factor on the walk's foot clearance bump of the rolling foot (its
            toe-off and heel-strike poses already raise the ankle).
        walk_leg_reach: the longest hip-to-ankle distance a leg may take while walking, in leg
            lengths (standing: 0.99); the pelvis is lowered where a foothold needs more. Near a
            straight knee two-bone IK turns the knee fast, so below 0.99 this bounds the knee's
            jerk (real knees stay bent by 5-20 degrees through the stance).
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
            hand's min_jerk(u) (v1 lets them lead it, finishing at 1/1.1 to 1/1.5 of the move).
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
"""The style held to real mocap. Each value against the figures of ``benchmarks/realism.py``
(8-session scratch runs, one per partner, against the five CMU walks):

- ``walk_ratio_cadence``, ``step_length_scale`` 1.1, ``max_step_ratio`` 1.6: cadence 140 -> 100
  steps/min (real 83-118); 1.3 forces so many steps that cadence rises to 109, 2.0 lets a short
  walk take two giant strides (feet out of the legs' reach by up to 28 cm).
- ``heel_strike`` 0.42 rad and ``flatten_steps`` 0.3: contact share 0.62 -> 0.52 (real
  0.33-0.52); 0.26 rad left it at 0.55.
- ``stance_creep`` 0.05 of the pelvis's advance: foot sliding 0.06 -> 7.4 cm/s (real 6.0-8.1);
  a fixed 3 cm per stance gave 0.6, since most stances of a 2-3 step walk are its first or last.
- ``roll_radius`` 3 cm, ``toe_off`` 0.7 rad, ``heel_off_steps`` 0.55: the heel-off keeps the
  toe joint within 2 cm of the floor while the foot pitches 40 degrees (as in the real clips).
- ``swing_ramp`` 0.4 and ``walk_leg_reach`` 0.95: legs jerk p95 1290 -> 930 (real 401-962;
  557 without the stylised 131_01); the knee snapping straight under two-bone IK and the swing's
  short speed ramps were the causes.
- ``leg_soft_reach`` 0.03 (soft IK over the last 3 % of the leg's reach, 2.6 cm): a swinging
  foot whose foothold crossed full extension snapped the knee by up to 9 cm in one frame (knee
  speed 9-10.6 m/s at 100 fps, max over 8 sessions; p99.9 of joint speed 4.9 m/s); with it the
  largest joint speed is a toe's swing peak, 6.2-7.2 m/s, and p99.9 4.8. Found when v2 became
  the default (``test_gait_realism`` bounds every joint at 7 m/s: 6.3-6.7 now); 0.01 left
  knee peaks of 8.6 m/s.
- ``drop_window_s``/``drop_smooth_s`` 0.15/0.08 s and no drop for a swinging foot: trunk
  speed p99 2.3 -> 1.65 m/s, acceleration p95 10.8 -> 6.2 (real 1.4-1.9, 3.5-7.0); the swinging
  foot's reach had lowered the pelvis by up to 60 cm in a long stride.
- ``impact_m`` 8 mm (30 ms): trunk jerk p95 88 -> 158, arms 109 -> 165 (real 138-236,
  151-313); without it the smooth v2 trunk was below every real clip.
- ``lean_offset`` -0.04, ``lean_per_accel`` 0.03, ``pitch_osc`` 0.015: trunk pitch 2.7 -> 1.8
  degrees (real -8.2-2.1), swing 3.0 -> 7.3 (real 3.1-23).
- ``peak_blend`` 0.5: walking speed p95 1.25 -> 1.42 m/s (real 1.38-1.80) within each walk's v1
  duration.
- ``reach_sync`` stays off: following the hand's blend lowered the reach bell R^2 (0.87 ->
  0.85).
- not held, and not in the table: the swinging foot's lowest point peaks at 16 cm (real median
  8.9 cm, p10-p90 5.3-11.8; v1 8.6). ``swing_lift`` 0.4 gives 12 cm, 0.2 with
  ``swing_pitch_share`` 1.0 gives 8.3 cm, but each raises the contact share out of the real
  range (0.535, 0.58): the rolling toe stays within 2 cm of the floor through the heel-off, and
  a lower swing keeps it there longer. A toe that leaves the floor earlier (a shorter heel-off
  or a forefoot rocker that lifts the toe joint) should give both.
"""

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

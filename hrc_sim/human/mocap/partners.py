"""The synthetic work partners: eight people with distinct ways of moving, and the data split.

Each :class:`PartnerStyle` is data: body size, gait, posture, how they bend, how quickly they
commit. ``p0``..``p5`` train, ``p6`` and ``p7`` test. :data:`NOVEL_PARTNERS` (``p8``..``p11``,
split "novel") lie outside the training range, one way each, for online adaptation; they are
not in :data:`PARTNERS`, so the default data set does not depend on them (docs/design.md §7).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PartnerStyle:
    """How one partner moves.

    Attributes:
        pid: partner id ("p0".."p7"), written to the session annotation.
        height: body scale factor on :data:`~hrc_sim.human.mocap.skeleton.ROKOKO21` (1.0 = 1.72 m).
        speed: cruise walking speed, m/s (carrying a box: 92 % of it).
        step_length: step length at cruise speed, m (cadence = speed / step_length).
        step_width: lateral distance between the feet, m.
        toe_out: outward foot angle, rad.
        arm_swing: fore-aft wrist swing amplitude at cruise, m.
        lean: forward trunk lean while walking, rad.
        stoop: 0..1, how much a partner bends at the hips rather than the knees to reach low.
        reach_time: duration of a reach toward an object, s.
        pause: mean idle pause before picking or after placing, s.
        hesitation: multiplier on ``GeneratorConfig.hesitation_prob``.
        divergence: added to ``GeneratorConfig.divergence_fraction`` (late or early deciders).
        spot_blend: multiplier on ``GeneratorConfig.spot_blend`` (how squarely they stand in
            front of the chosen object rather than between the alternatives).
        bulge: lateral offset of their walking paths at the divergence point, m (path choice).
        table_clearance: standing distance of the pelvis from the table edge, m.
        dominant: hand used for one-handed picks, "l" or "r".
        mirrored: stands on the side of the alternative *not* chosen (the standing-spot cue
            mirrored: ``spot_blend`` negated); False for every partner of :data:`PARTNERS`.
    """

    pid: str
    height: float
    speed: float
    step_length: float
    step_width: float
    toe_out: float
    arm_swing: float
    lean: float
    stoop: float
    reach_time: float
    pause: float
    hesitation: float
    divergence: float
    spot_blend: float
    bulge: float
    table_clearance: float
    dominant: str
    mirrored: bool = False


PARTNERS: tuple[PartnerStyle, ...] = (
    PartnerStyle("p0", 1.00, 1.36, 0.68, 0.17, 0.10, 0.16, 0.05, 0.5, 1.00, 0.3, 1.0, 0.00,
                 1.0, 0.00, 0.22, "r"),
    PartnerStyle("p1", 1.05, 1.52, 0.76, 0.16, 0.14, 0.22, 0.03, 0.7, 0.85, 0.15, 0.5, -0.15,
                 1.3, 0.10, 0.24, "r"),
    PartnerStyle("p2", 0.94, 1.16, 0.58, 0.19, 0.06, 0.12, 0.09, 0.3, 1.20, 0.5, 1.8, 0.15,
                 0.7, -0.08, 0.20, "r"),
    PartnerStyle("p3", 1.02, 1.30, 0.66, 0.18, 0.12, 0.19, 0.12, 0.8, 1.05, 0.35, 1.2, 0.05,
                 1.0, 0.15, 0.23, "l"),
    PartnerStyle("p4", 0.97, 1.44, 0.70, 0.15, 0.08, 0.10, 0.02, 0.4, 0.90, 0.2, 0.8, -0.05,
                 1.2, -0.12, 0.21, "r"),
    PartnerStyle("p5", 1.08, 1.24, 0.72, 0.20, 0.16, 0.25, 0.07, 0.6, 1.15, 0.45, 1.4, 0.10,
                 0.8, 0.05, 0.25, "r"),
    PartnerStyle("p6", 0.99, 1.33, 0.64, 0.17, 0.11, 0.18, 0.06, 0.55, 1.00, 0.3, 1.1, 0.02,
                 0.9, -0.04, 0.22, "l"),
    PartnerStyle("p7", 1.04, 1.48, 0.74, 0.16, 0.09, 0.14, 0.04, 0.35, 0.95, 0.25, 0.9, -0.08,
                 1.1, 0.08, 0.23, "r"),
)
"""All partners, by id order."""

NOVEL_PARTNERS: tuple[PartnerStyle, ...] = (
    PartnerStyle("p8", 1.01, 1.34, 0.67, 0.17, 0.10, 0.17, 0.06, 0.5, 1.05, 0.3, 1.0, 0.36,
                 0.45, 0.00, 0.22, "r"),
    PartnerStyle("p9", 1.03, 1.68, 0.84, 0.16, 0.12, 0.26, 0.04, 0.5, 0.62, 0.06, 1.0, -0.05,
                 1.1, 0.05, 0.23, "r"),
    PartnerStyle("p10", 0.98, 1.32, 0.66, 0.18, 0.10, 0.17, 0.06, 0.5, 1.00, 0.3, 1.0, 0.00,
                 0.9, -0.05, 0.22, "l", mirrored=True),
    PartnerStyle("p11", 1.00, 1.28, 0.64, 0.18, 0.10, 0.15, 0.07, 0.5, 1.10, 0.8, 4.5, 0.05,
                 0.9, 0.00, 0.22, "r"),
)
"""Partners outside the training range (split "novel"); see :data:`NOVEL_DESCRIPTIONS`."""

NOVEL_DESCRIPTIONS: dict[str, str] = {
    "p8": "late committer: paths part at 85-90% of a walk (training: 35-65%), stands near the "
          "middle of the two alternatives",
    "p9": "fast: cruise 1.68 m/s (capped at 1.55 by the planner; training up to 1.52), reaches "
          "in 0.62 s (training >= 0.85 s), pauses 0.06 s (training >= 0.15 s)",
    "p10": "mirrored, left-handed: stands on the side of the alternative it does NOT take, "
           "then reaches across (every training partner leans toward its choice)",
    "p11": "hesitant: hesitates (slow-down or feint) on ~68% of the walks with a choice "
           "(training <= 27%), pauses 0.8 s (training <= 0.5 s)",
}
"""One line per novel partner: how it lies outside the training partners' range."""

TRAIN_PARTNERS = ("p0", "p1", "p2", "p3", "p4", "p5")
TEST_PARTNERS = ("p6", "p7")


def partner(pid: str) -> PartnerStyle:
    """The partner with id ``pid`` (of :data:`PARTNERS` or :data:`NOVEL_PARTNERS`)."""
    for p in PARTNERS + NOVEL_PARTNERS:
        if p.pid == pid:
            return p
    raise ValueError(f"unknown partner {pid!r}; known: "
                     f"{[p.pid for p in PARTNERS + NOVEL_PARTNERS]}")


def partners_for_split(split: str) -> tuple[str, ...]:
    """Partner ids of a split: "train" (p0..p5), "test" (p6, p7), "all" (p0..p7) or "novel"
    (p8..p11, their own data set)."""
    if split == "train":
        return TRAIN_PARTNERS
    if split == "test":
        return TEST_PARTNERS
    if split == "all":
        return tuple(p.pid for p in PARTNERS)
    if split == "novel":
        return tuple(p.pid for p in NOVEL_PARTNERS)
    raise ValueError(f"unknown split {split!r}; expected 'train', 'test', 'all' or 'novel'")

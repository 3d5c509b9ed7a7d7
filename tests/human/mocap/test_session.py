"""hrc_sim.human.mocap.session: the planner's divergence knob delays where the walks to the two
side objects split."""

from __future__ import annotations

import numpy as np

from hrc_sim.cell.layout import DEFAULT_LAYOUT as LAYOUT
from hrc_sim.human.mocap import (
    ROKOKO21,
    GeneratorConfig,
)
from hrc_sim.human.mocap.partners import PARTNERS
from hrc_sim.human.mocap.pose import BodyModel
from hrc_sim.human.mocap.session import PackagingPlan, Planner


def test_divergence_knob_delays_the_split() -> None:
    """Walks to the sheet and to the tape share more of their way with a late divergence."""

    def walk(goal: str, frac: float) -> np.ndarray:
        start = np.array([LAYOUT.table_center[0] + LAYOUT.table_half_size[0] + 0.22, 0.0])
        planner = Planner(100.0, PARTNERS[0], BodyModel.of(ROKOKO21), LAYOUT,
                          np.random.default_rng(0), start, np.pi)
        knobs = GeneratorConfig(divergence_fraction=frac, hesitation_prob=0.0).knobs()
        plan = PackagingPlan(planner, knobs)
        bubble, tape = plan._side_objects()
        t, o = (bubble, tape) if goal == "bubble" else (tape, bubble)
        spot, yaw = plan.side_spot(t, o, 1.0)
        plan.go(spot, yaw, 1.2, t, plan.side_spot(t, o, 0.0), plan.side_spot(o, t, 1.0)[0])
        return planner.tl["xy"]

    def gap(frac: float) -> float:
        a, b = walk("bubble", frac), walk("tape", frac)
        k = int(0.7 * (min(len(a), len(b)) - 1))
        return float(np.linalg.norm(a[k] - b[k]))

    assert gap(0.85) < 0.3 * gap(0.05)

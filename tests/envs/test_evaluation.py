"""hrc_sim.envs.evaluation: the scores of a policy's episodes."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.envs.evaluation import paired_margin, summarize
from hrc_sim.util.stats import ci95, t95


def test_the_scores_report_the_student_t_interval():
    """summarize and paired_margin: the means as before, the half-widths Student-t."""
    rng = np.random.default_rng(0)
    r = rng.normal(1.0, 2.0, size=40)
    kinds = ["box", "wrap"] * 20
    out = summarize(r, kinds)
    assert out["mean_reward_s"] == float(r.mean()) and out["episodes"] == 40
    assert out["ci95_s"] == pytest.approx(t95(40) * r.std(ddof=1) / np.sqrt(40))
    box = r[::2]
    assert out["by_phase"]["box"]["ci95_s"] == pytest.approx(ci95(box))
    assert summarize([0.5], ["box"])["ci95_s"] == 0.0
    m = paired_margin(r, r - 1.0)
    assert m["mean_s"] == pytest.approx(1.0) and m["ci95_s"] == pytest.approx(0.0, abs=1e-12)

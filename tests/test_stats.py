"""hrc_sim.util.stats: the one 95% interval of a mean, and the scores that use it."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.envs.evaluation import paired_margin, summarize
from hrc_sim.util.stats import ci95, t95


@pytest.mark.parametrize("n, quantile", [(2, 12.706), (3, 4.303), (5, 2.776), (10, 2.262),
                                         (30, 2.045), (285, 1.968)])
def test_t95_is_the_student_t_table(n, quantile):
    """Two-sided 95% quantiles of the printed tables (n - 1 degrees of freedom)."""
    assert t95(n) == pytest.approx(quantile, abs=5e-4)


def test_t95_tends_to_the_normal_quantile_and_refuses_one_value():
    assert t95(10**7) == pytest.approx(1.95996, abs=1e-4)
    with pytest.raises(ValueError, match="at least 2 values"):
        t95(1)


def test_ci95_is_t_times_the_standard_error():
    x = np.array([1.0, 2.0, 4.0, 7.0, 11.0])
    assert ci95(x) == pytest.approx(2.7764 * x.std(ddof=1) / np.sqrt(5), rel=1e-4)
    assert ci95(list(x)) == ci95(x)
    assert np.isnan(ci95([3.0])) and ci95([3.0], 0.0) == 0.0 and ci95([], 0.0) == 0.0
    assert ci95([2.0, 2.0, 2.0]) == 0.0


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

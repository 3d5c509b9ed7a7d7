"""hrc_sim.util.stats: the one 95% interval of a mean, and the scores that use it."""

from __future__ import annotations

import numpy as np
import pytest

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

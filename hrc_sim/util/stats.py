"""The 95% interval of a mean: one function for every score, table and benchmark figure."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def t95(n: int) -> float:
    """The two-sided 95% Student-t quantile of ``n`` values (``n - 1`` degrees of freedom):
    12.71 for 2 values, 2.776 for 5, 1.968 for 284; 1.96 in the limit."""
    if n < 2:
        raise ValueError(f"a t quantile needs at least 2 values, got {n}")
    from scipy.special import stdtrit

    return float(stdtrit(n - 1, 0.975))


def ci95(values: Sequence[float] | np.ndarray, below_two: float = float("nan")) -> float:
    """Half-width of the 95% confidence interval of the mean of ``values``:
    ``t95(n) * s / sqrt(n)``, ``s`` the sample standard deviation (``ddof=1``). Student-t, so
    it holds for a handful of seeds as for hundreds of episodes; ``below_two`` for fewer than
    two values (no spread to measure)."""
    x = np.asarray(values, dtype=float).ravel()
    if x.size < 2:
        return float(below_two)
    return float(t95(x.size) * x.std(ddof=1) / np.sqrt(x.size))

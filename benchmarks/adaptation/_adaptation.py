"""The adaptation benchmark's protocol and row arithmetic, shared by its scripts.

The runs and partners it measures (the ids of :mod:`hrc_sim.human.mocap.partners`), the file
of its rows, and a method's score after n sessions.
"""

from __future__ import annotations

import json

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.human.mocap.partners import NOVEL_PARTNERS, TEST_PARTNERS

NAME = "adaptation"
RUNS = [f"runs/paper/seed-{k}" for k in range(5)]
"""The runs adapted: the default learner's five seeds (``benchmarks/paper/learning.py``)."""
NOVEL = tuple(p.pid for p in NOVEL_PARTNERS)
PARTNERS = [*TEST_PARTNERS, *NOVEL]
"""The partners each run adapts to: the test partners and the novel ones."""
MIRRORED = next(p.pid for p in NOVEL_PARTNERS if p.mirrored)
"""The mirrored novel partner, the hard one: the scheme was tuned on it."""
TUNING_PARTNERS = (NOVEL[0], MIRRORED)
"""The partners ``adaptation_tune.py`` measures by default (every variant has them)."""


def load(dest: O.Outputs) -> dict:
    """The rows measured so far in ``dest`` (none: ``{"rows": []}``)."""
    path = dest.folder / f"{NAME}.json"
    return json.loads(path.read_text()) if path.is_file() else {"rows": []}


def at(method: dict, n: int, key: str = "partner") -> float:
    for r in method["curve"]:
        if r["sessions"] == n:
            return float(r[key]["mean_reward_s"])
    return float("nan")


def fmt(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{x:+.2f}"


def recovery(row: dict, n: int = 8, method: str = "rl") -> float:
    """(score after n - zero-shot) / (specialist - zero-shot) of one (run, partner)."""
    m = row[method]
    gap = row["specialist"]["mean_reward_s"] - at(m, 0)
    return (at(m, n) - at(m, 0)) / gap if gap > 0.05 else float("nan")

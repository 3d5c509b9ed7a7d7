"""A guard against a simulation that went unstable, for every loop that calls ``mj_step``.

MuJoCo resets the data and carries on when its state goes non-finite or huge;
:func:`check_stable` reads its warning counters (cheap enough after every batch of steps) and
raises :class:`SimulationUnstable` instead (docs/design.md §13).
"""

from __future__ import annotations

import mujoco
import numpy as np

_NAMES = {int(getattr(mujoco.mjtWarning, n)): n.removeprefix("mjWARN_")
          for n in dir(mujoco.mjtWarning) if n.startswith("mjWARN_")}


class SimulationUnstable(ValueError):
    """MuJoCo reported a warning (bad state, bad acceleration, full contact buffer, ...)."""


def check_stable(data: mujoco.MjData, where: str) -> None:
    """Raise :class:`SimulationUnstable` if MuJoCo has warned since ``data`` was made or reset.

    Args:
        data: the simulation's data.
        where: what was being simulated, for the message (e.g. ``"skill lift"``).
    """
    counts = data.warning.number
    if counts.any():
        k = int(np.flatnonzero(counts)[0])
        info = int(data.warning.lastinfo[k])
        raise SimulationUnstable(
            f"{where}: simulation unstable at t={float(data.time):.3f} s: MuJoCo warning "
            f"{_NAMES.get(k, k)} (x{int(counts[k])}, index {info})")

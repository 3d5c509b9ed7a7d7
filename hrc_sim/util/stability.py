"""A guard against a simulation that went unstable, for every loop that calls ``mj_step``.

When MuJoCo meets a NaN, an infinity or a huge value in the state or the accelerations, it
prints a warning, *resets the data* (time back to 0, bodies back to their initial pose) and
carries on: a measurement or a playback would silently continue from a reset scene and report
nonsense. :func:`check_stable` reads MuJoCo's warning counters (a few microseconds, so cheap
enough to call after every batch of steps) and raises :class:`SimulationUnstable` instead.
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

"""The instability guard of ``hrc_sim.util.stability``: it sees what MuJoCo resets silently."""

from __future__ import annotations

import numpy as np
import pytest


def test_check_stable_catches_what_mujoco_silently_resets() -> None:
    import mujoco

    from hrc_sim.util.stability import SimulationUnstable, check_stable

    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    check_stable(data, "ball")
    data.qvel[2] = np.inf
    mujoco.mj_step(model, data)
    assert np.isfinite(data.qvel).all()  # MuJoCo reset the state and went on
    with pytest.raises(SimulationUnstable, match="ball: simulation unstable.*BADQVEL"):
        check_stable(data, "ball")

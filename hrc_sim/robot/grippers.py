"""YuMi's grippers as the safety layer sees them: a few spheres each, and the payload they carry.

The layer (:mod:`hrc_sim.robot.guard`) and the swept tools of the safe timing rewards
(:mod:`hrc_sim.robot.sweep`) check these spheres against the person; the payload enters the
robot's effective mass of ISO/TS 15066 eq. A.5 (docs/facts.md section 13).
"""

from __future__ import annotations

import mujoco
import numpy as np

from hrc_sim.assets.yumi import TCP_SITES


def payload_mass(model: mujoco.MjModel) -> float:
    """m_L of eq. A.5 (kg): the heaviest item, or half the heaviest box (each arm carries half
    of it in the lift), of the model; 0 without either."""
    masses = [0.0]
    for b in range(model.nbody):
        name = model.body(b).name
        if name.startswith("item"):
            masses.append(float(model.body_mass[b]))
        elif name.startswith("box") and name[3:].isdigit():
            masses.append(float(model.body_mass[b]) / 2.0)
    return max(masses)


def tool_spheres(model: mujoco.MjModel, robot: np.ndarray, side: str) -> tuple[np.ndarray, float]:
    """``side``'s gripper as few spheres: its base's collision geoms (ids; each by its bounding
    radius) and one about the TCP holding the fingers (open: the model's default pose) and the
    largest item they may hold (its radius, m)."""
    base = model.body(f"gripper_{side}_base").id
    fingers = [b for b in range(model.nbody)
               if model.body(b).name.startswith(f"gripper_{side}") and b != base]
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    tcp = d.site_xpos[model.site(TCP_SITES[side]).id]
    finger_geoms = robot[np.isin(model.geom_bodyid[robot], fingers)]
    items = [g for g in range(model.ngeom) if model.geom(g).name.startswith("item")]
    reach = [float(np.linalg.norm(d.geom_xpos[g] - tcp) + model.geom_rbound[g])
             for g in finger_geoms]
    return robot[model.geom_bodyid[robot] == base], max([*reach, *model.geom_rbound[items]])

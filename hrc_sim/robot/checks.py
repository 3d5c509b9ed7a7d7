"""Success judged on the physical state: where the item or the box is and whether it is at rest.

Placed (the item rests inside the box walls), returned (inside its bin), lifted (the box's floor
at least :data:`LIFT_MIN` above the table, level, at rest) and put down (the box upright and at
rest on the table); the exact conditions: docs/design.md §17.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hrc_sim.cell.layout import Layout

REST_SPEED = 0.01  # m/s: slower than this counts as at rest
LIFT_MIN = 0.05  # m: the box floor this far above the table counts as lifted
MAX_TILT_DEG = 10.0


def body_speed(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> float:
    """Linear speed (m/s) of a free body."""
    adr = model.jnt_dofadr[model.body(body).jntadr[0]]
    return float(np.linalg.norm(data.qvel[adr:adr + 3]))


def _local(data: mujoco.MjData, point: np.ndarray, frame: str) -> np.ndarray:
    body = data.body(frame)
    return body.xmat.reshape(3, 3).T @ (point - body.xpos)


def _tilt_deg(data: mujoco.MjData, body: str) -> float:
    z = data.body(body).xmat.reshape(3, 3)[:, 2]
    return float(np.degrees(np.arccos(np.clip(z[2], -1.0, 1.0))))


def inside(data: mujoco.MjData, item: str, container: str,
           inner_half: tuple[float, float], height: float) -> bool:
    """The centre of ``item`` lies inside ``container``'s inner footprint, below its rim."""
    p = _local(data, data.body(item).xpos, container)
    return bool(abs(p[0]) < inner_half[0] and abs(p[1]) < inner_half[1] and 0.0 < p[2] < height)


def item_in_box(model: mujoco.MjModel, data: mujoco.MjData, layout: Layout, item: str,
                box_k: int) -> bool:
    """``item`` rests inside box ``box_k``."""
    bt = layout.box_types[box_k - 1]
    half = (bt.size[0] / 2 - bt.wall, bt.size[1] / 2 - bt.wall)
    return (inside(data, item, f"box{box_k}", half, bt.size[2])
            and body_speed(model, data, item) < REST_SPEED)


def item_in_bin(model: mujoco.MjModel, data: mujoco.MjData, layout: Layout, item: str,
                k: int) -> bool:
    """``item`` rests inside bin ``k``."""
    hb = layout.bin_half_size
    half = (hb[0] - layout.bin_wall, hb[1] - layout.bin_wall)
    return (inside(data, item, f"bin{k}", half, 2 * hb[2])
            and body_speed(model, data, item) < REST_SPEED)


def box_height(data: mujoco.MjData, layout: Layout, box_k: int) -> float:
    """Height (m) of box ``box_k``'s floor (its body origin) above the table top."""
    return float(data.body(f"box{box_k}").xpos[2] - layout.table_top)


def box_lifted(model: mujoco.MjModel, data: mujoco.MjData, layout: Layout, box_k: int) -> bool:
    """The box is lifted at least ``LIFT_MIN``, upright and steady."""
    return (box_height(data, layout, box_k) >= LIFT_MIN
            and _tilt_deg(data, f"box{box_k}") < MAX_TILT_DEG
            and body_speed(model, data, f"box{box_k}") < REST_SPEED)


def box_on_table(model: mujoco.MjModel, data: mujoco.MjData, layout: Layout,
                 box_k: int) -> bool:
    """The box stands on the table top, upright and at rest."""
    return (abs(box_height(data, layout, box_k)) < 0.004
            and _tilt_deg(data, f"box{box_k}") < MAX_TILT_DEG / 2
            and body_speed(model, data, f"box{box_k}") < REST_SPEED)

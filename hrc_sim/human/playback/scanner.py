"""The cell's sensors: the barcode scanner and the events the playback reports."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout


@dataclasses.dataclass(frozen=True)
class PlaybackEvent:
    """Something the cell's sensors report.

    Attributes:
        kind: ``barcode_read``, ``sheet_placed`` or ``tape_picked``.
        time_s: physics time (clip seconds).
        body: the object's body name.
        box_type: the box's type (barcode reads and sheets), else None.
        position: ``L``/``R`` where the box rests (barcode reads), else None.
    """

    kind: str
    time_s: float
    body: str
    box_type: int | None = None
    position: str | None = None


@dataclasses.dataclass(frozen=True)
class ScannerConfig:
    """When the scanner reads a box: it rests flat, steady, at a box position.

    Attributes:
        xy_tol: horizontal distance of the box's floor centre from ``pos_L``/``pos_R`` (m).
        z_tol: height of the box's floor above the table top (m).
        max_speed: linear speed (m/s).
        max_ang_speed: angular speed (rad/s).
        max_tilt_deg: tilt of the box's z axis from vertical (degrees).
    """

    xy_tol: float = 0.02
    z_tol: float = 0.005
    max_speed: float = 0.05
    max_ang_speed: float = 0.5
    max_tilt_deg: float = 5.0


class Scanner:
    """The barcode scanner: reads a free (not held) box resting at L or R, once per rest."""

    def __init__(self, model: mujoco.MjModel, layout: Layout = DEFAULT_LAYOUT,
                 config: ScannerConfig = ScannerConfig()) -> None:
        self.cfg = config
        self.top = layout.table_top
        self.sites = {p: model.site(f"pos_{p}").id for p in ("L", "R")}
        self.boxes = {}  # box -> (type, qpos address, dof address) of its free joint
        for k in (1, 2):
            j = model.joint(f"box{k}_free").id
            self.boxes[f"box{k}"] = (k, int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]))
        self.read: set[str] = set()
        self._cos_max_tilt = np.cos(np.radians(self.cfg.max_tilt_deg))

    def at(self, data: mujoco.MjData, box: str) -> str | None:
        """The position (L/R) where ``box`` now rests within tolerance, else None."""
        _, adr, dof = self.boxes[box]
        # a free joint's qpos is the body's world pose (current after mj_step, unlike xpos)
        pos = data.qpos[adr:adr + 3]
        q = data.qpos[adr + 3:adr + 7]
        cos_tilt = 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2) / max(float(q @ q), 1e-12)
        if abs(pos[2] - self.top) > self.cfg.z_tol or cos_tilt < self._cos_max_tilt:
            return None
        # |v| as np.linalg.norm takes it (sqrt of the dot product), without its overhead
        v, w = data.qvel[dof:dof + 3], data.qvel[dof + 3:dof + 6]
        if math.sqrt(v.dot(v)) > self.cfg.max_speed or \
                math.sqrt(w.dot(w)) > self.cfg.max_ang_speed:
            return None
        for p, sid in self.sites.items():
            off = pos[:2] - data.site_xpos[sid][:2]
            if math.sqrt(off.dot(off)) <= self.cfg.xy_tol:
                return p
        return None

    def update(self, data: mujoco.MjData, t: float, free: set[str]) -> list[PlaybackEvent]:
        """Read every free box that rests at a position and has not been read since it came."""
        events = []
        for box, (k, _, _) in self.boxes.items():
            where = self.at(data, box) if box in free else None
            if where is None:
                self.read.discard(box)
            elif box not in self.read:
                self.read.add(box)
                events.append(PlaybackEvent("barcode_read", t, box, k, where))
        return events

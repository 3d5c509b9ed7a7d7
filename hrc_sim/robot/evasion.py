"""The safety layer's evasion: a single arm leaving its path toward home, and back onto it.

Where backing along the path gains no distance from the person, :class:`Evasion` blends the arm
of a one-arm path toward its home posture, its TCP kept from dipping below its height on the path,
and back once the person is clear (docs/design.md §18). A part of
:class:`hrc_sim.robot.guard.SafetyLayer`, whose state (``data``, ``cfg``, the forward-kinematics
``_fk``, the evasion's share ``_evade`` and speed ``_evade_v``) it reads and sets.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from hrc_sim.robot.executor import Track
from hrc_sim.robot.planner import SIDE_SLICE, VMAX


class Evasion:
    """The evasion's methods of the safety layer (see the module docstring)."""

    data: Any
    model: Any
    cfg: Any

    def _may_leave(self, track: Track, p: float) -> bool:
        """``track`` moves one arm, whose TCP at index ``p`` is above the evasion floor."""
        if len(track.sides) != 1:
            return False
        key = (id(track), min(max(int(p), 0), track.end))
        if self._leave_key != key:
            fk = self._fk
            fk.qpos[:] = self.data.qpos
            fk.qpos[self._qadr] = track.q_ref[key[1]]
            mujoco.mj_kinematics(self.model, fk)
            self._leave_key = key
            self._leave_ok = float(fk.site_xpos[self._tcp[track.sides[0]]][2]) >= self._floor_z
        return self._leave_ok

    def _leave_path(self, track: Track, p: float, out: bool, clear: bool) -> None:
        """Move the arm of ``track`` off the path toward home (``out``), or back onto it once
        the person is ``clear`` (or the evasion has lasted ``hold_max_s`` after the event):
        ``track.offset`` is the evasion's share of the setpoints."""
        now = float(self.data.time)
        if out and self._evade == 0.0:
            self._evade_at = now
            self._plan_leave(track, p)
        if self._evade > 0.0 and not track.waiting and now - self._evade_at >= \
                self.cfg.hold_max_s:
            out, self._bound = False, True  # the bound: back to the path, then on under the cap
        back = self._evade > 0.0 and not out and (clear or self._bound)
        if self._evade == 0.0 and not out:
            return
        delta, top, dt = self._delta, self._top, self._dt
        target = top if out else -top if back else 0.0
        if target:
            target *= self._evasion_cap(math.copysign(1.0, target))
        step = top * dt / self.cfg.ramp_s
        v = self._evade_v
        v = target if abs(target - v) <= step else v + math.copysign(step, target - v)
        most = self.cfg.evade_share
        f = min(self._evade + v * dt, most)
        if f <= 0.0:
            self._evade, self._evade_v, track.offset = 0.0, 0.0, None
            return
        v = v if f < most else 0.0
        if f == self._evade and v == self._evade_v and track.offset is not None:
            return  # the same share and speed: the same setpoints
        self._evade, self._evade_v = f, v
        lift = float(np.interp(f, self._grid, self._dip)) * self._lift
        track.offset = delta * f + lift + self._ff * delta * self._evade_v

    def _evasion_cap(self, sign: float) -> float:
        """The share of the evasion's top rate (``sign`` +1 leaving the path, -1 coming back)
        within the PFL caps this suit frame (1: none binds): a robot geom that the evasion
        takes toward a near person geom closes in no faster than that region's cap, less the
        person's own speed, allows; one it takes away is not capped (moving away lowers the
        relative speed)."""
        mon = self.monitor
        if mon.separation_m >= self.free_m:
            return 1.0
        key = (mon.frame_time, self._evade_at, sign)
        if self._evade_cap_key == key:
            return self._evade_cap
        m, d = self.model, self.data
        qd = sign * self._top * self._delta
        fromto, best = np.zeros(6), 1.0
        for g_r, g_p in self._pairs():
            dist = mujoco.mj_geomDistance(m, d, g_r, g_p, self.free_m, fromto) - self._travel
            if dist >= self.free_m:
                continue
            mujoco.mj_jacGeom(m, d, self._jacp, self._jacr, g_r)
            lin = self._jacp[:, self._dadr] @ qd
            ang = self._jacr[:, self._dadr] @ qd
            toward = fromto[3:] - fromto[:3]
            n = float(math.sqrt(toward.dot(toward)))
            closing = (float(lin.dot(toward)) / n if n > 1e-9 else float(
                math.sqrt(lin.dot(lin)))) + float(math.sqrt(ang.dot(ang))) * self._rbound[g_r]
            if closing <= 1e-9:
                continue
            best = min(best, self._pair_cap(g_r, g_p, dist, True) / closing)
        self._evade_cap_key, self._evade_cap = key, best
        return best

    def _plan_leave(self, track: Track, p: float) -> None:
        """The evasion from index ``p``: the blend toward home (``_delta``), the TCP's dip
        along it (``_dip`` over the shares ``_grid``, by forward kinematics) and the joint
        motion that raises the TCP by 1 m (``_lift``, damped least squares)."""
        side = track.sides[0]
        sl, site = SIDE_SLICE[side], self._tcp[side]
        q = track.q_ref[min(max(int(p), 0), track.end)]
        self._delta = np.zeros_like(q)
        self._delta[sl] = self._home[sl] - q[sl]
        self._top = self.cfg.evade_speed * float(np.min(VMAX / np.maximum(np.abs(self._delta),
                                                                          1e-9)))
        fk, m = self._fk, self.model
        fk.qpos[:] = self.data.qpos
        self._grid = np.arange(0.0, self.cfg.evade_share + 1e-9, 0.05)
        z = []
        for f in self._grid:
            fk.qpos[self._qadr] = q + f * self._delta
            mujoco.mj_kinematics(m, fk)
            z.append(float(fk.site_xpos[site][2]))
        self._dip = np.maximum(z[0] - np.array(z), 0.0)
        fk.qpos[self._qadr] = q
        mujoco.mj_kinematics(m, fk)
        mujoco.mj_comPos(m, fk)
        jp, jr = self._jacp, self._jacr
        mujoco.mj_jacSite(m, fk, jp, jr, site)
        cols = self._dadr[sl]
        j = np.vstack([jp[:, cols], jr[:, cols]])
        self._lift = np.zeros_like(q)
        self._lift[sl] = j.T @ np.linalg.solve(j @ j.T + 1e-4 * np.eye(6), np.eye(6)[2])

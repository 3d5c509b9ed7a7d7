"""The person's body in the scene: the humanoid as mocap bodies, posed from the retargeted motion.

Each body of the humanoid becomes a mocap body of the scene holding its geoms and sites (named
under :data:`HUMAN_PREFIX`), posed at any clip time by the forward kinematics of the humanoid's
own model. The person has no degrees of freedom in the physics and collides with nothing; why:
docs/design.md §11.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hrc_sim.human.humanoid import BodyShape, humanoid_model, keypoint_sites
from hrc_sim.human.playback.errors import PlaybackError
from hrc_sim.human.playback.poses import nlerp
from hrc_sim.human.retarget import RetargetResult

HUMAN_PREFIX = "human/"


def add_person(spec: mujoco.MjSpec, shape: BodyShape | None) -> None:
    """Add the humanoid of ``shape`` to ``spec`` as mocap bodies (see the module docstring)."""
    h = humanoid_model(shape)
    mat = h.material(0) if h.nmat else None
    if mat is not None:
        spec.add_material(name=HUMAN_PREFIX + mat.name, rgba=list(mat.rgba),
                          specular=float(mat.specular[0]), shininess=float(mat.shininess[0]),
                          reflectance=float(mat.reflectance[0]), emission=float(mat.emission[0]))
    for b in range(1, h.nbody):
        body = spec.worldbody.add_body(name=HUMAN_PREFIX + h.body(b).name, mocap=True)
        for g in np.flatnonzero(h.geom_bodyid == b):
            name = h.geom(g).name
            geom = body.add_geom(type=mujoco.mjtGeom(int(h.geom_type[g])), size=h.geom_size[g],
                                 pos=h.geom_pos[g], quat=h.geom_quat[g], rgba=h.geom_rgba[g],
                                 group=int(h.geom_group[g]), contype=0,
                                 conaffinity=0, mass=0.0)
            if name:
                geom.name = HUMAN_PREFIX + name
            if mat is not None and h.geom_matid[g] >= 0:
                geom.material = HUMAN_PREFIX + h.material(int(h.geom_matid[g])).name
        for s in np.flatnonzero(h.site_bodyid == b):
            body.add_site(name=HUMAN_PREFIX + h.site(s).name,
                          type=mujoco.mjtGeom(int(h.site_type[s])), size=h.site_size[s],
                          pos=h.site_pos[s], quat=h.site_quat[s], rgba=h.site_rgba[s],
                          group=int(h.site_group[s]))


def person_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the person's geoms in a scene built with :func:`add_person`."""
    return np.array([g for g in range(model.ngeom)
                     if model.body(int(model.geom_bodyid[g])).name.startswith(HUMAN_PREFIX)],
                    dtype=int)


class HumanPlayback:
    """The humanoid's retargeted motion written into a scene built with :func:`add_person`.

    Args:
        model: the scene.
        result: the retargeted motion (its frame 0 is clip frame ``first_frame``).
        first_frame: clip frame of ``result.qpos[0]``.

    The pose between two suit frames interpolates the joints linearly and the root quaternion by
    normalised lerp; on a suit frame (within 1e-6 of a frame) it is that frame's ``qpos``.

    Attributes:
        qpos: (T, nq) the retargeted configurations (a copy of ``result.qpos``: only these are
            kept, not the result's per-frame ``errors`` and ``targets``, which nothing playing
            the scene reads and which made a kept world ~0.6 KiB per frame larger).
        shape: the humanoid's body shape.
    """

    def __init__(self, model: mujoco.MjModel, result: RetargetResult, first_frame: int) -> None:
        self.qpos = np.array(result.qpos)  # a copy (same dtype), not a view into the result
        self.shape = result.shape
        self.fps = result.fps
        self.t0 = first_frame / result.fps
        self.pose_model = humanoid_model(result.shape)
        self.pose_data = mujoco.MjData(self.pose_model)
        if self.pose_model.nq != self.qpos.shape[1]:
            raise PlaybackError(f"humanoid qpos size {self.qpos.shape[1]} does not match the "
                                f"humanoid model's {self.pose_model.nq}")
        h = self.pose_model
        bodies = [model.body(HUMAN_PREFIX + h.body(b).name) for b in range(1, h.nbody)]
        self.mocap = np.array([model.body_mocapid[b.id] for b in bodies], dtype=int)
        if (self.mocap < 0).any():
            raise PlaybackError("the scene's humanoid bodies are not mocap bodies (add_person)")
        self.quat = slice(3, 7)  # the root's quaternion within the humanoid's qpos
        self.sites = {k: model.site(HUMAN_PREFIX + s).id for k, s in keypoint_sites().items()}
        lo = int(self.mocap.min())
        contiguous = bool((self.mocap == np.arange(lo, lo + len(self.mocap))).all())
        self._slot = slice(lo, lo + len(self.mocap)) if contiguous else self.mocap
        # the mocap poses of each suit frame once computed (filled on first use): a session's
        # frames are posed again by every run over them (the reactive run and each decision's)
        n = len(self.qpos)
        self._frame_pos = np.empty((n, len(self.mocap), 3))
        self._frame_quat = np.empty((n, len(self.mocap), 4))
        self._posed = np.zeros(n, dtype=bool)

    @property
    def end_s(self) -> float:
        """Clip time of the last retargeted frame."""
        return self.t0 + (len(self.qpos) - 1) / self.fps

    def qpos_at(self, t: float) -> np.ndarray:
        """Humanoid qpos at clip time ``t`` (clamped to the retargeted range)."""
        q = self.qpos
        f = float(np.clip((t - self.t0) * self.fps, 0.0, len(q) - 1))
        nearest = round(f)
        if abs(f - nearest) < 1e-6:  # on a suit frame (the closed loop poses only there)
            return q[nearest]
        i = min(int(f), len(q) - 2) if len(q) > 1 else 0
        w = f - i
        out = (1 - w) * q[i] + w * q[min(i + 1, len(q) - 1)]
        out[self.quat] = nlerp(q[i, self.quat], q[min(i + 1, len(q) - 1), self.quat],
                                np.array(w))
        return out

    def _frame(self, t: float) -> int | None:
        """The suit frame ``t`` lies on (within 1e-6 of it, as :meth:`qpos_at` takes it), else
        None."""
        n = len(self._posed)
        f = min(max((t - self.t0) * self.fps, 0.0), n - 1.0)
        nearest = round(f)
        return nearest if abs(f - nearest) < 1e-6 else None

    def apply(self, data: mujoco.MjData, t: float) -> None:
        """Pose the person's mocap bodies at clip time ``t``.

        On a suit frame the poses are remembered (the same forward kinematics gives the same
        numbers, so a replayed frame is copied instead of recomputed); between frames they are
        computed each time.
        """
        k = self._frame(t)
        if k is None or not self._posed[k]:
            h, hd = self.pose_model, self.pose_data
            hd.qpos[:] = self.qpos_at(t)
            mujoco.mj_kinematics(h, hd)
            if k is None:
                data.mocap_pos[self._slot] = hd.xpos[1:]
                data.mocap_quat[self._slot] = hd.xquat[1:]
                return
            self._frame_pos[k] = hd.xpos[1:]
            self._frame_quat[k] = hd.xquat[1:]
            self._posed[k] = True
        data.mocap_pos[self._slot] = self._frame_pos[k]
        data.mocap_quat[self._slot] = self._frame_quat[k]

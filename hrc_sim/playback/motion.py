"""The person's motion in the scene: retargeted once per BVH content, written kinematically.

:func:`cached_retarget` turns a clip into humanoid ``qpos`` (:func:`hrc_sim.retarget.retarget`,
cached under ``<cache>/retarget``); :class:`HumanPlayback` writes that motion into the scene
at any clip time (joints interpolated linearly, the root quaternion by normalised lerp) with
zero velocity: the humanoid is the person's body for the eye and for keypoint checks, never a
force (see :mod:`hrc_sim.playback`).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import mujoco
import numpy as np

from hrc_sim.humanoid import keypoint_sites
from hrc_sim.mocap.dataset import cache_root
from hrc_sim.playback.errors import PlaybackError
from hrc_sim.playback.poses import nlerp
from hrc_sim.retarget import (
    IKConfig,
    RetargetError,
    RetargetResult,
    detect_mapping,
    keypoints_from_joints,
    load_result,
    retarget,
)

HUMAN_PREFIX = "human/"
CACHE_VERSION = 2
"""Bump when the retargeter's output changes, so cached playback motion is recomputed (2: the
whole clip per entry, solved by :mod:`hrc_sim.ik`)."""


def cache_path(bvh_path: str | os.PathLike, config: IKConfig | None = None,
               cache_dir: str | os.PathLike | None = None) -> Path:
    """``<cache>/retarget/<key>.npz`` of a BVH: its content hash, the solver settings and
    :data:`CACHE_VERSION` (the file's name and place do not matter, its bytes do)."""
    digest = hashlib.sha256(Path(bvh_path).read_bytes()).hexdigest()
    key = hashlib.sha256(f"{digest}|{config or IKConfig()!r}|{CACHE_VERSION}".encode())
    folder = Path(cache_dir) if cache_dir is not None else cache_root()
    return folder / "retarget" / f"{key.hexdigest()[:24]}.npz"


def session_motion(bvh_path: str | os.PathLike, clip=None, config: IKConfig | None = None,
                   cache_dir: str | os.PathLike | None = None) -> tuple[RetargetResult, bool]:
    """The whole clip of a BVH retargeted, computed once: ``(result, was_cached)``.

    Every range, phase and command of one session shares this one solve (and one body shape,
    fitted on the whole clip). The file (:func:`cache_path`) is written atomically
    (:meth:`RetargetResult.save`), so a crash or two processes filling it at once never leave
    a half file; a damaged one is recomputed. ``clip``: the BVH already read (else read here).
    """
    path = cache_path(bvh_path, config, cache_dir)
    if path.is_file():
        try:
            return load_result(path), True
        except RetargetError:
            path.unlink(missing_ok=True)  # a foreign or damaged file: recompute
    if clip is None:
        from hrc_sim.mocap import read_bvh

        clip = read_bvh(bvh_path)
    kp, kp_names = suit_keypoints(clip)
    result = retarget(kp, kp_names, clip.fps, config=config or IKConfig())
    path.parent.mkdir(parents=True, exist_ok=True)
    result.save(path)
    return result, False


def cached_retarget(bvh_path: str | os.PathLike, clip, start: int = 0, stop: int | None = None,
                    config: IKConfig | None = None, cache_dir: str | os.PathLike | None = None
                    ) -> RetargetResult:
    """The retargeted humanoid motion of frames [start, stop) of a BVH: the range of the whole
    clip's motion (:func:`session_motion`), so a second range of the session costs no solve."""
    return session_motion(bvh_path, clip, config, cache_dir)[0].frames(start, stop)


def suit_keypoints(clip) -> tuple[np.ndarray, tuple[str, ...]]:
    """Canonical keypoints (T, K, 3) of a clip and their names (the retargeter's mapping)."""
    names = list(clip.skeleton.names)
    kp, kp_names = keypoints_from_joints(np.asarray(clip.positions()), names,
                                         detect_mapping(names))
    return kp, tuple(kp_names)


class HumanPlayback:
    """The humanoid's retargeted motion written into a scene model, kinematically.

    Args:
        model: the scene with the humanoid attached under :data:`HUMAN_PREFIX`.
        result: the retargeted motion (its frame 0 is clip frame ``first_frame``).
        first_frame: clip frame of ``result.qpos[0]``.
    """

    def __init__(self, model: mujoco.MjModel, result: RetargetResult, first_frame: int) -> None:
        self.result = result
        self.fps = result.fps
        self.t0 = first_frame / result.fps
        root = model.joint(HUMAN_PREFIX + "root").id
        jids = [j for j in range(model.njnt) if model.joint(j).name.startswith(HUMAN_PREFIX)]
        self.qadr = np.concatenate([np.arange(model.jnt_qposadr[j], model.jnt_qposadr[j] + (
            7 if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 1)) for j in jids])
        self.dadr = np.concatenate([np.arange(model.jnt_dofadr[j], model.jnt_dofadr[j] + (
            6 if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 1)) for j in jids])
        if len(self.qadr) != result.qpos.shape[1]:
            raise PlaybackError(f"humanoid qpos size {result.qpos.shape[1]} does not match the "
                                f"scene's {len(self.qadr)}")
        self.quat = slice(3, 7)  # the root's quaternion within the humanoid's qpos
        assert model.jnt_qposadr[root] == self.qadr[0]
        self.sites = {k: model.site(HUMAN_PREFIX + s).id for k, s in keypoint_sites().items()}

    @property
    def end_s(self) -> float:
        """Clip time of the last retargeted frame."""
        return self.t0 + (len(self.result.qpos) - 1) / self.fps

    def qpos_at(self, t: float) -> np.ndarray:
        """Humanoid qpos at clip time ``t`` (clamped to the retargeted range)."""
        q = self.result.qpos
        f = float(np.clip((t - self.t0) * self.fps, 0.0, len(q) - 1))
        i = min(int(f), len(q) - 2) if len(q) > 1 else 0
        w = f - i
        out = (1 - w) * q[i] + w * q[min(i + 1, len(q) - 1)]
        out[self.quat] = nlerp(q[i, self.quat], q[min(i + 1, len(q) - 1), self.quat],
                                np.array(w))
        return out

    def apply(self, data: mujoco.MjData, t: float) -> None:
        """Write the pose at ``t`` and zero the humanoid's velocities."""
        data.qpos[self.qadr] = self.qpos_at(t)
        data.qvel[self.dadr] = 0.0

"""The person's motion in the scene: retargeted once per BVH content, written kinematically.

:func:`cached_retarget` turns a clip into humanoid ``qpos``
(:func:`hrc_sim.human.retarget.retarget`,
cached under ``<cache>/retarget``); :class:`hrc_sim.human.playback.person.HumanPlayback` writes that
motion into the scene at any clip time (see :mod:`hrc_sim.human.playback`).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import mujoco
import numpy as np

from hrc_sim.human.mocap.dataset import cache_root
from hrc_sim.human.mocap.suit import Placement, place_clip
from hrc_sim.human.retarget import (
    IKConfig,
    RetargetError,
    RetargetResult,
    detect_mapping,
    keypoints_from_joints,
    load_result,
    retarget,
)

CACHE_VERSION = 2
"""Bump when the retargeter's output changes, so cached playback motion is recomputed (2: the
whole clip per entry, solved by :mod:`hrc_sim.human.ik`)."""


def cache_path(bvh_path: str | os.PathLike, config: IKConfig | None = None,
               cache_dir: str | os.PathLike | None = None) -> Path:
    """``<cache>/retarget/<key>.npz`` of a BVH: its content hash, the solver settings and
    :data:`CACHE_VERSION` (the file's name and place do not matter, its bytes do), the versions
    of mujoco and numpy that solve it, and the ``placement`` of the annotation beside it, if
    any: a recording moved elsewhere in the cell is another motion."""
    digest = hashlib.sha256(Path(bvh_path).read_bytes()).hexdigest()
    placement = annotated_placement(bvh_path)
    moved = "" if placement is None else f"|{placement.as_dict()!r}"
    solvers = f"mujoco {mujoco.__version__} numpy {np.__version__}"
    key = hashlib.sha256(
        f"{digest}|{config or IKConfig()!r}|{CACHE_VERSION}|{solvers}{moved}".encode())
    folder = Path(cache_dir) if cache_dir is not None else cache_root()
    return folder / "retarget" / f"{key.hexdigest()[:24]}.npz"


def annotated_placement(bvh_path: str | os.PathLike) -> Placement | None:
    """The ``placement`` of the annotation beside a BVH (``None`` without one); an unreadable
    annotation counts as none here, the session loader reports it."""
    try:
        raw = json.loads(Path(bvh_path).with_suffix(".json").read_text())
        return Placement.from_dict(raw["placement"]) if "placement" in raw else None
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return None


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
        from hrc_sim.human.mocap import read_bvh

        clip = read_bvh(bvh_path)
        placement = annotated_placement(bvh_path)
        if placement is not None:  # the motion the player shows: moved into the cell
            clip = place_clip(clip, placement)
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

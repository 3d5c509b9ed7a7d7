"""Retarget any motion clip onto the CMU humanoid (per-frame IK, warm-started).

Turns source keypoints (T, K, 3) into humanoid ``qpos`` (T, nq) whose keypoint sites follow
them: keypoints by the rig table's mappings (:data:`SOURCE_MAPPINGS`), the body reshaped to the
source, then :mod:`hrc_sim.human.ik`. The method and its known limits: docs/design.md §10.
``python -m hrc_sim.retarget CLIP.bvh --out OUT.npz`` writes ``qpos``, ``fps``, ``errors``,
``keypoints``, ``targets`` and the body shape.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.human.humanoid import KEYPOINTS, BodyShape, humanoid_model
from hrc_sim.human.ik import TWIST_SEEDS, ClipSolver, IKConfig, initial_root, relaxed_pose
from hrc_sim.human.mocap.rigs import RIGS, RigError, match_rig, retarget_keypoints
from hrc_sim.util.atomic import atomic_path
from hrc_sim.util.cli import progress_bar


class RetargetError(ValueError):
    """Bad input to the retargeter (shapes, NaN, unknown names, missing files)."""


# Keys are canonical keypoints; values a source joint (centre), or a tuple whose mean is used.
SOURCE_MAPPINGS: dict[str, dict[str, str | tuple[str, ...]]] = {
    rig.key: retarget_keypoints(rig) for rig in RIGS}
"""Every known skeleton (:data:`hrc_sim.human.mocap.rigs.RIGS`); :func:`detect_mapping` picks the
one
whose joints a clip has."""
ROKOKO21_KEYPOINTS, CMU_MOTIONBUILDER_KEYPOINTS, CMU_3DSMAX_KEYPOINTS, CC_KEYPOINTS = (
    list(SOURCE_MAPPINGS.values())[:4])
"""Our suit (``hrc_sim.human.mocap.ROKOKO21``), the CMU skeleton under cgspeed's MotionBuilder- and
3dsMax-friendly names, and the iClone Character Creator rig."""
_posture, _initial_root = relaxed_pose, initial_root  # the names tests and benchmarks know


@dataclasses.dataclass
class RetargetResult:
    """Humanoid motion and how well it follows the source.

    Attributes:
        qpos: (T, nq) configurations of ``humanoid_model(shape)``; root quaternion (w, x, y, z).
        errors: (T, K) distance of each keypoint site from its target, metres.
        fps: frames per second of the clip.
        names: the K keypoint names of ``errors`` and ``targets``.
        targets: (T, K, 3) the source keypoints, metres, z up.
        shape: the humanoid's body shape the motion was solved on.
    """

    qpos: np.ndarray
    errors: np.ndarray
    fps: float
    names: tuple[str, ...]
    targets: np.ndarray
    shape: BodyShape

    @property
    def mean_err(self) -> float:
        """Mean keypoint error over all frames and keypoints, metres."""
        return float(self.errors.mean())

    @property
    def max_err(self) -> float:
        """Largest keypoint error in the clip, metres."""
        return float(self.errors.max())

    def frames(self, start: int = 0, stop: int | None = None) -> RetargetResult:
        """Frames [start, stop) of the motion (views of the arrays; same body shape)."""
        return dataclasses.replace(self, qpos=self.qpos[start:stop],
                                   errors=self.errors[start:stop],
                                   targets=self.targets[start:stop])

    def summary(self) -> str:
        """The one-line report the CLI prints."""
        return f"mean_err_cm={100 * self.mean_err:.2f} max_err_cm={100 * self.max_err:.2f}"

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write an ``.npz`` atomically (temp file in the same folder, then ``os.replace``)."""
        path = Path(path)
        seg_names = [n for n, _ in self.shape.segments]
        seg_values = [v for _, v in self.shape.segments]
        with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as f:
            np.savez(
                f, qpos=self.qpos, fps=np.float64(self.fps), errors=self.errors,
                keypoints=np.array(self.names), targets=self.targets,
                shape_scale=np.float64(self.shape.scale),
                shape_segments=np.array(seg_names, dtype=str),
                shape_factors=np.array(seg_values, dtype=float),
            )


def load_result(path: str | os.PathLike[str]) -> RetargetResult:
    """Read what :meth:`RetargetResult.save` wrote."""
    try:
        with np.load(path, allow_pickle=False) as z:
            shape = BodyShape(
                scale=float(z["shape_scale"]),
                segments=tuple(zip(z["shape_segments"].tolist(),
                                   z["shape_factors"].tolist(), strict=True)),
            )
            return RetargetResult(
                qpos=z["qpos"], errors=z["errors"], fps=float(z["fps"]),
                names=tuple(z["keypoints"].tolist()), targets=z["targets"], shape=shape)
    except (OSError, KeyError, ValueError) as e:
        raise RetargetError(f"{path}: not a retarget result ({e})") from e


# --- Keypoints from a source skeleton ---


def detect_mapping(joint_names: Sequence[str]) -> dict[str, str | tuple[str, ...]]:
    """The mapping of :data:`SOURCE_MAPPINGS` of the rig that fits ``joint_names``
    (:func:`hrc_sim.human.mocap.rigs.match_rig`), in the skeleton's own joint names."""
    try:
        rig, names = match_rig(tuple(joint_names))
    except RigError as exc:
        raise RetargetError(f"no known keypoint mapping fits this skeleton: {exc}") from None
    return {k: names[v] if isinstance(v, str) else tuple(names[j] for j in v)
            for k, v in SOURCE_MAPPINGS[rig.key].items()}


def keypoints_from_joints(
    positions: np.ndarray,
    joint_names: Sequence[str],
    mapping: Mapping[str, str | Sequence[str]],
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Canonical keypoints from world joint positions.

    Args:
        positions: (T, J, 3) joint positions, metres.
        joint_names: the J joint names.
        mapping: canonical keypoint -> joint name or tuple of joint names (mean).

    Returns:
        ``(keypoints (T, K, 3), names)`` in :data:`KEYPOINTS` order.
    """
    index = {n: i for i, n in enumerate(joint_names)}
    names, columns = [], []
    for kp in KEYPOINTS:
        if kp not in mapping:
            continue
        src = (mapping[kp],) if isinstance(mapping[kp], str) else tuple(mapping[kp])
        missing = [j for j in src if j not in index]
        if missing:
            raise RetargetError(f"keypoint {kp!r}: joint(s) {missing} not in the skeleton")
        columns.append(positions[:, [index[j] for j in src]].mean(axis=1))
        names.append(kp)
    unknown = set(mapping) - set(KEYPOINTS)
    if unknown:
        raise RetargetError(f"unknown keypoint name(s) in mapping: {sorted(unknown)}")
    return np.stack(columns, axis=1), tuple(names)


# --- The solver ---


def _check_input(keypoints: np.ndarray, names: Sequence[str], fps: float) -> np.ndarray:
    kp = np.asarray(keypoints, dtype=float)
    if kp.ndim != 3 or kp.shape[2] != 3 or kp.shape[0] == 0:
        raise RetargetError(f"keypoints must have shape (T>0, K, 3), got {kp.shape}")
    if len(names) != kp.shape[1]:
        raise RetargetError(f"{len(names)} names for {kp.shape[1]} keypoints")
    unknown = [n for n in names if n not in KEYPOINTS]
    if unknown:
        raise RetargetError(f"unknown keypoint name(s) {unknown}; known: {', '.join(KEYPOINTS)}")
    if len(set(names)) != len(names):
        raise RetargetError(f"duplicate keypoint names in {list(names)}")
    if not np.all(np.isfinite(kp)):
        t, k = np.argwhere(~np.isfinite(kp))[0][:2]
        raise RetargetError(f"keypoints contain NaN/inf (first at frame {t}, {names[k]!r})")
    if not (np.isfinite(fps) and fps > 0):
        raise RetargetError(f"fps must be positive, got {fps}")
    return kp


def retarget(
    keypoints: np.ndarray,
    names: Sequence[str],
    fps: float,
    scale: float | None = None,
    config: IKConfig | None = None,
    progress: bool = False,
) -> RetargetResult:
    """Solve humanoid configurations whose keypoint sites follow the given keypoints.

    Args:
        keypoints: (T, K, 3) world positions in metres, z up.
        names: the K canonical keypoint names (:data:`hrc_sim.human.humanoid.KEYPOINTS`).
        fps: frames per second of the source.
        scale: ``None`` fits every segment of the humanoid to the source
            (:meth:`BodyShape.fit`); a number scales dm_control's humanoid uniformly by it
            (``1.0``: the humanoid as dm_control ships it).
        config: solver settings.
        progress: a progress bar of the frames (:func:`hrc_sim.util.cli.progress_bar`; off by
            default: the worker processes of ``prepare`` retarget too).

    Returns:
        The motion (``qpos`` for ``humanoid_model(result.shape)``) and per-frame errors.

    Raises:
        RetargetError: on wrong shapes, NaN, unknown or duplicate names, or a bad fps/scale.
    """
    kp = _check_input(keypoints, names, fps)
    names = tuple(names)
    config = config or IKConfig()
    if scale is None:
        shape = BodyShape.fit(kp, names)
    elif np.isfinite(scale) and scale > 0:
        shape = BodyShape.uniform(scale)
    else:
        raise RetargetError(f"scale must be positive, got {scale}")
    model = humanoid_model(shape)
    solver = ClipSolver(model, names, kp[0], config)
    n_frames = kp.shape[0]
    qpos = np.empty((n_frames, model.nq))
    errors = np.empty((n_frames, len(names)))
    with progress_bar(n_frames, "retargeting", "frame", progress) as bar:
        for t in range(n_frames):
            qpos[t], errors[t] = solver.frame(t, kp[t])
            bar.update(1)
    return RetargetResult(qpos=qpos, errors=errors, fps=float(fps), names=names,
                          targets=kp, shape=shape)


def retarget_clip(
    clip: Any,
    mapping: Mapping[str, str | Sequence[str]] | None = None,
    scale: float | None = None,
    config: IKConfig | None = None,
) -> RetargetResult:
    """Retarget an ``hrc_sim.human.mocap.Clip`` (any skeleton :data:`SOURCE_MAPPINGS` knows).

    Args:
        clip: a clip with ``positions() -> (T, J, 3)`` in metres (z up), ``fps`` and
            ``skeleton.names``.
        mapping: canonical keypoint -> joint(s); detected from the joint names when omitted.
        scale: see :func:`retarget`.
        config: solver settings.
    """
    joint_names = list(clip.skeleton.names)
    mapping = mapping if mapping is not None else detect_mapping(joint_names)
    kp, names = keypoints_from_joints(np.asarray(clip.positions()), joint_names, mapping)
    return retarget(kp, names, clip.fps, scale=scale, config=config)


__all__ = ["SOURCE_MAPPINGS", "TWIST_SEEDS", "IKConfig", "RetargetError", "RetargetResult",
           "detect_mapping", "keypoints_from_joints", "load_result", "retarget", "retarget_clip"]

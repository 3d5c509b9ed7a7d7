"""Clips: a skeleton moving over time, and its world joint positions by forward kinematics.

Rotations are local rotation matrices ``rotations[t, j]`` (joint j relative to its parent, in the
world axes of the rest pose), so bone lengths are constant by construction. World frame: metres,
z up. The forward kinematics: docs/design.md §7, "BVH and clips".
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from hrc_sim.human.mocap.rotations import apply, matmul
from hrc_sim.human.mocap.skeleton import MocapError, Skeleton


@dataclass(eq=False)
class Clip:
    """A motion clip.

    Attributes:
        skeleton: the joints (ROKOKO21 or a BVH file's own skeleton).
        fps: frames per second.
        root_pos: (T, 3) world position of the root joint, metres.
        rotations: (T, J, 3, 3) local rotation matrices (see the module docstring).
        source: where the clip came from (a file path), used in error messages.
        source_line: line of the file's ROOT declaration (0 when not from a file).
        meta: free-form facts about the source (``read_bvh`` puts ``unit_scale`` here).
    """

    skeleton: Skeleton
    fps: float
    root_pos: np.ndarray
    rotations: np.ndarray
    source: str = "<clip>"
    source_line: int = 0
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.root_pos = np.asarray(self.root_pos, dtype=np.float64)
        self.rotations = np.asarray(self.rotations, dtype=np.float64)
        t, j = self.root_pos.shape[0], self.skeleton.n_joints
        if self.root_pos.shape != (t, 3) or self.rotations.shape != (t, j, 3, 3):
            raise MocapError(
                f"{self.source}:{self.source_line}: clip shapes root_pos {self.root_pos.shape}, "
                f"rotations {self.rotations.shape} do not fit {t} frames x {j} joints")
        if not self.fps > 0:
            raise MocapError(f"{self.source}:{self.source_line}: fps must be > 0, got {self.fps}")

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.root_pos.shape[0])

    @property
    def duration_s(self) -> float:
        """Length in seconds (frames / fps)."""
        return self.n_frames / float(self.fps)

    def global_rotations(self) -> np.ndarray:
        """(T, J, 3, 3) world orientation of every joint."""
        return self._fk()[1]

    def positions(self) -> np.ndarray:
        """(T, J, 3) world joint positions in metres by vectorised forward kinematics."""
        return self._fk()[0]

    def _fk(self) -> tuple[np.ndarray, np.ndarray]:
        sk = self.skeleton
        t, j = self.n_frames, sk.n_joints
        pos = np.empty((t, j, 3))
        glob = np.empty((t, j, 3, 3))
        pos[:, 0] = self.root_pos
        glob[:, 0] = self.rotations[:, 0]
        for k in range(1, j):
            p = sk.parents[k]
            pos[:, k] = pos[:, p] + apply(glob[:, p], sk.offsets[k])
            glob[:, k] = matmul(glob[:, p], self.rotations[:, k])
        return pos, glob

    def slice(self, start: int, stop: int) -> Clip:
        """Frames [start, stop) as a new clip."""
        return Clip(self.skeleton, self.fps, self.root_pos[start:stop].copy(),
                    self.rotations[start:stop].copy(), self.source, self.source_line,
                    dict(self.meta))


def keypoints(clip: Clip, mapping: Mapping[str, str]) -> np.ndarray:
    """World positions (T, K, 3) of the mapped joints, in the mapping's key order.

    Args:
        clip: any clip.
        mapping: target keypoint name (a ROKOKO21 joint name) -> joint name in ``clip.skeleton``,
            e.g. :data:`hrc_sim.human.mocap.skeleton.CMU_MAPPING`.

    Raises:
        MocapError: a mapped joint is not in the clip's skeleton (names the file and the joint).
    """
    names = clip.skeleton.names
    idx = []
    for ours, theirs in mapping.items():
        if theirs not in names:
            raise MocapError(
                f"{clip.source}:{clip.source_line}: unknown joint {theirs!r} in mapping "
                f"(wanted for {ours!r}); the skeleton has {len(names)} joints")
        idx.append(names.index(theirs))
    return clip.positions()[:, idx]

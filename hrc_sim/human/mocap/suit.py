"""Any rig's clip as the suit's frames: the 21 joints of ROKOKO21, in the cell, at the suit's rate.

A lab's recording comes in its own rig, frame rate and room frame; :func:`suit_frames` (the rig
table), :class:`Placement` (room frame to cell) and :func:`resample` (onto the suit's 100 fps)
bring it there. A clip already in ROKOKO21 passes unchanged, bit for bit (docs/design.md §8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_sim.human.mocap.clip import Clip
from hrc_sim.human.mocap.rigs import RigError, match_rig
from hrc_sim.human.mocap.rotations import apply, matmul
from hrc_sim.human.mocap.skeleton import ROKOKO21, MocapError

SUIT_FPS = 100.0
"""Frames per second of the suit frames the learner sees (the default data set's rate)."""


@dataclass(frozen=True)
class Placement:
    """Where a recording's room frame lies in the cell: ``cell = Rz(heading) @ room + offset``.

    Attributes:
        offset: (x, y) shift in metres, applied after the turn.
        heading_deg: turn about the vertical axis, degrees, counter-clockwise seen from above.
    """

    offset: tuple[float, float] = (0.0, 0.0)
    heading_deg: float = 0.0

    @property
    def rotation(self) -> np.ndarray:
        """The 3 x 3 turn about z."""
        a = np.radians(self.heading_deg)
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Points (..., 3) of the room frame in the cell."""
        out = apply(self.rotation, np.asarray(points, dtype=np.float64))
        out[..., :2] += np.asarray(self.offset, dtype=np.float64)
        return out

    def inverse(self) -> Placement:
        """The placement that takes the cell back to the room frame."""
        back = Placement((0.0, 0.0), -self.heading_deg).apply(
            np.array([-self.offset[0], -self.offset[1], 0.0]))
        return Placement((float(back[0]), float(back[1])), -self.heading_deg)

    def as_dict(self) -> dict:
        """The annotation's ``placement`` entry."""
        return {"offset": [round(float(v), 4) for v in self.offset],
                "heading_deg": round(float(self.heading_deg), 3)}

    @classmethod
    def from_dict(cls, raw: dict) -> Placement:
        """From the annotation's ``placement`` entry."""
        off = raw["offset"]
        return cls((float(off[0]), float(off[1])), float(raw["heading_deg"]))


def place_clip(clip: Clip, placement: Placement) -> Clip:
    """The same motion with its root moved into the cell (every joint follows by kinematics)."""
    rot = placement.rotation
    rotations = clip.rotations.copy()
    rotations[:, 0] = matmul(rot, rotations[:, 0])
    return Clip(clip.skeleton, clip.fps, placement.apply(clip.root_pos), rotations, clip.source,
                clip.source_line, dict(clip.meta))


def suit_frames(clip: Clip) -> np.ndarray:
    """(T, 21, 3) world positions of the suit's joints (ROKOKO21 order) for a clip of any rig of
    :data:`hrc_sim.human.mocap.rigs.RIGS`.

    Raises:
        MocapError: the clip's rig is unknown (one line: the file and the joints it lacks).
    """
    names = clip.skeleton.names
    if names == ROKOKO21.names:
        return clip.positions()
    try:
        rig, have = match_rig(names, clip.source)
    except RigError as exc:
        raise MocapError(str(exc)) from None
    pos = clip.positions()
    glob = None if rig.has_toes else clip.global_rotations()
    out = np.empty((clip.n_frames, ROKOKO21.n_joints, 3))
    trunk = {"hips": rig.root, "spine": rig.spine, "chest": rig.chest, "neck": rig.neck,
             "head": rig.head}
    parts = {"shoulder": None, "upper_arm": "upper_arm", "forearm": "forearm", "hand": "hand",
             "thigh": "thigh", "shin": "shin", "foot": "foot", "toe": "toe"}
    ends = dict(clip.skeleton.end_sites)
    for j, ours in enumerate(ROKOKO21.names):
        if ours in trunk:
            out[:, j] = pos[:, names.index(have[trunk[ours]])]
            continue
        side, part = ours[0], parts[ours[2:]]
        theirs = rig.clavicle_joint(side) if part is None else rig.joint(side, part)
        k = names.index(have[theirs])
        if part == "toe" and glob is not None:
            if k not in ends:
                raise MocapError(f"{clip.source}: {rig.label} rig: joint {names[k]!r} has no "
                                 "End Site to stand in for the toe")
            out[:, j] = pos[:, k] + apply(glob[:, k], np.asarray(ends[k], dtype=np.float64))
        else:
            out[:, j] = pos[:, k]
    return out


def resample(frames: np.ndarray, fps: float, to_fps: float = SUIT_FPS) -> np.ndarray:
    """Frames (T, ...) at ``fps`` linearly interpolated at ``to_fps`` over the same span (the
    first frame kept; the last new frame at or before the last old one)."""
    if abs(fps - to_fps) < 1e-9 * to_fps or frames.shape[0] < 2:
        return frames
    t_old = np.arange(frames.shape[0]) / fps
    n_new = int(np.floor(t_old[-1] * to_fps + 1e-6)) + 1
    t_new = np.arange(n_new) / to_fps
    i = np.clip(np.searchsorted(t_old, t_new, side="right") - 1, 0, frames.shape[0] - 2)
    w = ((t_new - t_old[i]) * fps).reshape((-1,) + (1,) * (frames.ndim - 1))
    return (1.0 - w) * frames[i] + w * frames[i + 1]

"""Skeletons: joint names, parents and rest offsets; the Rokoko-like body and keypoint mappings.

A joint's *position* is its joint centre (``l_forearm`` = left elbow, ``l_hand`` = left wrist,
``l_shin`` = left knee, ``l_foot`` = left ankle, ``l_toe`` = ball of the left foot). Offsets are
in metres in the world frame of :mod:`hrc_sim.cell.layout` (z up) for the rest pose: a T-pose facing
+x, +y to the body's left. Skeletons read from a BVH file keep that file's joints, and their
offsets are converted to the same frame and to metres (see :mod:`hrc_sim.human.mocap.bvh`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hrc_sim.human.mocap.rigs import RIGS, Rig, RigError, match_rig


class MocapError(ValueError):
    """A motion file or clip that cannot be used; the message is ``"<file>:<line>: <problem>"``."""


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint tree in topological order (every parent index is smaller than its child's).

    Attributes:
        names: joint names, unique.
        parents: parent index per joint, -1 for the root (joint 0).
        offsets: (J, 3) offset of each joint from its parent in the rest pose, metres. The root's
            offset is zero: a clip's ``root_pos`` holds the root's world position.
        end_sites: (leaf joint index, offset) pairs, the BVH "End Site" of a leaf (head top,
            finger tip, toe tip); used only when writing BVH.
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    end_sites: tuple[tuple[int, tuple[float, float, float]], ...] = field(default=())

    def __post_init__(self) -> None:
        names, parents = tuple(self.names), tuple(int(p) for p in self.parents)
        offsets = np.array(self.offsets, dtype=np.float64).reshape(-1, 3)
        if not names or len(names) != len(parents) or len(names) != len(offsets):
            raise MocapError(
                f"skeleton: {len(names)} names, {len(parents)} parents, {len(offsets)} offsets")
        if len(set(names)) != len(names):
            raise MocapError("skeleton: duplicate joint names")
        if parents[0] != -1 or any(not 0 <= p < j for j, p in enumerate(parents) if j > 0):
            raise MocapError("skeleton: joints must be in topological order with root 0")
        offsets.setflags(write=False)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "parents", parents)
        object.__setattr__(self, "offsets", offsets)

    @property
    def n_joints(self) -> int:
        """Number of joints J."""
        return len(self.names)

    @property
    def edges(self) -> list[tuple[int, int]]:
        """The bone graph as (child, parent) index pairs, one per non-root joint."""
        return [(j, p) for j, p in enumerate(self.parents) if p >= 0]

    def index(self, name: str) -> int:
        """Index of joint ``name``; MocapError naming the joint when absent."""
        try:
            return self.names.index(name)
        except ValueError:
            raise MocapError(f"skeleton: unknown joint {name!r}") from None

    def bone_lengths(self) -> np.ndarray:
        """(J,) length of each joint's offset from its parent (0 for the root)."""
        return np.linalg.norm(self.offsets, axis=1)

    def scaled(self, factor: float) -> Skeleton:
        """The same skeleton with every offset (and end site) multiplied by ``factor``."""
        ends = tuple((j, tuple(float(v) * factor for v in off)) for j, off in self.end_sites)
        return Skeleton(self.names, self.parents, self.offsets * factor, ends)

    def with_offsets(self, offsets: np.ndarray) -> Skeleton:
        """The same joints with new rest offsets (J, 3)."""
        return Skeleton(self.names, self.parents, offsets, self.end_sites)


def _rokoko21() -> Skeleton:
    """The 21-joint Rokoko-like body, 1.72 m tall, standing hip-joint height 0.99 m."""
    spec = [  # name, parent, offset (x forward, y left, z up), metres
        ("hips", "", (0.0, 0.0, 0.0)),
        ("spine", "hips", (0.0, 0.0, 0.10)),
        ("chest", "spine", (0.0, 0.0, 0.20)),
        ("neck", "chest", (0.0, 0.0, 0.21)),
        ("head", "neck", (0.01, 0.0, 0.10)),
    ]
    for side, sy in (("l", 1.0), ("r", -1.0)):
        spec += [
            (f"{side}_shoulder", "chest", (0.0, 0.03 * sy, 0.17)),
            (f"{side}_upper_arm", f"{side}_shoulder", (0.0, 0.155 * sy, 0.0)),
            (f"{side}_forearm", f"{side}_upper_arm", (0.0, 0.285 * sy, 0.0)),
            (f"{side}_hand", f"{side}_forearm", (0.0, 0.255 * sy, 0.0)),
        ]
    for side, sy in (("l", 1.0), ("r", -1.0)):
        spec += [
            (f"{side}_thigh", "hips", (0.0, 0.09 * sy, -0.05)),
            (f"{side}_shin", f"{side}_thigh", (0.0, 0.0, -0.44)),
            (f"{side}_foot", f"{side}_shin", (0.0, 0.0, -0.42)),
            (f"{side}_toe", f"{side}_foot", (0.14, 0.0, -0.06)),
        ]
    names = tuple(s[0] for s in spec)
    parents = tuple(-1 if not s[1] else names.index(s[1]) for s in spec)
    ends = (
        (names.index("head"), (0.0, 0.0, 0.12)),
        (names.index("l_hand"), (0.0, 0.09, 0.0)),
        (names.index("r_hand"), (0.0, -0.09, 0.0)),
        (names.index("l_toe"), (0.06, 0.0, 0.0)),
        (names.index("r_toe"), (0.06, 0.0, 0.0)),
    )
    return Skeleton(names, parents, np.array([s[2] for s in spec]), ends)


ROKOKO21: Skeleton = _rokoko21()
"""The project's suit skeleton (21 joints, order fixed: other modules index it)."""

ANKLE_HEIGHT = 0.08
"""Height of ROKOKO21's ankle joint above the floor with the foot flat (toe joint 2 cm up)."""

KEYPOINTS: tuple[str, ...] = (
    "hips", "spine", "head",
    "l_upper_arm", "l_forearm", "l_hand", "r_upper_arm", "r_forearm", "r_hand",
    "l_thigh", "l_shin", "l_foot", "l_toe", "r_thigh", "r_shin", "r_foot", "r_toe",
)
"""The 17 keypoints every mapping provides (pelvis, spine, head, shoulders, elbows, wrists,
hips, knees, ankles, toes), named by their ROKOKO21 joint."""


def rig_keypoints(rig: Rig) -> dict[str, str]:
    """The 17 :data:`KEYPOINTS` of ``rig`` (its root joint as ``hips``), in KEYPOINTS order, so
    every rig gives the same K order."""
    trunk = {"hips": rig.root, "spine": rig.spine, "head": rig.head}
    return {k: trunk[k] if k in trunk else rig.joint(k[0], k[2:]) for k in KEYPOINTS}


_MAPPINGS = tuple((rig.label, rig_keypoints(rig)) for rig in RIGS)
"""Every rig's keypoint mapping (:data:`hrc_sim.human.mocap.rigs.RIGS`), in matching order."""
ROKOKO21_MAPPING, CMU_MAPPING, CMU_MAX_MAPPING, CC_MAPPING = (m for _, m in _MAPPINGS[:4])
"""Keypoints of our own skeleton (the identity), of the cgspeed MotionBuilder- and
3dsMax-friendly CMU rigs, and of the iClone Character Creator rig."""


def mapping_for(skeleton: Skeleton) -> dict[str, str]:
    """The keypoint mapping of the rig (:func:`hrc_sim.human.mocap.rigs.match_rig`) that fits
    ``skeleton``, in the skeleton's own joint names (a ``mixamorig:`` prefix kept).

    Raises:
        MocapError: no known rig matches (names the joints the closest rig could not map).
    """
    try:
        rig, names = match_rig(skeleton.names)
    except RigError as exc:
        raise MocapError(f"skeleton: no known keypoint mapping fits: {exc}") from None
    return {k: names[v] for k, v in rig_keypoints(rig).items()}

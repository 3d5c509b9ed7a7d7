"""Human motion: skeletons, clips, BVH files and synthetic packaging sessions.

Public API (see each module): :class:`Skeleton`, :data:`ROKOKO21`, :class:`Clip`,
:func:`keypoints`, :func:`read_bvh`, :func:`write_bvh`, :class:`MocapError`, the keypoint
mappings, and the generator / data-set entry points.
"""

from hrc_sim.mocap.bvh import read_bvh, write_bvh
from hrc_sim.mocap.clip import Clip, keypoints
from hrc_sim.mocap.skeleton import (
    CC_MAPPING,
    CMU_MAPPING,
    CMU_MAX_MAPPING,
    KEYPOINTS,
    ROKOKO21,
    ROKOKO21_MAPPING,
    MocapError,
    Skeleton,
    mapping_for,
)

__all__ = [
    "CC_MAPPING", "CMU_MAPPING", "CMU_MAX_MAPPING", "KEYPOINTS", "ROKOKO21", "ROKOKO21_MAPPING",
    "Clip", "MocapError", "Skeleton", "keypoints", "mapping_for", "read_bvh", "write_bvh",
]

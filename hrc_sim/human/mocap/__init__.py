"""Human motion: skeletons, clips, BVH files and synthetic packaging sessions.

``skeleton`` (:class:`Skeleton`, ROKOKO21), ``clip`` (forward kinematics), ``bvh``,
``generator`` (sessions and their annotation), ``dataset`` (the default data set, loading),
``partners``, ``styles``, ``metrics`` and ``realism`` (realism figures), ``rigs`` (the rig
table); a lab's recordings: ``suit``, ``stations``, ``annotate``, ``export``. The design:
docs/design.md §7-§9.
"""

from hrc_sim.human.mocap.bvh import read_bvh, write_bvh
from hrc_sim.human.mocap.clip import Clip, keypoints
from hrc_sim.human.mocap.dataset import default_dataset, load_session, session_files
from hrc_sim.human.mocap.generator import (
    GeneratorConfig,
    Session,
    generate_session,
    generate_sessions,
    write_session,
)
from hrc_sim.human.mocap.partners import PARTNERS, PartnerStyle, partners_for_split
from hrc_sim.human.mocap.skeleton import (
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
    "CC_MAPPING", "CMU_MAPPING", "CMU_MAX_MAPPING", "KEYPOINTS", "PARTNERS", "ROKOKO21",
    "ROKOKO21_MAPPING", "Clip", "GeneratorConfig", "MocapError", "PartnerStyle", "Session",
    "Skeleton", "default_dataset", "generate_session", "generate_sessions", "keypoints",
    "load_session", "mapping_for", "partners_for_split", "read_bvh", "session_files",
    "write_bvh", "write_session",
]

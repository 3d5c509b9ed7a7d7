"""Human motion: skeletons, clips, BVH files and synthetic packaging sessions.

- :mod:`~hrc_sim.human.mocap.skeleton`: :class:`Skeleton`, :data:`ROKOKO21`, keypoint mappings,
  :class:`MocapError`;
- :mod:`~hrc_sim.human.mocap.clip`: :class:`Clip` (forward kinematics), :func:`keypoints`;
- :mod:`~hrc_sim.human.mocap.bvh`: :func:`read_bvh`, :func:`write_bvh` (axes and units documented);
- :mod:`~hrc_sim.human.mocap.generator`: :class:`GeneratorConfig`, :func:`generate_session`,
  :func:`generate_sessions` (the annotation schema is documented there);
- :mod:`~hrc_sim.human.mocap.dataset`: :func:`default_dataset`, :func:`load_session`,
  :func:`session_files`;
- :mod:`~hrc_sim.human.mocap.partners`: the eight partner styles and :func:`partners_for_split`;
- :mod:`~hrc_sim.human.mocap.metrics`: realism figures (walking speed, foot skate, joint speeds);
- :mod:`~hrc_sim.human.mocap.rigs`: the one table of the rigs we read (:func:`match_rig`);
- a lab's recordings: :mod:`~hrc_sim.human.mocap.suit` (any rig as the suit's 21 joints, in the
cell,
  at 100 fps), :mod:`~hrc_sim.human.mocap.stations` (where the hands work; the placement estimate),
  :mod:`~hrc_sim.human.mocap.annotate` (``python -m hrc_sim.mocap annotate``),
  :mod:`~hrc_sim.human.mocap.export` (a suit clip re-exported as another rig records it).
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

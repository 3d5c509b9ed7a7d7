"""hrc_sim.human.mocap.rigs: each exporter's joint names find their rig; an unknown
rig is one line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrc_sim.human.mocap import ROKOKO21, Clip, Skeleton, read_bvh, write_bvh
from hrc_sim.human.mocap.rigs import match_rig
from hrc_sim.human.mocap.skeleton import MocapError
from hrc_sim.human.mocap.suit import suit_frames


def _sides(*parts: str, left: str = "Left", right: str = "Right") -> list[str]:
    return [f"{side}{p}" for side in (left, right) for p in parts]


VOCABULARIES = {  # the exporters' joint names, as their BVH files spell them
    "mixamo": ["mixamorig:" + n for n in ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head",
               "HeadTop_End"] + _sides("Shoulder", "Arm", "ForeArm", "Hand", "HandIndex1",
                                       "UpLeg", "Leg", "Foot", "ToeBase", "Toe_End")],
    "rokoko_newton": ["Hips", "Spine1", "Spine2", "Spine3", "Spine4", "Neck", "Head"]
    + _sides("Shoulder", "Arm", "ForeArm", "Hand", "Thigh", "Shin", "Foot", "Toe", "ToeTip"),
    "xsens_mvn": ["Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head"]
    + _sides("Shoulder", "UpperArm", "Forearm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toe"),
    "perception_neuron": ["Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Head"]
    + _sides("UpLeg", "Leg", "Foot", "Shoulder", "Arm", "ForeArm", "Hand", "HandThumb1"),
    "cmu_motionbuilder": ["Hips", "LHipJoint", "Spine", "Spine1", "Neck", "Neck1", "Head"]
    + _sides("UpLeg", "Leg", "Foot", "ToeBase", "Shoulder", "Arm", "ForeArm", "Hand"),
}


@pytest.mark.parametrize("key", sorted(VOCABULARIES))
def test_rig_vocabularies(key: str) -> None:
    """Each exporter's own joint names (Xsens' ``Forearm`` in its case) find their rig."""
    rig, have = match_rig(VOCABULARIES[key])
    assert rig.key == key
    assert set(have.values()) <= set(VOCABULARIES[key])


def test_unknown_rig_is_one_line_naming_the_joints_it_could_not_map(tmp_path: Path) -> None:
    names = list(ROKOKO21.names)
    names[names.index("l_hand")] = "l_wrist_marker"
    sk = Skeleton(tuple(names), ROKOKO21.parents, ROKOKO21.offsets)
    path = tmp_path / "odd.bvh"
    write_bvh(Clip(sk, 100.0, np.full((5, 3), 0.95), np.broadcast_to(np.eye(3), (5, 21, 3, 3))),
              path)
    with pytest.raises(MocapError) as info:
        suit_frames(read_bvh(path))
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    assert "no joint for l_hand" in msg and "closest rig: ROKOKO21" in msg

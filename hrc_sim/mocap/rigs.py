"""The one table of the motion-capture rigs we read: which joint of each rig is which body part.

Each :class:`Rig` names, for one skeleton's joint names, the root joint, the spine, chest, neck
and head joints and both sides' limb joints (shoulder = upper arm, elbow = forearm, wrist = hand,
hip = thigh, knee = shin, ankle = foot, toe). Two mappings are derived from it, each in its own
module: the 17 ST-GCN keypoints of :mod:`hrc_sim.mocap.skeleton` (the root joint as ``hips``)
and the retargeter's keypoints of :mod:`hrc_sim.retarget` (the hip-joint midpoint as
``pelvis``, plus the chest and the base of the neck).
"""

from __future__ import annotations

from dataclasses import dataclass

LIMBS: tuple[str, ...] = ("upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe")
"""Limb joints of a rig, by their ROKOKO21 name without the side prefix."""


@dataclass(frozen=True)
class Rig:
    """One skeleton's joint names for the body parts (see the module docstring).

    Attributes:
        key, label: short id (``cmu_motionbuilder``) and display name (``CMU``).
        root, spine, chest, neck, head: trunk joints; ``neck`` is the base of the neck.
        limb: template per limb of :data:`LIMBS`, ``{S}`` standing for the side's name.
        sides: the names ``{S}`` takes for the left and the right side.
        note: where the rig comes from.
    """

    key: str
    label: str
    root: str
    spine: str
    chest: str
    neck: str
    head: str
    limb: tuple[str, ...]
    sides: tuple[str, str]
    note: str = ""

    def joint(self, side: str, part: str) -> str:
        """The joint of limb ``part`` on side ``l`` or ``r``."""
        return self.limb[LIMBS.index(part)].format(S=self.sides[0 if side == "l" else 1])


RIGS: tuple[Rig, ...] = (
    Rig("rokoko21", "ROKOKO21", "hips", "spine", "chest", "neck", "head",
        tuple(f"{{S}}_{p}" for p in LIMBS), ("l", "r"), "hrc_sim.mocap.ROKOKO21, our suit"),
    Rig("cmu_motionbuilder", "CMU", "Hips", "Spine", "Spine1", "Neck1", "Head",
        ("{S}Arm", "{S}ForeArm", "{S}Hand", "{S}UpLeg", "{S}Leg", "{S}Foot", "{S}ToeBase"),
        ("Left", "Right"),
        "CMU 31-joint skeleton, cgspeed's MotionBuilder-friendly names (02_01.bvh); its "
        "'Neck' sits at Spine1 (zero offset), Neck1 is the base of the neck"),
    Rig("cmu_3dsmax", "CMU 3dsMax", "Hips", "Chest", "Chest2", "Neck", "Head",
        ("{S}Shoulder", "{S}Elbow", "{S}Wrist", "{S}Hip", "{S}Knee", "{S}Ankle", "{S}Toe"),
        ("Left", "Right"),
        "the same CMU skeleton with cgspeed's 3dsMax-friendly names (131_01.bvh); "
        "'lowerneck' sits at Chest2"),
    Rig("character_creator", "Character Creator", "CC_Base_Hip", "CC_Base_Spine01",
        "CC_Base_Spine02", "CC_Base_NeckTwist01", "CC_Base_Head",
        ("CC_Base_{S}_Upperarm", "CC_Base_{S}_Forearm", "CC_Base_{S}_Hand", "CC_Base_{S}_Thigh",
         "CC_Base_{S}_Calf", "CC_Base_{S}_Foot", "CC_Base_{S}_ToeBase"), ("L", "R"),
        "iClone Character Creator rig (CC_Base_*, the 006/007 CMU re-exports)"),
)
"""Every rig we read, in the order a clip's skeleton is matched against them."""

_LIMB_KEYPOINTS = (("shoulder", "upper_arm"), ("elbow", "forearm"), ("wrist", "hand"))
_LEG_KEYPOINTS = (("hip", "thigh"), ("knee", "shin"), ("ankle", "foot"), ("toe", "toe"))


def retarget_keypoints(rig: Rig) -> dict[str, str | tuple[str, ...]]:
    """The keypoints :mod:`hrc_sim.retarget` tracks on ``rig``: the hip-joint
    midpoint as ``pelvis``, the trunk joints, then the arms and the legs, left before right."""
    out: dict[str, str | tuple[str, ...]] = {
        "pelvis": (rig.joint("l", "thigh"), rig.joint("r", "thigh")),
        "spine": rig.spine, "chest": rig.chest, "neck": rig.neck, "head": rig.head}
    for parts in (_LIMB_KEYPOINTS, _LEG_KEYPOINTS):
        for side in ("l", "r"):
            out.update({f"{side}_{ours}": rig.joint(side, theirs) for ours, theirs in parts})
    return out

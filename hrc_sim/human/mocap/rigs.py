"""The one table of the motion-capture rigs we read: which joint of each rig is which body part.

Each :class:`Rig` names the root, spine, chest, neck and head joints and both sides' limb joints.
The ST-GCN's 17 keypoints (:mod:`hrc_sim.human.mocap.skeleton`) and the retargeter's keypoints
(:mod:`hrc_sim.human.retarget`) both derive from it.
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
        clavicle: template of the clavicle joint (the suit's ``l_shoulder``/``r_shoulder``);
            empty: the rig has none with an offset, and the base of the neck stands in.

    A rig's joint names match a skeleton's after any namespace prefix (``mixamorig:``,
    ``mixamorig1:``, ``Armature|``) is dropped from the skeleton's names; an empty toe template
    means the rig has no toe joint and the foot's End Site stands in (Axis Neuron).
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
    clavicle: str = ""

    def joint(self, side: str, part: str) -> str:
        """The joint of limb ``part`` on side ``l`` or ``r`` (a rig without toe joints gives
        its foot joint for ``toe``: see :attr:`has_toes`)."""
        template = self.limb[LIMBS.index(part)] or self.limb[LIMBS.index("foot")]
        return template.format(S=self.sides[0 if side == "l" else 1])

    @property
    def has_toes(self) -> bool:
        """False for a rig without toe joints (the suit frames take the foot's End Site)."""
        return bool(self.limb[LIMBS.index("toe")])

    def clavicle_joint(self, side: str) -> str:
        """The clavicle joint on side ``l`` or ``r`` (the base of the neck when it has none)."""
        if not self.clavicle:
            return self.neck
        return self.clavicle.format(S=self.sides[0 if side == "l" else 1])


RIGS: tuple[Rig, ...] = (
    Rig("rokoko21", "ROKOKO21", "hips", "spine", "chest", "neck", "head",
        tuple(f"{{S}}_{p}" for p in LIMBS), ("l", "r"), "hrc_sim.human.mocap.ROKOKO21, our suit",
        clavicle="{S}_shoulder"),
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
    Rig("mixamo", "Mixamo", "Hips", "Spine", "Spine2", "Neck", "Head",
        ("{S}Arm", "{S}ForeArm", "{S}Hand", "{S}UpLeg", "{S}Leg", "{S}Foot", "{S}ToeBase"),
        ("Left", "Right"),
        "Adobe Mixamo (mixamorig:Hips, mixamorig:Spine..Spine2, mixamorig:LeftUpLeg, ...); "
        "Spine2 carries the neck and the clavicles", clavicle="{S}Shoulder"),
    Rig("rokoko_newton", "Rokoko", "Hips", "Spine1", "Spine4", "Neck", "Head",
        ("{S}Arm", "{S}ForeArm", "{S}Hand", "{S}Thigh", "{S}Shin", "{S}Foot", "{S}Toe"),
        ("Left", "Right"),
        "Rokoko Studio's Newton skeleton (Hips, Spine1..Spine4, LeftThigh, LeftShin, LeftToe)",
        clavicle="{S}Shoulder"),
    Rig("xsens_mvn", "Xsens MVN", "Pelvis", "L3", "T8", "Neck", "Head",
        ("{S}UpperArm", "{S}ForeArm", "{S}Hand", "{S}UpperLeg", "{S}LowerLeg", "{S}Foot",
         "{S}Toe"), ("Left", "Right"),
        "Xsens MVN's 23 segments (Pelvis, L5, L3, T12, T8, Neck, Head, RightUpperLeg, ...)",
        clavicle="{S}Shoulder"),
    Rig("perception_neuron", "Perception Neuron", "Hips", "Spine", "Spine3", "Neck", "Head",
        ("{S}Arm", "{S}ForeArm", "{S}Hand", "{S}UpLeg", "{S}Leg", "{S}Foot", ""),
        ("Left", "Right"),
        "Noitom Axis Neuron (Hips, RightUpLeg, RightLeg, RightFoot, Spine..Spine3, Neck, Head); "
        "no toe joint: the foot's End Site", clavicle="{S}Shoulder"),
)
"""Every rig we read, in the order a clip's skeleton is matched against them."""

_LIMB_KEYPOINTS = (("shoulder", "upper_arm"), ("elbow", "forearm"), ("wrist", "hand"))
_LEG_KEYPOINTS = (("hip", "thigh"), ("knee", "shin"), ("ankle", "foot"), ("toe", "toe"))


def retarget_keypoints(rig: Rig) -> dict[str, str | tuple[str, ...]]:
    """The keypoints :mod:`hrc_sim.human.retarget` tracks on ``rig``: the hip-joint
    midpoint as ``pelvis``, the trunk joints, then the arms and the legs, left before right."""
    out: dict[str, str | tuple[str, ...]] = {
        "pelvis": (rig.joint("l", "thigh"), rig.joint("r", "thigh")),
        "spine": rig.spine, "chest": rig.chest, "neck": rig.neck, "head": rig.head}
    for parts in (_LIMB_KEYPOINTS, _LEG_KEYPOINTS):
        for side in ("l", "r"):
            out.update({f"{side}_{ours}": rig.joint(side, theirs) for ours, theirs in parts})
    return out


def bare_name(name: str) -> str:
    """A joint name without its namespace prefix, lower case: ``mixamorig:LeftArm`` ->
    ``leftarm`` (rigs are matched on these, so ``RightForearm`` and ``RightForeArm`` agree)."""
    for sep in (":", "|"):
        name = name.rsplit(sep, 1)[-1]
    return name.lower()


def rig_joints(rig: Rig) -> list[str]:
    """Every joint name of ``rig`` that a mapping may need (trunk, clavicles, limbs)."""
    names = [rig.root, rig.spine, rig.chest, rig.neck, rig.head]
    for side in ("l", "r"):
        names.append(rig.clavicle_joint(side))
        names += [rig.joint(side, part) for part in LIMBS]
    return list(dict.fromkeys(names))


class RigError(ValueError):
    """No rig of :data:`RIGS` fits a skeleton; the message names the joints it could not map."""


def match_rig(names: tuple[str, ...] | list[str], source: str = "skeleton"
              ) -> tuple[Rig, dict[str, str]]:
    """The first rig of :data:`RIGS` all of whose joints a skeleton has, and the skeleton's
    name for each of them (``{rig joint name: skeleton joint name}``).

    Raises:
        RigError: one line naming ``source``, the closest rig and the joints it could not map.
    """
    bare = {}
    for n in names:
        bare.setdefault(bare_name(n), n)
    best: tuple[int, Rig, list[str]] | None = None
    for rig in RIGS:
        wanted = rig_joints(rig)
        missing = [w for w in wanted if bare_name(w) not in bare]
        if not missing:
            return rig, {w: bare[bare_name(w)] for w in wanted}
        if best is None or len(missing) < len(best[2]):
            best = (len(missing), rig, missing)
    assert best is not None
    _, rig, missing = best
    raise RigError(
        f"{source}: unknown rig: no joint for {', '.join(missing)} (closest rig: {rig.label}; "
        f"known: {', '.join(r.label for r in RIGS)}); joints here: "
        f"{', '.join(list(names)[:8])}{'...' if len(names) > 8 else ''}")

"""The CMU humanoid (dm_control's ``humanoid_CMU_V2020``) as a kinematic body with keypoint sites.

Builds the model (an ``MjSpec``) that the retargeter solves on and the scene plays back,
optionally reshaped so its segment lengths match a source skeleton: :func:`humanoid_spec`,
:func:`humanoid_model`, :func:`attach_humanoid`, :func:`keypoint_sites`, :class:`BodyShape`,
:data:`KEYPOINTS`. What is changed from dm_control's XML, and why: docs/design.md §10.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np


def _dm_control_dir() -> Path:
    spec = importlib.util.find_spec("dm_control")  # located, not imported (no renderer start-up)
    if spec is None or spec.origin is None:  # pragma: no cover - dependency missing
        raise ImportError("dm_control is not installed; it provides the CMU humanoid XML")
    return Path(spec.origin).parent


XML: Path = _dm_control_dir() / "locomotion" / "walkers" / "assets" / "humanoid_CMU_V2020.xml"
"""dm_control's CMU humanoid, version 2020 (the one with hands)."""
if not XML.is_file():  # pragma: no cover - a broken dm_control install
    raise FileNotFoundError(f"{XML}: dm_control's humanoid_CMU_V2020.xml is missing")

UPRIGHT_POS: tuple[float, float, float] = (0.0, 0.0, 1.143)
"""Root position of dm_control's upright V2020 pose (``cmu_humanoid._UPRIGHT_POS_V2020``)."""
UPRIGHT_QUAT: tuple[float, float, float, float] = (0.859, 1.0, 1.0, 0.859)
"""Root orientation (w, x, y, z, unnormalised) of dm_control's upright pose: y-up body to z-up."""

RANGE_FIXES: dict[str, tuple[float, float]] = {"rhumerusrz": (-1.5708, 1.1)}
"""Joint ranges changed from the XML (radians); why: docs/design.md §10."""

KEYPOINT_BODIES: dict[str, str] = {
    "pelvis": "root",  # site at the midpoint of lfemur and rfemur, docs/design.md §10
    "spine": "upperback",
    "chest": "thorax",
    "neck": "lowerneck",
    "head": "head",
    "l_shoulder": "lhumerus",
    "l_elbow": "lradius",
    "l_wrist": "lwrist",
    "r_shoulder": "rhumerus",
    "r_elbow": "rradius",
    "r_wrist": "rwrist",
    "l_hip": "lfemur",
    "l_knee": "ltibia",
    "l_ankle": "lfoot",
    "l_toe": "ltoes",
    "r_hip": "rfemur",
    "r_knee": "rtibia",
    "r_ankle": "rfoot",
    "r_toe": "rtoes",
}
"""Canonical keypoint -> humanoid body whose origin (joint centre) carries the keypoint site."""

KEYPOINTS: tuple[str, ...] = tuple(KEYPOINT_BODIES)
"""Canonical keypoint names, in a fixed order."""

SITE_PREFIX = "kp_"


Point = str | tuple[str, ...]
"""A keypoint name, or a tuple of names meaning their midpoint."""


@dataclasses.dataclass(frozen=True)
class Segment:
    """A body dimension fitted to the source: the distance between two (mid)points.

    Attributes:
        a, b: the points whose distance defines the segment (:data:`Point`).
        moves: ``(body, axes)`` pairs: scaling those components (body-local, the XML's frame) of
            each body's ``pos`` by a factor f scales the humanoid's ``|a - b|`` by exactly f
            (in the rest pose).
        bones: bodies whose geoms and sites lie along this segment (their lengths scale by f).
        flexible: the distance spans joints that shorten it when they bend (a spine piece, the
            neck, the clavicles), so the fit takes a high percentile instead of the median.
    """

    a: Point
    b: Point
    moves: tuple[tuple[str, tuple[int, ...]], ...]
    bones: tuple[str, ...] = ()
    flexible: bool = False


_XYZ = (0, 1, 2)
_SHOULDERS = ("l_shoulder", "r_shoulder")
SEGMENTS: dict[str, Segment] = {
    "hip_width": Segment("l_hip", "r_hip", (("lfemur", (0,)), ("rfemur", (0,)))),
    "pelvis_spine": Segment(
        "pelvis", "spine",
        (("lfemur", (1, 2)), ("rfemur", (1, 2)), ("upperback", _XYZ)), ("lowerback",),
        flexible=True),
    "spine_chest": Segment("spine", "chest", (("thorax", _XYZ),), ("upperback",), flexible=True),
    "chest_neck": Segment("chest", "neck", (("lowerneck", _XYZ),), ("thorax",), flexible=True),
    "chest_shoulders": Segment(
        "chest", _SHOULDERS,
        (("lclavicle", _XYZ), ("rclavicle", _XYZ), ("lhumerus", (1, 2)), ("rhumerus", (1, 2))),
        flexible=True),
    "neck_head": Segment(
        "neck", "head", (("upperneck", _XYZ), ("head", _XYZ)), ("lowerneck", "upperneck"),
        flexible=True),
    "shoulder_width": Segment(
        "l_shoulder", "r_shoulder", (("lhumerus", (0,)), ("rhumerus", (0,))),
        ("lclavicle", "rclavicle"), flexible=True),
    "upper_arm": Segment(
        "l_shoulder", "l_elbow", (("lradius", _XYZ), ("rradius", _XYZ)), ("lhumerus", "rhumerus")),
    "forearm": Segment(
        "l_elbow", "l_wrist", (("lwrist", _XYZ), ("rwrist", _XYZ)), ("lradius", "rradius")),
    "thigh": Segment("l_hip", "l_knee", (("ltibia", _XYZ), ("rtibia", _XYZ)), ("lfemur", "rfemur")),
    "shin": Segment("l_knee", "l_ankle", (("lfoot", _XYZ), ("rfoot", _XYZ)), ("ltibia", "rtibia")),
    "foot": Segment("l_ankle", "l_toe", (("ltoes", _XYZ), ("rtoes", _XYZ)), ("lfoot", "rfoot")),
}
"""The fitted dimensions. Left/right pairs share one factor (measured on both sides)."""

FLEXIBLE_PERCENTILE = 90.0
"""Percentile of a flexible segment's source length taken as its rest length."""

MIRROR = {"l_": "r_", "r_": "l_"}


def mirror(point: Point) -> Point:
    """The other side's keypoint (``l_knee`` <-> ``r_knee``); central names are unchanged."""
    if not isinstance(point, str):
        return tuple(sorted(mirror(p) for p in point))
    return MIRROR[point[:2]] + point[2:] if point[:2] in MIRROR else point


def _names(point: Point) -> tuple[str, ...]:
    return (point,) if isinstance(point, str) else tuple(point)


@dataclasses.dataclass(frozen=True)
class BodyShape:
    """Scale factors of the humanoid relative to dm_control's model (1.0 everywhere = unchanged).

    Attributes:
        scale: overall factor (capsule radii, hands, head, unfitted parts).
        segments: factor per :data:`SEGMENTS` name; missing names use ``scale``.
    """

    scale: float = 1.0
    segments: tuple[tuple[str, float], ...] = ()

    def factor(self, segment: str) -> float:
        """The factor of one segment (``scale`` when it was not fitted)."""
        return dict(self.segments).get(segment, self.scale)

    @classmethod
    def uniform(cls, scale: float) -> BodyShape:
        """Every dimension scaled by the same factor."""
        return cls(scale=float(scale))

    @classmethod
    def fit(cls, keypoints: np.ndarray, names: Sequence[str]) -> BodyShape:
        """Fit the humanoid's dimensions to a source's keypoints.

        Each segment's source length is the median over frames (and over both sides for
        left/right pairs) of the keypoint distance; its factor is that over the standard
        humanoid's length. The overall ``scale`` is the leg-length ratio (hip-knee-ankle), or the
        median segment factor when the legs are not all given.

        Args:
            keypoints: (T, K, 3) source keypoint positions in metres.
            names: the K canonical keypoint names of ``keypoints``.
        """
        index = {n: i for i, n in enumerate(names)}
        ref = rest_keypoints()

        def at(point: Point, source: bool) -> np.ndarray:
            ids = _names(point)
            if source:
                return keypoints[:, [index[n] for n in ids]].mean(axis=1)
            return np.mean([ref[n] for n in ids], axis=0)

        factors: dict[str, float] = {}
        for seg_name, seg in SEGMENTS.items():
            pairs = {(seg.a, seg.b), (mirror(seg.a), mirror(seg.b))}
            lengths = [
                np.linalg.norm(at(a, True) - at(b, True), axis=-1)
                for a, b in pairs
                if all(n in index for n in _names(a) + _names(b))
            ]
            if not lengths:
                continue
            stat = np.concatenate(lengths)
            src_len = np.percentile(stat, FLEXIBLE_PERCENTILE) if seg.flexible else np.median(stat)
            ref_len = float(np.linalg.norm(at(seg.a, False) - at(seg.b, False)))
            factors[seg_name] = max(float(src_len) / ref_len, 0.05)
        if {"thigh", "shin"} <= factors.keys():
            ref_leg = sum(np.linalg.norm(ref[SEGMENTS[s].a] - ref[SEGMENTS[s].b])
                          for s in ("thigh", "shin"))
            src_leg = sum(factors[s] * np.linalg.norm(ref[SEGMENTS[s].a] - ref[SEGMENTS[s].b])
                          for s in ("thigh", "shin"))
            scale = float(src_leg / ref_leg)
        elif factors:
            scale = float(np.median(list(factors.values())))
        else:
            scale = 1.0
        return cls(scale=scale, segments=tuple(sorted(factors.items())))


def keypoint_sites() -> dict[str, str]:
    """Canonical keypoint name -> site name in the humanoid model (e.g. ``kp_l_wrist``)."""
    return {k: SITE_PREFIX + k for k in KEYPOINTS}


_LENGTHWISE = (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER)


def _scale_body_contents(
    body: mujoco.MjsBody, along: float, radial: float, bone: np.ndarray | None
) -> None:
    """Scale a body's geoms and sites: by ``along`` in the bone's direction, ``radial`` across.

    Positions split into the part along ``bone`` (a unit vector in the body frame) and the part
    across it. A capsule or cylinder whose axis lies along the bone (within 45 degrees) gets its
    half-length scaled by ``along``, its radius by ``radial``; every other size by ``radial``.
    With no bone direction, everything scales by ``along``.
    """
    for el in list(body.geoms) + list(body.sites):
        pos = np.asarray(el.pos, dtype=float)
        size = np.array(el.size, dtype=float)
        if bone is None:
            el.pos = pos * along
            lengthwise = True
        else:
            axial = (pos @ bone) * bone
            el.pos = axial * along + (pos - axial) * radial
            quat = np.asarray(el.quat, dtype=float)
            axis = np.empty(3)
            mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, 1.0]), quat / np.linalg.norm(quat))
            lengthwise = abs(axis @ bone) > np.cos(np.pi / 4)
        if el.type in _LENGTHWISE:
            size[0] *= radial
            size[1] *= along if lengthwise else radial
        else:
            size *= radial
        el.size = size


def humanoid_spec(shape: BodyShape | None = None) -> mujoco.MjSpec:
    """The humanoid as an ``MjSpec``, ready to compile or to attach into a scene.

    Attach it with e.g. ``scene_spec.worldbody.add_frame().attach_body(h.body("root"), "human/",
    "")``; site names then carry the prefix (``human/kp_l_wrist``). A dm_control ``mjcf`` element
    is ``mjcf.from_xml_string(humanoid_spec().to_xml())``.

    Args:
        shape: segment scale factors (default: dm_control's proportions).

    Returns:
        A spec with a ``root`` freejoint, no actuators, and one ``kp_*`` site per keypoint (see
        :func:`keypoint_sites`).
    """
    shape = shape or BodyShape()
    spec = mujoco.MjSpec.from_file(str(XML))
    spec.modelname = "humanoid"
    spec.njmax = spec.nconmax = -1  # the XML's <size> would clash with a scene's when attached
    for act in list(spec.actuators):
        spec.delete(act)
    for joint, new_range in RANGE_FIXES.items():
        spec.joint(joint).range = new_range

    bodies = {b.name: b for b in spec.bodies if b.name != "world"}
    s = shape.scale
    # Per body: a factor per pos component and one for its geoms/sites along the bone; what no
    # segment claims scales with the overall factor.
    pos_factor = {name: np.full(3, s) for name in bodies}
    bone_factor = dict.fromkeys(bodies, s)
    bone_dir: dict[str, np.ndarray | None] = dict.fromkeys(bodies)
    for seg_name, seg in SEGMENTS.items():
        f = shape.factor(seg_name)
        for body_name, axes in seg.moves:
            pos_factor[body_name][list(axes)] = f
        for body_name in seg.bones:
            bone_factor[body_name] = f
            # the bone runs towards the child body this segment moves (its rest offset)
            child = next(bodies[c].pos for c, _ in seg.moves if bodies[c].parent.name == body_name)
            bone_dir[body_name] = np.asarray(child) / np.linalg.norm(child)
    for body_name, body in bodies.items():
        body.pos = np.asarray(body.pos, dtype=float) * pos_factor[body_name]
        _scale_body_contents(body, bone_factor[body_name], s, bone_dir[body_name])
    for cam in spec.cameras:
        cam.pos = np.asarray(cam.pos) * s

    root = bodies["root"]
    root.add_freejoint(name="root")
    root.pos = [UPRIGHT_POS[0], UPRIGHT_POS[1], UPRIGHT_POS[2] * s]
    root.quat = np.array(UPRIGHT_QUAT) / np.linalg.norm(UPRIGHT_QUAT)
    site_style = dict(size=[0.02 * s, 0, 0], rgba=[0, 0.6, 1, 0.5], group=4)
    for kp, body_name in KEYPOINT_BODIES.items():
        pos = [0.0, 0.0, 0.0]
        if kp == "pelvis":
            pos = 0.5 * (np.asarray(bodies["lfemur"].pos) + np.asarray(bodies["rfemur"].pos))
        bodies[body_name].add_site(name=SITE_PREFIX + kp, pos=pos, **site_style)
    return spec


def attach_humanoid(
    spec: mujoco.MjSpec,
    frame: mujoco.MjsFrame,
    shape: BodyShape | None = None,
    prefix: str = "human/",
) -> None:
    """Attach the humanoid under ``frame`` of ``spec`` (the scene's ``human_attach`` frame).

    Every name gets ``prefix`` (``human/root`` is the free joint, ``human/kp_l_wrist`` a site).
    The free joint's ``qpos`` is a world pose: once playback writes retargeted ``qpos``, the
    frame's offset only decides where the humanoid stands at ``qpos0``. Use
    ``functools.partial(attach_humanoid, shape=result.shape)`` as the scene's attach callback.
    """
    frame.attach_body(humanoid_spec(shape).body("root"), prefix, "")


@functools.lru_cache(maxsize=16)
def humanoid_model(shape: BodyShape | None = None) -> mujoco.MjModel:
    """The compiled humanoid on its own (no floor). Cached per shape; do not modify it."""
    return humanoid_spec(shape).compile()


@functools.lru_cache(maxsize=1)
def _rest_keypoints_array() -> np.ndarray:
    model = humanoid_model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return np.array([data.site(SITE_PREFIX + k).xpos for k in KEYPOINTS])


def rest_keypoints() -> Mapping[str, np.ndarray]:
    """World keypoint positions of the standard humanoid at ``qpos0`` (T-pose), in metres."""
    arr = _rest_keypoints_array()
    return {k: arr[i].copy() for i, k in enumerate(KEYPOINTS)}

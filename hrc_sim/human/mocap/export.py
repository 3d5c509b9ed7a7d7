"""A suit clip re-exported as another rig would record it: that rig's joint names and extra
joints, another rest pose, another frame rate, another room frame.

It tests the recording tools where the truth is known: a re-exported session must come back
through :mod:`hrc_sim.human.mocap.suit` and ``annotate`` as the session it was. Every step keeps
the suit joints' world positions (docs/design.md §8, "Re-export").
"""

from __future__ import annotations

import numpy as np

from hrc_sim.human.mocap.clip import Clip
from hrc_sim.human.mocap.rigs import Rig
from hrc_sim.human.mocap.skeleton import ROKOKO21, MocapError, Skeleton
from hrc_sim.human.mocap.suit import Placement, place_clip, resample

EXTRA_SPINE: dict[str, tuple[str, ...]] = {
    "mixamo": ("Spine1",), "rokoko_newton": ("Spine2", "Spine3"), "xsens_mvn": ("T12",),
    "perception_neuron": ("Spine1", "Spine2")}
"""Trunk joints a rig has between its spine and chest joints (no rotation of their own)."""

EXTRA_ROOT: dict[str, str] = {"xsens_mvn": "L5"}
"""A joint between the root and the spine (Xsens' L5)."""


def _renamed(sk: Skeleton, rig: Rig, prefix: str) -> tuple[Skeleton, list[int]]:
    """A ROKOKO21 skeleton under ``rig``'s names with its extra joints; the new index of every
    suit joint."""
    trunk = {"hips": rig.root, "spine": rig.spine, "chest": rig.chest, "neck": rig.neck,
             "head": rig.head}
    names: list[str] = []
    parents: list[int] = []
    offsets: list[np.ndarray] = []
    where: list[int] = []
    ends: list[tuple[int, tuple[float, float, float]]] = []
    old_ends = dict(sk.end_sites)

    def add(name: str, parent: int, offset: np.ndarray) -> int:
        names.append(prefix + name)
        parents.append(parent)
        offsets.append(np.asarray(offset, dtype=np.float64))
        return len(names) - 1

    for j, ours in enumerate(sk.names):
        p = -1 if sk.parents[j] < 0 else where[sk.parents[j]]
        off = sk.offsets[j]
        if ours == "spine" and rig.key in EXTRA_ROOT:
            p = add(EXTRA_ROOT[rig.key], p, 0.5 * off)
            off = 0.5 * off
        if ours == "chest" and rig.key in EXTRA_SPINE:
            n = len(EXTRA_SPINE[rig.key]) + 1
            for extra in EXTRA_SPINE[rig.key]:
                p = add(extra, p, off / n)
            off = off / n
        if ours.endswith("_toe") and not rig.has_toes:
            ends.append((where[sk.parents[j]], tuple(float(v) for v in off)))
            where.append(-1)
            continue
        side, part = ours[0], ours[2:]
        if ours in trunk:
            name = trunk[ours]
        elif part == "shoulder":
            name = rig.clavicle_joint(side)
        else:
            name = rig.joint(side, part)
        k = add(name, p, off)
        where.append(k)
        if j in old_ends:
            ends.append((k, old_ends[j]))
    head, hand = where[sk.index("head")], where[sk.index("l_hand")]
    add("HeadTop_End", head, np.array([0.0, 0.0, 0.12]))
    add(f"{rig.sides[0]}HandIndex1", hand, np.array([0.0, 0.09, 0.0]))
    return Skeleton(tuple(names), tuple(parents), np.array(offsets), tuple(ends)), where


def _blend_rotations(rot: np.ndarray, fps: float, to_fps: float) -> np.ndarray:
    """Rotations (T, J, 3, 3) at ``to_fps``: linear blend of neighbours, re-orthonormalised."""
    mixed = resample(rot, fps, to_fps)
    u, _, vt = np.linalg.svd(mixed)
    out = u @ vt
    flip = np.linalg.det(out) < 0
    if flip.any():
        u[flip, :, -1] *= -1.0
        out = u @ vt
    return out


def reexport(clip: Clip, rig: Rig, fps: float, placement: Placement, seed: int = 0,
             rest_turn_deg: float = 25.0, prefix: str = "") -> Clip:
    """``clip`` (ROKOKO21, in the cell) as ``rig`` would record it at ``fps`` in a room frame
    that ``placement`` takes to the cell.

    Args:
        rest_turn_deg: size of each joint's random rest-frame turn (0: ROKOKO21's T-pose).
        prefix: a namespace before every joint name (``"mixamorig:"``).

    Raises:
        MocapError: the clip is not in ROKOKO21, or the rig lacks a clavicle joint.
    """
    if clip.skeleton.names != ROKOKO21.names:
        raise MocapError(f"{clip.source}: only ROKOKO21 clips can be re-exported")
    if not rig.clavicle:
        raise MocapError(f"{rig.label}: a rig without clavicle joints cannot be exported to")
    sk, where = _renamed(clip.skeleton, rig, prefix)
    t = clip.n_frames
    glob = clip.global_rotations()
    rng = np.random.default_rng(seed)
    q = np.empty((sk.n_joints, 3, 3))
    for k in range(sk.n_joints):
        axis = rng.normal(size=3)
        q[k] = _axis_angle(axis / np.linalg.norm(axis), np.radians(rest_turn_deg))
    g_new = np.broadcast_to(np.eye(3), (t, sk.n_joints, 3, 3)).copy()
    for j, k in enumerate(where):
        if k >= 0:
            g_new[:, k] = glob[:, j]
    for k in range(sk.n_joints):  # extra joints take their parent's frame
        if k not in where:
            g_new[:, k] = g_new[:, sk.parents[k]]
    g_new = g_new @ np.swapaxes(q, -1, -2)[None]  # the new rest frames: G' = G @ Q.T
    local = np.empty_like(g_new)
    local[:, 0] = g_new[:, 0]
    par = np.array(sk.parents[1:])
    local[:, 1:] = np.swapaxes(g_new[:, par], -1, -2) @ g_new[:, 1:]
    offsets = np.einsum("kab,kb->ka", q[np.maximum(np.array(sk.parents), 0)], sk.offsets)
    offsets[0] = 0.0
    ends = tuple((k, tuple(float(v) for v in q[k] @ np.asarray(off))) for k, off in sk.end_sites)
    new_sk = Skeleton(sk.names, sk.parents, offsets, ends)
    out = Clip(new_sk, clip.fps, clip.root_pos.copy(), local, clip.source, 0, dict(clip.meta))
    out = place_clip(out, placement.inverse())
    if abs(fps - clip.fps) > 1e-9:
        out = Clip(new_sk, fps, resample(out.root_pos, clip.fps, fps),
                   _blend_rotations(out.rotations, clip.fps, fps), clip.source, 0, dict(clip.meta))
    return out


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` radians about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


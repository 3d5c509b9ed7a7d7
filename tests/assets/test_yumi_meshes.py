"""Tests of YuMi's visual meshes: they load, sit on their links, and change no physics.

The visual geometry is the Orebro description's coarse STL meshes (``assets/yumi/assets/``,
links 1-6 decimated to 20 %, the gripper's to 40 %), placed like the URDF's ``<visual>``
(origin identity, scale 1, in the link frame). The collision geometry stays the primitives.
These tests check that the meshes are the shipped files, that each one sits in its URDF link
frame and on its link's collision primitives, that no visual geom ever takes part in a contact,
and that a model with the meshes removed moves exactly like the full one.
"""

from __future__ import annotations

import struct
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hrc_sim.assets.yumi import HOME_KEYFRAME, MESH_DIR, SCENE_XML, YUMI_XML

# Mesh asset -> (file, bounding box of the source STL in its URDF link frame, as FACTS §10 lists
# it: min x y z, max x y z in m). The shipped files are the description's, links 1-6 decimated
# (assets/yumi/tools/decimate_meshes.py); their boxes stay within BBOX_OF_SOURCE_M of these.
MESHES = {
    "yumi_mesh_body": ("body.stl", (-0.3607, -0.1997, -0.1000), (0.1349, 0.1997, 0.4709)),
    "yumi_mesh_link_1": ("link_1.stl", (-0.0614, -0.0780, 0.0), (0.0787, 0.0624, 0.1489)),
    "yumi_mesh_link_2": ("link_2.stl", (-0.0849, -0.0483, -0.0780), (0.0483, 0.1728, 0.0536)),
    "yumi_mesh_link_3": ("link_3.stl", (-0.0901, -0.0791, 0.0), (0.0474, 0.0475, 0.1269)),
    "yumi_mesh_link_4": ("link_4.stl", (-0.0482, -0.0482, -0.0782), (0.0852, 0.1646, 0.0476)),
    "yumi_mesh_link_5": ("link_5.stl", (-0.0590, -0.0704, 0.0), (0.0415, 0.0415, 0.1323)),
    "yumi_mesh_link_6": ("link_6.stl", (-0.0335, -0.0663, -0.0667), (0.0679, 0.0328, 0.0270)),
    "yumi_mesh_link_7": ("link_7.stl", (-0.0315, -0.0315, -0.0110), (0.0315, 0.0315, 0.0125)),
    "yumi_mesh_gripper_base": ("gripper_base.stl", (-0.0416, -0.0345, 0.0),
                               (0.0416, 0.0345, 0.0931)),
    "yumi_mesh_gripper_finger": ("gripper_finger.stl", (-0.0109, -0.0045, 0.0),
                                 (0.0, 0.0167, 0.0522)),
}

# Body -> the mesh it wears (the URDF gives both arms the same link meshes).
BODY_MESH = {"yumi_body": "yumi_mesh_body"}
for _s in "rl":
    BODY_MESH.update({f"yumi_link_{k}_{_s}": f"yumi_mesh_link_{k}" for k in range(1, 8)})
    BODY_MESH[f"gripper_{_s}_base"] = "yumi_mesh_gripper_base"
    BODY_MESH.update({f"gripper_{_s}_finger_{f}": "yumi_mesh_gripper_finger" for f in "rl"})

# How far (m) a visual mesh's world bounding box may reach beyond the union of its body's
# collision-geom bounding boxes. The primitives were fitted by eye to these meshes, so 15 mm
# covers every link but two whose primitives leave part of the shell out: link 2's shoulder
# housing corner (up to 21 mm at some poses) and link 6's wrist knuckle, which runs along the
# axis-6 direction 54 mm behind the primitive that stands for it (up to 38 mm in world axes).
BBOX_TOL_M = 0.015
BBOX_TOL_BY_MESH_M = {"yumi_mesh_link_2": 0.025, "yumi_mesh_link_6": 0.045}

# gripper_r_base at `home` in yumi_body's frame, as README.md states it from the primitive-only
# model (and within 1.1 mm of Berkeley yumipy's R_HOME_POSE): the meshes must not move it.
HOME_GRIPPER_R_BASE = (-0.0098, -0.1824, 0.1970)

BBOX_OF_SOURCE_M = 0.001  # decimation moves a mesh's extremes by at most 0.37 mm (finger)


def read_binary_stl(path: Path) -> np.ndarray:
    """Triangle corners (n, 3, 3) of a binary STL file, in the file's units."""
    raw = path.read_bytes()
    (count,) = struct.unpack_from("<I", raw, 80)
    assert len(raw) == 84 + 50 * count, f"{path}: not a binary STL of {count} triangles"
    tri = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    return np.frombuffer(raw, dtype=tri, count=count, offset=84)["v"].astype(float)


def visual_geoms(m: mujoco.MjModel) -> list[int]:
    return [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]


def mesh_vertices_local(m: mujoco.MjModel, g: int) -> np.ndarray:
    """The compiled mesh's vertices in the geom's own frame (MuJoCo re-centres meshes)."""
    k = m.geom_dataid[g]
    return m.mesh_vert[m.mesh_vertadr[k]:m.mesh_vertadr[k] + m.mesh_vertnum[k]].astype(float)


def mesh_vertices_in_body(m: mujoco.MjModel, g: int) -> np.ndarray:
    """The mesh's vertices in its body's frame."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.geom_quat[g])
    return m.geom_pos[g] + mesh_vertices_local(m, g) @ rot.reshape(3, 3).T


def collision_aabb(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> tuple[np.ndarray, np.ndarray]:
    """Exact world bounding box of a box, cylinder or capsule geom."""
    rot = d.geom_xmat[g].reshape(3, 3)
    size, kind = m.geom_size[g], m.geom_type[g]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        half = np.abs(rot) @ size
    else:
        axis, radius, half_len = rot[:, 2], size[0], size[1]
        if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            half = half_len * np.abs(axis) + radius * np.sqrt(np.clip(1 - axis**2, 0, 1))
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            half = half_len * np.abs(axis) + radius
        else:
            raise AssertionError(f"unexpected collision geom type {kind}")
    return d.geom_xpos[g] - half, d.geom_xpos[g] + half


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(YUMI_XML))


def test_meshes_load_from_the_package_with_their_licence(model: mujoco.MjModel) -> None:
    assert (MESH_DIR / "LICENSE").read_text().startswith("Copyright (c) 2016, Robert Krug")
    assert model.nmesh == len(MESHES)
    for name, (file, _, _) in MESHES.items():
        k = model.mesh(name).id
        triangles = read_binary_stl(MESH_DIR / file)
        assert model.mesh_facenum[k] == len(triangles), name
    # One visual mesh per body, the right one, and it is the body's only visual geom.
    for body, mesh in BODY_MESH.items():
        b = model.body(body).id
        vis = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b
               and model.geom_group[g] == 2]
        assert len(vis) == 1, body
        assert model.geom_type[vis[0]] == mujoco.mjtGeom.mjGEOM_MESH, body
        assert model.mesh(model.geom_dataid[vis[0]]).name == mesh, body
    assert len(visual_geoms(model)) == len(BODY_MESH)


def test_each_mesh_sits_in_its_urdf_link_frame(model: mujoco.MjModel) -> None:
    """URDF visual origin identity, scale 1: body-frame vertices span the STL's own box."""
    for g in visual_geoms(model):
        name = model.mesh(model.geom_dataid[g]).name
        file, lo, hi = MESHES[name]
        stl = read_binary_stl(MESH_DIR / file).reshape(-1, 3)
        placed = mesh_vertices_in_body(model, g)
        np.testing.assert_allclose(placed.min(0), stl.min(0), atol=1e-5, err_msg=name)
        np.testing.assert_allclose(placed.max(0), stl.max(0), atol=1e-5, err_msg=name)
        np.testing.assert_allclose(stl.min(0), lo, atol=BBOX_OF_SOURCE_M, err_msg=name)
        np.testing.assert_allclose(stl.max(0), hi, atol=BBOX_OF_SOURCE_M, err_msg=name)


def test_each_mesh_lies_on_its_links_collision_geoms(model: mujoco.MjModel) -> None:
    """World bounding box inside the body's collision-geom bounds, at home and 20 random poses."""
    d = mujoco.MjData(model)
    rng = np.random.default_rng(19)
    worst: dict[str, float] = {}
    for pose in range(21):
        if pose == 0:
            mujoco.mj_resetDataKeyframe(model, d, model.key(HOME_KEYFRAME).id)
        else:
            d.qpos[:] = rng.uniform(model.jnt_range[:, 0], model.jnt_range[:, 1])
        mujoco.mj_kinematics(model, d)
        for g in visual_geoms(model):
            b = model.geom_bodyid[g]
            coll = [c for c in range(model.ngeom) if model.geom_bodyid[c] == b
                    and model.geom_group[c] == 3]
            boxes = [collision_aabb(model, d, c) for c in coll]
            lo = np.min([bx[0] for bx in boxes], axis=0)
            hi = np.max([bx[1] for bx in boxes], axis=0)
            world = d.geom_xpos[g] + mesh_vertices_local(model, g) @ d.geom_xmat[g].reshape(3, 3).T
            reach = max(float((lo - world.min(0)).max()), float((world.max(0) - hi).max()))
            key = f"{model.body(b).name}/{model.mesh(model.geom_dataid[g]).name}"
            worst[key] = max(worst.get(key, -np.inf), reach)
    for key, reach in worst.items():
        tol = BBOX_TOL_BY_MESH_M.get(key.split("/")[1], BBOX_TOL_M)
        assert reach <= tol, f"{key}: mesh reaches {1000 * reach:.1f} mm beyond its collision geoms"
    # Each mesh also fills its collision bounds: no box is far off its link on the inside.
    assert min(worst.values()) > -0.01


def test_visual_geoms_are_contact_free_and_hidden_collision_geoms_are_not_drawn(
    model: mujoco.MjModel,
) -> None:
    for g in visual_geoms(model):
        assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0
        assert model.geom_group[g] == 2
    coll = [g for g in range(model.ngeom) if model.geom_group[g] == 3]
    assert len(coll) == 40 and all(model.geom_contype[g] == 1 for g in coll)
    # hrc_sim's renderers use MuJoCo's default option: groups 0-2 drawn, group 3 not.
    shown = mujoco.MjvOption().geomgroup
    assert shown[2] == 1 and shown[3] == 0


def _scene_with_falling_boxes() -> mujoco.MjSpec:
    """scene.xml plus small boxes released above the arms and body, where only meshes are."""
    spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(HOME_KEYFRAME).id)
    mujoco.mj_kinematics(m, d)
    for i, body in enumerate(("yumi_link_2_r", "yumi_link_4_l", "yumi_link_6_r",
                              "gripper_l_base", "yumi_body")):
        drop = spec.worldbody.add_body(name=f"drop_{i}", pos=d.body(body).xpos + [0, 0, 0.15])
        drop.add_freejoint()
        drop.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.015] * 3, mass=0.05)
    return spec


def test_no_contact_ever_involves_a_visual_geom() -> None:
    m = _scene_with_falling_boxes().compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(HOME_KEYFRAME).id)  # the boxes at their qpos0
    np.testing.assert_array_equal(d.qpos[-7 * 5:], m.qpos0[-7 * 5:])
    visual = set(visual_geoms(m))
    robot = m.body("yumi_body").id
    hit: set[str] = set()
    for _ in range(500):  # 1 s: the boxes land on the robot and the table
        for c in d.contact[: d.ncon]:
            assert c.geom1 not in visual and c.geom2 not in visual
            bodies = (m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2])
            if any(m.body_rootid[b] == robot for b in bodies):
                hit.update(m.body(b).name for b in bodies if m.body_rootid[b] == robot)
        mujoco.mj_step(m, d)
    # The boxes fell onto the robot's collision geoms, right through where its meshes are.
    assert len(hit) >= 6, f"the boxes touched only {sorted(hit)}: the test checked too little"


def test_removing_the_meshes_changes_neither_kinematics_nor_dynamics() -> None:
    full_spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    bare_spec = mujoco.MjSpec.from_file(str(SCENE_XML))
    for g in [g for g in bare_spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH]:
        bare_spec.delete(g)
    full, bare = full_spec.compile(), bare_spec.compile()
    assert full.ngeom - bare.ngeom == len(BODY_MESH)
    np.testing.assert_array_equal(full.body_mass, bare.body_mass)
    np.testing.assert_array_equal(full.body_inertia, bare.body_inertia)
    np.testing.assert_array_equal(full.body_ipos, bare.body_ipos)
    runs = []
    for m in (full, bare):
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, m.key(HOME_KEYFRAME).id)
        rng = np.random.default_rng(7)
        trace = []
        for step in range(400):
            if step % 50 == 0:  # a new random target every 0.1 s, within the control ranges
                lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
                d.ctrl[:] = home_ctrl(m) + 0.1 * rng.uniform(-1, 1, m.nu) * (hi - lo)
                d.ctrl[:] = np.clip(d.ctrl, lo, hi)
            mujoco.mj_step(m, d)
            trace.append(d.qpos.copy())
        runs.append((np.array(trace), d.xpos.copy(), d.xquat.copy()))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    np.testing.assert_array_equal(runs[0][2], runs[1][2])
    # And the FK at home is that of the primitive-only model (README.md, yumipy check).
    d = mujoco.MjData(full)
    mujoco.mj_resetDataKeyframe(full, d, full.key(HOME_KEYFRAME).id)
    mujoco.mj_kinematics(full, d)
    base = d.body("gripper_r_base").xpos - d.body("yumi_body").xpos
    np.testing.assert_allclose(base, HOME_GRIPPER_R_BASE, atol=1e-4)


def home_ctrl(m: mujoco.MjModel) -> np.ndarray:
    return m.key(HOME_KEYFRAME).ctrl.copy()

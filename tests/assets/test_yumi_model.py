"""Tests of our YuMi MJCF: it compiles, matches the Orebro URDF, tracks, grasps and stays stable.

The URDF checks read the Orebro URDF in ``../shared/reference/yumi/orebro_yumi_description/``
(the ``yumi_urdf`` fixture; skipped on a clone without ../shared)
and compute its forward kinematics with numpy, independently of MuJoCo.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hrc_sim.assets.yumi import (
    ARM_ACTUATORS,
    ARM_JOINTS,
    GRIPPER_ACTUATORS,
    GRIPPER_JOINTS,
    GRIPPER_TRAVEL,
    HOME_KEYFRAME,
    MIRROR_SIGNS,
    ROOT_BODY,
    SCENE_XML,
    SIDES,
    TCP_SITES,
    VELOCITY_LIMITS,
    YUMI_XML,
)

# --------------------------------------------------------------------------------------------
# URDF parsing and numpy forward kinematics


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: its child link hangs off ``parent`` at ``origin`` (4x4)."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float
    velocity: float
    mimic: str | None


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def parse_urdf(path: Path) -> dict[str, UrdfJoint]:
    """All joints of the URDF by name."""
    joints = {}
    for j in ET.parse(path).getroot().findall("joint"):
        o = j.find("origin")
        origin = np.eye(4)
        origin[:3, :3] = _rpy_matrix(*(float(v) for v in o.get("rpy", "0 0 0").split()))
        origin[:3, 3] = [float(v) for v in o.get("xyz", "0 0 0").split()]
        ax = j.find("axis")
        axis_text = ax.get("xyz") if ax is not None else "1 0 0"
        lim = j.find("limit")
        mim = j.find("mimic")
        joints[j.get("name")] = UrdfJoint(
            name=j.get("name"),
            kind=j.get("type"),
            parent=j.find("parent").get("link"),
            child=j.find("child").get("link"),
            origin=origin,
            axis=np.array([float(v) for v in axis_text.split()]),
            lower=float(lim.get("lower", 0)) if lim is not None else 0.0,
            upper=float(lim.get("upper", 0)) if lim is not None else 0.0,
            velocity=float(lim.get("velocity", 0)) if lim is not None else 0.0,
            mimic=mim.get("joint") if mim is not None else None,
        )
    return joints


def urdf_fk(joints: dict[str, UrdfJoint], q: dict[str, float], root: str) -> dict[str, np.ndarray]:
    """Pose (4x4) of every link below ``root`` in the root's frame, for joint values ``q``."""
    poses = {root: np.eye(4)}
    pending = list(joints.values())
    while ready := [j for j in pending if j.parent in poses]:  # joints above the root stay
        for j in ready:
            value = q.get(j.mimic or j.name, 0.0)
            motion = np.eye(4)
            if j.kind in ("revolute", "continuous"):
                motion[:3, :3] = _axis_angle(j.axis / np.linalg.norm(j.axis), value)
            elif j.kind == "prismatic":
                motion[:3, 3] = j.axis * value
            poses[j.child] = poses[j.parent] @ j.origin @ motion
            pending.remove(j)
    return poses


# --------------------------------------------------------------------------------------------
# Fixtures


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(YUMI_XML))


@pytest.fixture(scope="module")
def urdf(yumi_urdf: Path) -> dict[str, UrdfJoint]:
    return parse_urdf(yumi_urdf)


def _moving_urdf_joints(urdf: dict[str, UrdfJoint]) -> list[UrdfJoint]:
    return [j for j in urdf.values() if j.kind in ("revolute", "prismatic")]


def _step_from_home(side: str, index: int) -> float:
    """A 0.2 rad step for chain joint ``index``, pointing away from the torso at home.

    At home the wrists are close to the torso; the right arm's steps (-, +, +, +, +, +, +) move
    away from it, and the left arm uses their mirror image.
    """
    right = (-0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2)[index]
    return right if side == "r" else right * MIRROR_SIGNS[index]


# --------------------------------------------------------------------------------------------
# (a) Compilation and bookkeeping


def test_yumi_xml_compiles_with_names_and_mass(model: mujoco.MjModel) -> None:
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.timestep == pytest.approx(0.002)
    for s in SIDES:
        for j in ARM_JOINTS[s] + GRIPPER_JOINTS[s]:
            assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) >= 0, j
        for a in ARM_ACTUATORS[s] + (GRIPPER_ACTUATORS[s],):
            assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) >= 0, a
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TCP_SITES[s]) >= 0
        arm_mass = sum(model.body(f"yumi_link_{i}_{s}").mass[0] for i in range(1, 8))
        assert 8.2 < arm_mass < 8.4, f"arm {s}: {arm_mass:.3f} kg, docs/facts.md §8 says about 8.3"
    assert model.nu == 16
    assert model.body_subtreemass[model.body(ROOT_BODY).id] == pytest.approx(38.0, abs=0.1)
    assert set(VELOCITY_LIMITS) == {j for s in SIDES for j in ARM_JOINTS[s]}


def test_scene_xml_compiles_and_home_is_collision_free() -> None:
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(HOME_KEYFRAME).id)
    mujoco.mj_forward(m, d)
    assert d.ncon == 0, "the home pose touches something"
    for s in SIDES:
        for name in ARM_JOINTS[s]:
            lo, hi = m.joint(name).range
            assert lo < d.qpos[m.joint(name).qposadr[0]] < hi, name


def test_yumi_attaches_into_a_parent_spec() -> None:
    child = mujoco.MjSpec.from_file(str(YUMI_XML))
    parent = mujoco.MjSpec()
    for field in ("timestep", "integrator", "cone", "impratio"):
        setattr(parent.option, field, getattr(child.option, field))
    frame = parent.worldbody.add_frame(pos=[0.1, 0.2, 0.85])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frame.attach_body(child.body(ROOT_BODY), "yumi/", "")
        m = parent.compile()
    assert m.nu == 16 and m.neq == 2
    np.testing.assert_allclose(m.body(f"yumi/{ROOT_BODY}").pos, [0.1, 0.2, 0.85])
    assert m.key(f"yumi/{HOME_KEYFRAME}").qpos.shape == (m.nq,)


# --------------------------------------------------------------------------------------------
# (b), (c) Against the URDF


def test_joint_ranges_axes_and_velocities_match_urdf(
    model: mujoco.MjModel, urdf: dict[str, UrdfJoint]
) -> None:
    moving = _moving_urdf_joints(urdf)
    assert len(moving) == 18
    for j in moving:
        mj_joint = model.joint(j.name)
        np.testing.assert_allclose(mj_joint.range, [j.lower, j.upper], atol=1e-9, err_msg=j.name)
        # Our body frames are the URDF link frames, so axes compare directly.
        np.testing.assert_allclose(mj_joint.axis, j.axis, atol=1e-9, err_msg=j.name)
        hinge = mj_joint.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert hinge == (j.kind == "revolute"), j.name
        assert model.body(mj_joint.bodyid[0]).name == j.child, j.name
        if j.name in VELOCITY_LIMITS:
            assert VELOCITY_LIMITS[j.name] == pytest.approx(j.velocity, rel=1e-9), j.name


def test_forward_kinematics_matches_urdf(model: mujoco.MjModel, urdf: dict[str, UrdfJoint]) -> None:
    data = mujoco.MjData(model)
    moving = [j for j in _moving_urdf_joints(urdf) if j.mimic is None]
    links = [f"yumi_link_{i}_{s}" for s in SIDES for i in range(1, 8)]
    links += [f"gripper_{s}_base" for s in SIDES]
    links += [f"gripper_{s}_finger_{f}" for s in SIDES for f in "rl"]
    rng = np.random.default_rng(20240611)
    worst_mm, worst_deg = 0.0, 0.0
    for _ in range(50):
        q = {j.name: rng.uniform(j.lower, j.upper) for j in moving}
        for j in _moving_urdf_joints(urdf):
            data.qpos[model.joint(j.name).qposadr[0]] = q[j.mimic or j.name]
        mujoco.mj_kinematics(model, data)
        expected = urdf_fk(urdf, q, ROOT_BODY)
        root = data.body(ROOT_BODY)
        r_root = root.xmat.reshape(3, 3)
        for link in links:
            body = data.body(link)
            pos = r_root.T @ (body.xpos - root.xpos)
            rot = r_root.T @ body.xmat.reshape(3, 3)
            err_mm = 1000 * np.linalg.norm(pos - expected[link][:3, 3])
            cos = (np.trace(expected[link][:3, :3].T @ rot) - 1) / 2
            err_deg = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
            worst_mm, worst_deg = max(worst_mm, err_mm), max(worst_deg, err_deg)
    assert worst_mm < 3.0 and worst_deg < 1.0, f"FK error {worst_mm:.3f} mm, {worst_deg:.3f} deg"


# --------------------------------------------------------------------------------------------
# (d) Actuator tracking


def _step_response(model: mujoco.MjModel, actuator: str, step: float, seconds: float = 1.5):
    """Step one actuator's ctrl from home (others hold); return (times, positions, target)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(HOME_KEYFRAME).id)
    a = model.actuator(actuator).id
    mujoco.mj_forward(model, data)
    target = data.ctrl[a] + step
    data.ctrl[a] = target
    times, values = [], []
    while data.time < seconds:
        mujoco.mj_step(model, data)
        times.append(data.time)
        values.append(data.actuator_length[a])  # joint angle or mean finger opening
    return np.array(times), np.array(values), target


_ACTUATOR_CASES = [(s, i) for s in SIDES for i in range(7)] + [(s, None) for s in SIDES]


@pytest.mark.parametrize(("side", "index"), _ACTUATOR_CASES)
def test_actuator_reaches_step_within_one_second(
    model: mujoco.MjModel, side: str, index: int | None
) -> None:
    if index is None:
        actuator, step = GRIPPER_ACTUATORS[side], -0.4 * GRIPPER_TRAVEL
    else:
        actuator, step = ARM_ACTUATORS[side][index], _step_from_home(side, index)
    times, values, target = _step_response(model, actuator, step)
    outside = np.nonzero(np.abs(values - target) > 0.02 * abs(step))[0]
    settle = times[outside[-1] + 1] if len(outside) else times[0]
    overshoot = max(0.0, float(np.max((values - target) * np.sign(step)))) / abs(step)
    assert settle <= 1.0, f"{actuator}: within 2% only after {settle:.3f} s"
    assert overshoot < 0.10, f"{actuator}: overshoot {100 * overshoot:.1f}%"


# --------------------------------------------------------------------------------------------
# (e) Grasp and hold


ITEM_HALF = np.array([0.015, 0.015, 0.02])  # m; 30 mm across the jaws
ITEM_MASS = 0.3  # kg
P = "yumi/"  # prefix of the attached robot's names


def _grasp_model(side: str) -> mujoco.MjModel:
    """YuMi attached into a fresh spec (as the packaging scene does) plus one free box item.

    The robot is mounted tilted so that at home the ``side`` gripper points straight down: the
    jaws close horizontally and gravity pulls the item out along the pads, the hardest case.
    """
    child = mujoco.MjSpec.from_file(str(YUMI_XML))
    alone = child.compile()
    data = mujoco.MjData(alone)
    mujoco.mj_resetDataKeyframe(alone, data, alone.key(HOME_KEYFRAME).id)
    mujoco.mj_kinematics(alone, data)
    approach = data.site(TCP_SITES[side]).xmat.reshape(3, 3)[:, 2]
    z_to_approach = np.zeros(4)
    mujoco.mju_quatZ2Vec(z_to_approach, approach)
    inverse, mount = np.zeros(4), np.zeros(4)
    mujoco.mju_negQuat(inverse, z_to_approach)
    mujoco.mju_mulQuat(mount, np.array([0.0, 1.0, 0.0, 0.0]), inverse)  # then z -> -z
    parent = mujoco.MjSpec()
    for field in ("timestep", "integrator", "cone", "impratio"):
        setattr(parent.option, field, getattr(child.option, field))
    frame = parent.worldbody.add_frame(pos=[0, 0, 0.85], quat=mount)
    frame.attach_body(child.body(ROOT_BODY), P, "")
    item = parent.worldbody.add_body(name="item")
    item.add_freejoint()
    item.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=ITEM_HALF, mass=ITEM_MASS)
    return parent.compile()


@pytest.mark.parametrize("side", SIDES)
def test_gripper_holds_item_against_gravity(side: str) -> None:
    m = _grasp_model(side)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(P + HOME_KEYFRAME).id)
    fingers = [m.joint(P + j).qposadr[0] for j in GRIPPER_JOINTS[side]]
    d.qpos[fingers] = ITEM_HALF[0] + 0.002  # jaws 4 mm wider than the item
    mujoco.mj_kinematics(m, d)
    base = d.body(f"{P}gripper_{side}_base")
    r_base = base.xmat.reshape(3, 3)
    adr = m.joint(m.body("item").jntadr[0]).qposadr[0]
    d.qpos[adr : adr + 3] = base.xpos + r_base @ np.array([0, 0, 0.118])  # between the pads
    mujoco.mju_mat2Quat(d.qpos[adr + 3 : adr + 7], r_base.flatten())
    d.ctrl[m.actuator(P + GRIPPER_ACTUATORS[side]).id] = 0.0  # close

    def item_in_tcp() -> np.ndarray:
        tcp = d.site(P + TCP_SITES[side])
        return tcp.xmat.reshape(3, 3).T @ (d.body("item").xpos - tcp.xpos)

    while d.time < 0.3:  # close and settle
        mujoco.mj_step(m, d)
    tcp_z = d.site(P + TCP_SITES[side]).xmat.reshape(3, 3)[:, 2]
    assert tcp_z[2] < -0.999, "the test needs the gripper pointing down"
    start = item_in_tcp()
    while d.time < 2.3:
        mujoco.mj_step(m, d)
    drift = np.linalg.norm(item_in_tcp() - start)
    pads = {
        m.body(m.geom_bodyid[g]).name
        for c in d.contact[: d.ncon]
        for g in (c.geom1, c.geom2)
        if m.geom_bodyid[g] != m.body("item").id
    }
    assert pads == {f"{P}gripper_{side}_finger_r", f"{P}gripper_{side}_finger_l"}
    assert drift < 0.01, f"item moved {1000 * drift:.1f} mm relative to the TCP in 2 s"
    assert all(w.number == 0 for w in d.warning)


# --------------------------------------------------------------------------------------------
# (f) Stability under random controls


def test_scene_is_stable_under_small_random_controls() -> None:
    m = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(HOME_KEYFRAME).id)
    home = d.ctrl.copy()
    rng = np.random.default_rng(7)
    lo, hi = m.actuator_ctrlrange.T
    span = np.where(m.actuator_trntype == mujoco.mjtTrn.mjTRN_TENDON, GRIPPER_TRAVEL, 0.3)
    while d.time < 2.0:
        if round(d.time / m.opt.timestep) % 50 == 0:  # new targets every 0.1 s
            d.ctrl[:] = np.clip(home + span * rng.uniform(-0.5, 0.5, m.nu), lo, hi)
        mujoco.mj_step(m, d)
        assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel)), f"NaN at {d.time}"
    raised = {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(d.warning) if w.number}
    assert not raised, f"data.warning raised: {raised}"

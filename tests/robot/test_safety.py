"""Robot-person separation and contact (hrc_sim.robot.safety), checked by hand and in the
real packaging scene.

A two-geom model (a box standing for the robot, a sphere for the person) gives distances that
can be worked out on paper; the real scene (YuMi at home, the humanoid as mocap bodies) gives a
scripted pose with the person's hand at the robot's gripper (a contact) and one far away (none).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hrc_sim.cell.layout import DEFAULT_LAYOUT
from hrc_sim.cell.scene import SceneOptions, build_spec, home_qpos
from hrc_sim.human.playback.person import HUMAN_PREFIX, add_person, person_geoms
from hrc_sim.robot.safety import (
    HORIZON_M,
    SafetyMonitor,
    protective_distance,
    transient_force,
)
from hrc_sim.robot.safety_summary import summarize_safety

BOX_HALF = (0.1, 0.2, 0.3)
SPHERE_R = 0.05

TWO_GEOMS = f"""
<mujoco>
  <worldbody>
    <body name="yumi_body" pos="0 0 1">
      <geom type="box" size="{BOX_HALF[0]} {BOX_HALF[1]} {BOX_HALF[2]}"/>
      <site name="tcp_r" pos="0 0 0"/>
      <site name="tcp_l" pos="0 0 0"/>
    </body>
    <body name="{HUMAN_PREFIX}head" mocap="true" pos="3 0 1">
      <geom name="{HUMAN_PREFIX}head" type="sphere" size="{SPHERE_R}" contype="0"
            conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture()
def two_geoms():
    model = mujoco.MjModel.from_xml_string(TWO_GEOMS)
    data = mujoco.MjData(model)
    return model, data, SafetyMonitor(model, data)


def _check(model, data, monitor, head_pos) -> None:
    data.mocap_pos[0] = head_pos
    mujoco.mj_forward(model, data)
    data.time += model.opt.timestep  # as after mj_step: the positions are the step's start
    monitor.person_moved()
    monitor.update()


def test_protective_distance_by_hand():
    # v = 0: v_h T_r + Z_d + Z_r = 1.6 * 0.1 + 0.06 + 0.003
    assert protective_distance(0.0) == pytest.approx(0.223)
    # v = 1.1 m/s: T_s = 0.1 s, S_s = 1.21 / 22 = 0.055 m
    assert protective_distance(1.1) == pytest.approx(1.6 * 0.2 + 0.11 + 0.055 + 0.063)


def test_transient_force_by_hand():
    # a hand (0.6 kg, 75 N/mm) hit at 0.5 m/s by 4.3 kg: mu = 0.52653, F = 0.5 sqrt(75e3 mu)
    mu = 1.0 / (1.0 / 0.6 + 1.0 / 4.3)
    assert transient_force(0.5, "hand", 4.3) == pytest.approx(0.5 * math.sqrt(75e3 * mu))
    assert transient_force(0.5, "hand", 4.3) == pytest.approx(99.2, abs=0.5)


def test_separation_matches_the_distance_worked_out_by_hand(two_geoms):
    model, data, monitor = two_geoms
    # in front of the +x face: distance = x - half_x - r
    _check(model, data, monitor, [0.45, 0.0, 1.0])
    assert monitor.separation_m == pytest.approx(0.45 - BOX_HALF[0] - SPHERE_R, abs=1e-6)
    # off the box's corner edge (x and z beyond it): distance to the edge point minus r
    _check(model, data, monitor, [0.3, 0.05, 1.5])
    expected = math.hypot(0.3 - BOX_HALF[0], 0.5 - BOX_HALF[2]) - SPHERE_R
    assert monitor.separation_m == pytest.approx(expected, abs=1e-6)
    assert monitor.protective_m == pytest.approx(protective_distance(0.0))
    fig = monitor.figures()
    assert fig.min_separation_m == pytest.approx(min(0.3, expected), abs=1e-6)
    assert fig.contacts == 0 and fig.ssm_violations == 0  # both above S_p (0.223 m)
    # within S_p: one violation, counted once over two steps
    _check(model, data, monitor, [0.25, 0.0, 1.0])
    _check(model, data, monitor, [0.26, 0.0, 1.0])
    assert monitor.figures().ssm_violations == 1
    assert monitor.figures().ssm_violation_s == pytest.approx(2 * model.opt.timestep)


def test_overlap_is_a_contact_and_far_is_not(two_geoms):
    model, data, monitor = two_geoms
    _check(model, data, monitor, [3.0, 0.0, 1.0])
    assert monitor.separation_m == HORIZON_M and not monitor.in_contact
    _check(model, data, monitor, [0.16, 0.0, 1.0])  # 1 cm off the face
    assert not monitor.in_contact and monitor.separation_m == pytest.approx(0.01, abs=1e-6)
    _check(model, data, monitor, [0.15, 0.0, 1.0])  # touching
    _check(model, data, monitor, [0.14, 0.0, 1.0])  # 1 cm into the box's face
    assert monitor.in_contact and monitor.separation_m == pytest.approx(-0.01, abs=1e-6)
    assert monitor.contact_region == "skull"
    _check(model, data, monitor, [3.0, 0.0, 1.0])
    fig = monitor.figures()
    assert (fig.contacts, fig.contact_steps) == (1, 2)
    assert fig.min_separation_m == pytest.approx(-0.01, abs=1e-6)
    # the sphere moved 1 cm in one step (0.002 s): 5 m/s into the still box (its whole mass,
    # 48 kg, halved: m_R = 24 kg); Annex A: F = 5 sqrt(150e3 / (1 / 4.4 + 1 / 24))
    assert fig.peak_contact_force_n == pytest.approx(5.0 * math.sqrt(150e3 / (1 / 4.4 + 1 / 24)),
                                                     rel=1e-6)
    summary = summarize_safety([fig.as_dict()])
    assert summary["episodes_with_contact"] == 1 and summary["all_contacts"] == 1
    # the box stood still: the person walked into it (not a contact while the robot moves)
    assert summary["person_into_still_robot"] == 1 and summary["contacts"] == 0


@pytest.fixture(scope="module")
def cell():
    """YuMi at home and the default humanoid as mocap bodies, in the packaging scene."""
    spec = build_spec(SceneOptions(DEFAULT_LAYOUT, True, lambda s, _f: add_person(s, None)))
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model)
    mujoco.mj_forward(model, data)
    return model, data


def _pose_person(model, data, offset) -> None:
    """The humanoid's rest pose shifted so that its right hand lands at ``offset`` (m)."""
    from hrc_sim.human.humanoid import humanoid_model

    h = humanoid_model(None)
    hd = mujoco.MjData(h)
    mujoco.mj_kinematics(h, hd)
    hand = hd.xpos[h.body("rhand").id]
    ids = [model.body_mocapid[model.body(HUMAN_PREFIX + h.body(b).name).id]
           for b in range(1, h.nbody)]
    data.mocap_pos[ids] = hd.xpos[1:] - hand + offset
    data.mocap_quat[ids] = hd.xquat[1:]
    mujoco.mj_forward(model, data)


def test_scripted_touch_in_the_real_scene_is_a_contact(cell):
    model, data = cell
    monitor = SafetyMonitor(model, data)
    assert len(person_geoms(model)) == 45 and len(monitor.robot) > 20
    gripper = data.xpos[model.body("gripper_r_base").id].copy()
    _pose_person(model, data, gripper)  # the right hand's origin in the gripper's body
    monitor.person_moved()
    monitor.update()
    assert monitor.in_contact and monitor.separation_m < 0
    assert monitor.contact_region in ("hand", "lower_arm")  # the forearm overlaps most
    # brute force over every pair agrees with the monitor's broad phase
    brute = min(mujoco.mj_geomDistance(model, data, int(a), int(b), 10.0, None)
                for a in monitor.robot for b in person_geoms(model))
    assert monitor.separation_m == pytest.approx(brute, abs=1e-9)


def test_far_pose_in_the_real_scene_is_not(cell):
    model, data = cell
    monitor = SafetyMonitor(model, data)
    _pose_person(model, data, np.array([4.0, 3.0, 1.0]))
    monitor.person_moved()
    monitor.update()
    fig = monitor.figures()
    assert not monitor.in_contact and fig.contacts == 0
    assert fig.min_separation_m == HORIZON_M and fig.below_0_5_s == 0.0

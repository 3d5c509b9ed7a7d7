"""hrc_sim.robot.slowdowns: the PFL cap's slowdowns of a swept tool near the person."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hrc_sim.assets.yumi import YUMI_XML
from hrc_sim.human.mocap.capsules import CAPSULES
from hrc_sim.robot import slowdowns
from hrc_sim.robot.holds import PhaseClock
from hrc_sim.robot.pfl import SafetyConfig, permissible_speed
from hrc_sim.robot.safety import arm_masses, robot_geoms
from hrc_sim.robot.sweep import FRAME_S
from tests.robot.test_holds import FPS, person

CFG = SafetyConfig()
HAND = next(j for j, c in enumerate(CAPSULES) if c.name == "l_hand")


def test_the_robot_mass_is_the_yumi_arms():
    m = mujoco.MjModel.from_xml_path(str(YUMI_XML))
    assert slowdowns.ROBOT_MASS_KG == pytest.approx(arm_masses(m, robot_geoms(m)).max(),
                                                    abs=1e-3)


def rate_at(gap: float, hand_speed: float, tool_speed: float) -> float:
    """The rate of one tool sphere at ``gap`` from the left hand, the rest of the person far."""
    gaps = np.full((1, 1, len(CAPSULES), 1), 5.0)
    gaps[0, 0, HAND, 0] = gap
    person_v = np.zeros((len(CAPSULES), 1))
    person_v[HAND] = hand_speed
    return float(slowdowns.pfl_rate(gaps, np.array([[tool_speed]]), person_v, CFG)[0, 0])


def test_the_cap_is_the_hands_permissible_speed_less_the_hands_own():
    v_hand = permissible_speed("hand", slowdowns.ROBOT_MASS_KG) * CFG.speed_margin
    assert v_hand == pytest.approx(1.27, abs=0.01)
    assert rate_at(0.05, 0.0, 0.5) == 1.0  # a still hand: the tool is slower than the cap
    assert rate_at(0.05, 1.2, 0.5) == pytest.approx((v_hand - 1.2) / 0.5, rel=1e-5)
    assert rate_at(0.05, 1.5, 0.5) == pytest.approx(slowdowns.MIN_RATE)  # hand faster than cap
    # beyond the clearance the cap rises on the braking curve (a frame's travel less) ...
    d = 0.15 - CFG.top_speed_m_s * FRAME_S - CFG.pfl_clearance_m
    cap = math.sqrt(v_hand ** 2 + 2 * CFG.brake_m_s2 * d)
    assert rate_at(0.15, 1.2, 0.5) == pytest.approx((cap - 1.2) / 0.5, rel=1e-5)
    # ... and past the gap where it passes the top speed, the layer takes no cap at all
    assert rate_at(0.25, 1.45, 0.5) == 1.0


def test_the_rate_ramps_back_up():
    rate = np.array([[1.0, 0.2, 1.0, 1.0, 1.0]])
    assert np.allclose(slowdowns.ramped(rate, 0.4), [[1.0, 0.2, 0.6, 1.0, 1.0]])


def test_a_hand_sweeping_past_the_path_slows_the_skill_and_a_still_one_does_not(sweeps):
    v = "place_item2_L"
    tool = sweeps[v].spheres[::4, -1, :3]
    at = tool[len(tool) // 2] + np.array([0.0, 0.0, 0.5])  # the arm 0.12 m from the path
    still = person(3000, at)
    moving = tuple(x.copy() for x in still)
    wave = 0.1 * np.sin(np.arange(len(moving[0])) / FPS * 2 * np.pi * 2.0)  # up to 1.26 m/s
    for arr in moving[:2]:
        arr[:, :, 1] += wave[:, None].astype(np.float32)
    clocks = [PhaseClock(sweeps, p, FPS, (0.0, 20.0)) for p in (person(3000), still, moving)]
    assert clocks[2].ahead_gap(v).min() > CFG.yield_clearance_m  # never held
    for start in (1.0, 1.1, 1.2, 1.3):
        nominal, by_still, by_moving = (c.end(v, start) for c in clocks)
        assert by_still == pytest.approx(nominal) and nominal - start == pytest.approx(
            sweeps[v].duration_s)
        assert 0.05 < by_moving - nominal < 0.5, start

"""The safety layer (hrc_sim.robot.guard) in real MuJoCo scenes with real IK: YuMi's
skills in the packaging scene with the humanoid posed at a skill's target, on its path, or far.

A hand at the release point makes the place skill hold (and the arm, held still with the hand
near, rise off its path) until the hand leaves; a hand or a head
on the carry path is passed at most at its region's permissible speed (ISO/TS 15066 Annex A);
the way back from the way out of a box is not taken; nobody near, the layer changes nothing,
bit for bit.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hrc_sim.cell.layout import DEFAULT_LAYOUT
from hrc_sim.cell.scene import SceneOptions, build_spec
from hrc_sim.closed_loop.stepping import SceneExecutor
from hrc_sim.human.humanoid import humanoid_model
from hrc_sim.human.playback.person import HUMAN_PREFIX, add_person
from hrc_sim.robot.executor import Track
from hrc_sim.robot.grippers import payload_mass
from hrc_sim.robot.guard import SafetyLayer
from hrc_sim.robot.pfl import SafetyConfig, permissible_speed
from hrc_sim.robot.safety import SafetyMonitor
from hrc_sim.robot.skills import SkillWorld
from hrc_sim.robot.waypoints import PLACE, READY

FAR = np.array([4.0, 3.0, 1.0])


@pytest.fixture(scope="module")
def skills() -> SkillWorld:
    return SkillWorld()


class Cell:
    """The packaging scene with the humanoid as mocap bodies, the robot's skills acting on it,
    the monitor after every step and (``safety``) the layer in charge of the paths."""

    def __init__(self, skills: SkillWorld, safety: bool, config: SafetyConfig | None = None):
        spec = build_spec(SceneOptions(DEFAULT_LAYOUT, True, lambda s, _f: add_person(s, None)))
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.monitor = SafetyMonitor(self.model, self.data)
        self.world = skills.acting_on(self.model, self.data, None)
        self.world.reset(box=(2, "L"))
        self.safety, self.config = safety, config
        self.watch: list = []  # called after every step
        self._steps = 0
        self.executor = SceneExecutor(self.model, self.data, self._substep)
        self.layer = None
        if safety:
            self.layer = SafetyLayer(self.monitor, config)
            self.executor.use(self.layer)
        self.world.executor = self.executor
        self.pose(FAR, "rhand")

    def _substep(self) -> None:
        """As the closed-loop world's: a broad phase at every suit frame (5 steps)."""
        mujoco.mj_step(self.model, self.data)
        self._steps += 1
        if self._steps % 5 == 0:
            self.monitor.person_moved()
        self.monitor.update()
        for fn in self.watch:
            fn()

    def pose(self, at: np.ndarray, body: str) -> None:
        """The humanoid's rest pose moved so that ``body``'s origin lands at ``at``."""
        h = humanoid_model(None)
        hd = mujoco.MjData(h)
        mujoco.mj_kinematics(h, hd)
        ids = [self.model.body_mocapid[self.model.body(HUMAN_PREFIX + h.body(b).name).id]
               for b in range(1, h.nbody)]
        self.data.mocap_pos[ids] = hd.xpos[1:] - hd.xpos[h.body(body).id] + at
        self.data.mocap_quat[ids] = hd.xquat[1:]
        mujoco.mj_kinematics(self.model, self.data)
        self.monitor.person_moved()

    def ready_and_place(self) -> tuple:
        ctx = self.world.context(2, "item2_0", "L", box_k=2)
        ready = self.world.run(READY, ctx)
        place = self.world.run(PLACE, ctx, start=self.world.plan_end(READY, ctx))
        return ready, place

    def tcp_at(self, script, ctx, move_index: int, fraction: float, start=None) -> np.ndarray:
        """The TCP position at ``fraction`` of a planned move (forward kinematics)."""
        seg = self.world.plan(script, ctx, start).segments[move_index]
        q = seg.path[int(fraction * (len(seg.path) - 1))]
        d = mujoco.MjData(self.model)
        d.qpos[:] = self.data.qpos
        d.qpos[self.executor.qadr] = q
        mujoco.mj_kinematics(self.model, d)
        return d.site_xpos[self.model.site("tcp_l").id].copy()


def test_permissible_speed_by_hand():
    # a hand (0.6 kg, 75 N/mm, 280 N transient) and m_R = 4.4 kg: mu = 0.528 kg
    mu = 1.0 / (1.0 / 0.6 + 1.0 / 4.4)
    assert permissible_speed("hand", 4.4) == pytest.approx(280.0 / math.sqrt(75e3 * mu))
    assert permissible_speed("hand", 4.4) == pytest.approx(1.41, abs=0.01)
    assert permissible_speed("chest", 4.4) == pytest.approx(0.89, abs=0.01)
    cfg = SafetyConfig()
    assert cfg.speed_cap(0.05, 1.0) == cfg.speed_margin
    assert cfg.speed_cap(cfg.free_beyond_m(1.0), 1.0) == pytest.approx(cfg.top_speed_m_s)


def test_nobody_near_changes_nothing_bit_for_bit(skills):
    runs = []
    for safety in (False, True):
        cell = Cell(skills, safety)
        ready, place = cell.ready_and_place()
        assert ready.success and place.success, (ready.reason, place.reason)
        runs.append((ready.duration_s, place.duration_s, cell.data.qpos.copy(),
                     cell.data.qvel.copy()))
        if cell.layer is not None:
            assert cell.layer.holds == [] and cell.layer.state == "free"
    (r0, p0, q0, v0), (r1, p1, q1, v1) = runs
    assert (r0, p0) == (r1, p1)
    assert np.array_equal(q0, q1) and np.array_equal(v0, v1)


def test_a_hand_at_the_target_holds_the_robot_until_it_leaves(skills):
    durations = {}
    for safety in (False, True):
        cell = Cell(skills, safety)
        ctx = cell.world.context(2, "item2_0", "L", box_k=2)
        assert cell.world.run(READY, ctx).success
        hover = cell.world.plan_end(READY, ctx)
        target = cell.tcp_at(PLACE, ctx, 0, 1.0, hover)  # where the item is let go
        cell.pose(target, "rhand")
        t_leave = float(cell.data.time) + 1.5
        left = []

        def leave(cell=cell, t_leave=t_leave, left=left) -> None:
            if not left and cell.data.time >= t_leave:
                cell.pose(FAR, "rhand")
                left.append(True)

        off_path: list[float] = []  # the arm's evasion off its path (rad at its farthest)

        def evading(cell=cell, off_path=off_path) -> None:
            t = cell.executor.track
            if t is not None and t.offset is not None:
                off_path.append(float(np.abs(t.offset).max()))

        cell.watch += [leave, evading]
        t0 = float(cell.data.time)
        place = cell.world.run(PLACE, ctx, start=hover)
        assert place.success, place.reason
        durations[safety] = place.duration_s
        if safety:
            assert len(cell.layer.holds) == 1
            start, length = cell.layer.holds[0]
            assert start == pytest.approx(t0, abs=0.02)  # held before it moved off
            assert length == pytest.approx(t_leave - start, abs=0.03)  # resumed as it left
            # the hand within the back-off clearance of the still arm at its path's start:
            # the arm rose off its path, and was back on it when the skill ended
            assert max(off_path) > 0.05
            assert cell.executor.track.offset is None
        else:
            assert off_path == []
    # the skill ends as before, later by the hold and the way back onto the path
    assert 1.5 - 0.15 <= durations[True] - durations[False] <= 1.5 + 0.8


def test_a_hand_shaking_faster_than_its_permissible_speed_keeps_the_arm_on_its_path(skills):
    """The hand at the release point as above, shaking by 3 cm every suit frame (3 m/s, over
    the hand's permissible 1.41 m/s): the PFL cap less the hand's own speed is 0, so the held
    arm does not rise off its path toward the hand's way (a hand that strikes it strikes an
    arm at rest); once the hand is gone the place goes on."""
    cell = Cell(skills, True)
    ctx = cell.world.context(2, "item2_0", "L", box_k=2)
    assert cell.world.run(READY, ctx).success
    hover = cell.world.plan_end(READY, ctx)
    cell.pose(cell.tcp_at(PLACE, ctx, 0, 1.0, hover), "rhand")
    human = [cell.model.body_mocapid[b] for b in range(cell.model.nbody)
             if cell.model.body(b).name.startswith(HUMAN_PREFIX)
             and cell.model.body_mocapid[b] >= 0]
    rest = cell.data.mocap_pos[human].copy()
    t_leave = float(cell.data.time) + 1.0
    off_path: list[float] = []
    steps = [0]

    def shake(cell=cell) -> None:
        steps[0] += 1
        if cell.data.time >= t_leave:
            if steps[0] % 5 == 0:
                cell.data.mocap_pos[human] = rest + 3.0  # gone
            return
        if steps[0] % 5 == 0:  # a suit frame: the hand 3 cm to the other side
            cell.data.mocap_pos[human] = rest + [0.03 * ((steps[0] // 5) % 2), 0.0, 0.0]
        t = cell.executor.track
        if t is not None and t.offset is not None:
            off_path.append(float(np.abs(t.offset).max()))

    cell.watch.append(shake)
    place = cell.world.run(PLACE, ctx, start=hover)
    assert place.success, place.reason
    assert cell.layer.holds and cell.layer.holds[0][1] > 0.8  # held for the hand
    assert max(off_path, default=0.0) < 0.05  # uncapped: 1.5 rad off the path, into the hand


@pytest.mark.parametrize("body, region", [("rhand", "hand"), ("head", "skull")])
def test_a_body_part_on_the_path_is_passed_within_its_permissible_speed(skills, body, region):
    """The hold bound short, so that the robot goes on past the body part under the PFL cap."""
    config = SafetyConfig(hold_max_s=0.2)
    worst = {}
    for safety in (False, True):
        cell = Cell(skills, safety, config)
        ctx = cell.world.context(2, "item2_0", "L", box_k=2)
        cell.pose(cell.tcp_at(READY, ctx, 4, 0.5), body)  # half way along the carry to hover
        m_r = cell.monitor.robot_mass[cell.monitor.robot[0]] + payload_mass(cell.model)
        seen = []
        vel = np.zeros(6)

        def watch(cell=cell, seen=seen, vel=vel, m_r=m_r) -> None:
            """Within the clearance: the closest robot geom's speed over its region's limit."""
            mon, m, d = cell.monitor, cell.model, cell.data
            if mon.separation_m < config.pfl_clearance_m:
                g_r, g_p = min(mon.candidates, key=lambda pair: mujoco.mj_geomDistance(
                    m, d, pair[0], pair[1], 1.0, None))
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_GEOM, g_r, vel, 0)
                seen.append((float(np.linalg.norm(vel[3:]))
                             / permissible_speed(mon.region[g_p], m_r), mon.region[g_p]))

        cell.watch.append(watch)
        ready = cell.world.run(READY, ctx)
        assert ready.success, ready.reason
        assert any(r == region for _, r in seen), f"never within the clearance of the {region}"
        worst[safety] = max(ratio for ratio, _ in seen)
        if safety:
            assert cell.monitor.figures().contacts_over_speed_limit == 0
    assert worst[True] <= 1.0
    assert worst[True] > 0.2  # it did go on, at a speed near the limit
    if region == "skull":
        assert worst[False] > 2.0  # without the layer it passes far faster


def test_a_person_walking_into_a_still_robot_is_counted_apart(skills):
    cell = Cell(skills, False)
    gripper = cell.data.xpos[cell.model.body("gripper_r_base").id].copy()
    for k in range(5):  # the hand comes in along x over five suit frames, the robot still
        cell.pose(gripper + np.array([0.08 - 0.02 * k, 0.0, 0.0]), "rhand")
        cell.executor.step(5)
    fig = cell.monitor.figures()
    assert fig.contacts >= 1 and fig.still_contacts == fig.contacts
    assert fig.contacts_over_force_limit == 0 and fig.contacts_over_speed_limit == 0


def test_the_robot_waits_outside_the_hand_s_work_and_comes_back_when_it_leaves(skills):
    """A hand 0.25 m under the hover point (and 0.1 m farther from the robot), where the robot
    would wait for the event: the carry
    there holds (a hold, not a contact) until the hand leaves; waiting there with the hand
    back within the wait clearance, the arm backs away, and rejoins once the hand is gone."""
    cell = Cell(skills, True)
    ctx = cell.world.context(2, "item2_0", "L", box_k=2)
    hover = cell.world.plan_end(READY, ctx)
    below = cell.tcp_at(READY, ctx, 4, 1.0) + np.array([0.1, 0.0, -0.25])
    cell.layer.waits_at = hover
    cell.pose(below, "rhand")
    t_leave = float(cell.data.time) + 4.0
    left: list[bool] = []

    def leave() -> None:
        if not left and cell.data.time >= t_leave:
            cell.pose(FAR, "rhand")
            left.append(True)

    cell.watch.append(leave)
    assert cell.world.run(READY, ctx).success
    assert left and len(cell.layer.holds) == 1
    start, length = cell.layer.holds[0]
    assert start + length == pytest.approx(t_leave, abs=0.03)  # resumed as the hand left
    cell.layer.waits_at = None
    track = cell.executor.track
    assert track.p == track.end
    cell.pose(below, "rhand")
    cell.executor.step(5)
    sep = cell.monitor.separation_m
    assert 0.0 < sep < SafetyConfig().wait_clearance_m
    cell.executor.dwell(500, back_off=True)  # 1 s of waiting for the event
    assert track.p < track.end and cell.monitor.separation_m > sep + 0.05
    cell.pose(FAR, "rhand")
    assert cell.executor.rejoin()
    assert track.p == track.end and track.offset is None
    assert cell.monitor.figures().contacts == 0


def test_backing_away_does_not_take_the_gripper_deeper_into_the_box(skills):
    """Back along the way up out of the box the gripper would go down where the person reaches:
    the layer holds there instead. Back up the way into the box, or back down the way out of
    a bin (the robot's side, not the person's), it may back away."""
    cell = Cell(skills, True)
    ctx = cell.world.context(2, "item2_0", "L", box_k=2)
    hover = cell.world.plan_end(READY, ctx)

    def track(script, move: int, start=None) -> Track:
        path = np.asarray(cell.world.plan(script, ctx, start).segments[move].path)
        q = np.repeat(path, 16, axis=0)  # about 0.6 s of physics steps
        return Track(q, np.zeros_like(q), q, q[-1], ("l",))

    into_box, out_of_box, out_of_bin = track(PLACE, 0, hover), track(PLACE, 2, hover), \
        track(READY, 3)
    layer = cell.layer
    assert cell.tcp_at(PLACE, ctx, 2, 0.0, hover)[2] < layer._floor_z  # it starts in the box
    assert layer._back_low(out_of_box, out_of_box.end)
    assert not layer._back_low(out_of_box, 0)  # nothing to go back along
    assert not layer._back_low(into_box, into_box.end)
    assert not layer._back_low(out_of_bin, out_of_bin.end)


@pytest.mark.parametrize("stop_where", [True, False])
def test_a_hard_stop_leaves_the_arm_at_rest_where_it_stopped(skills, stop_where):
    """The PFL cap falling to 0 in the middle of the carry (as a hand coming at the gripper
    faster than its permissible speed makes it): the arm is at rest within 60 ms and stays so.
    Without the braking stop (``stop_where`` False) the arm overshoots the frozen reference
    and creeps back to it at several cm/s for over 0.1 s, where a hand striking it counts as
    a contact while the robot moves."""
    cell = Cell(skills, True)
    layer, dofs = cell.layer, cell.executor.dadr
    ctx = cell.world.context(2, "item2_0", "L", box_k=2)
    trace: list[tuple[float, float, float]] = []  # (time, rate, fastest arm joint)
    stop_at: list[float] = []
    capped = layer._frame_cap

    def frame_cap(track, p, away):
        if not stop_at and float(np.abs(cell.data.qvel[dofs]).max()) > 2.0:
            stop_at.append(float(cell.data.time))  # the carry at speed
        if stop_at and cell.data.time < stop_at[0] + 0.4:
            return 0.0, "limited to 0.00 m/s for hand"
        return capped(track, p, away)

    layer._frame_cap = frame_cap
    update = layer.monitor.update

    def near() -> None:  # the person reported near, so that the layer governs every step
        update()
        layer.monitor.separation_m = min(layer.monitor.separation_m, 0.5)

    layer.monitor.update = near
    if not stop_where:
        layer._stop_where = lambda track, s: None
    cell.watch.append(lambda: trace.append((float(cell.data.time), cell.executor.track.sigma,
                                            float(np.abs(cell.data.qvel[dofs]).max()))))
    cell.executor.governor = layer
    assert cell.world.run(READY, ctx).success  # on again after the 0.4 s stop
    t0 = stop_at[0]
    late = [v for t, s, v in trace if 0.06 <= t - t0 <= 0.3]
    assert trace and len(late) > 100 and all(s == 0.0 for t, s, v in trace if 0.02 < t - t0 < 0.4)
    if stop_where:
        assert max(late) < 0.02
    else:
        assert max(late) > 0.05

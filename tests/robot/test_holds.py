"""hrc_sim.robot.holds: the safety layer's holds predicted from the swept tool and the person."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.human.mocap.capsules import CAPSULES, body_capsules
from hrc_sim.human.mocap.skeleton import ROKOKO21
from hrc_sim.robot.holds import (
    CLEAR_AFTER_S,
    EVADE_RETURN_S,
    EVENT_LAG_S,
    GRID_S,
    HOLD_COST_S,
    STAY_REJOIN_S,
    PhaseClock,
    SafeTimingReward,
    finish_frames,
    program_delay,
    program_end,
    sphere_capsule_gaps,
)
from hrc_sim.work.task import N_ACTIONS, Truth
from hrc_sim.work.timing import TimingReward
from tests.human.mocap.test_capsules import rest_pose

FPS = 100.0


def test_gaps_are_the_sphere_to_segment_distances():
    rng = np.random.default_rng(0)
    spheres = rng.uniform(-1, 1, (6, 2, 4)).astype(np.float32)
    spheres[..., 3] = 0.05
    a = rng.uniform(-1, 1, (7, 3, 3)).astype(np.float32)
    b = a + rng.uniform(-0.3, 0.3, (7, 3, 3)).astype(np.float32)
    r = np.array([0.04, 0.06, 0.1], np.float32)
    want = np.full((6, 7), np.inf)
    for k, s, t, c in np.ndindex(6, 2, 7, 3):
        want[k, t] = min(want[k, t], sphere_segment_gap(spheres[k, s], a[t, c], b[t, c], r[c]))
    assert np.allclose(sphere_capsule_gaps(spheres, a, b, r), want, atol=1e-5)


def test_finish_frames_holds_until_clear_or_the_bound():
    blocked = np.zeros((3, 10), bool)
    blocked[1, 2:5] = True  # sample 1 is held in frames 2, 3 and 4
    f = finish_frames(blocked, bound=50, cost=0.5)
    assert f[0] == 3.0  # started at 0: sample 1 at frame 1, clear; done at 3
    assert f[1] == 7.5  # started at 1: held at sample 1 from frame 2 to 4, on at 5, done at 7
    assert f[5] == 8.0 and f[9] == 12.0  # after the hold, and past the window: unheld
    bounded = finish_frames(blocked, bound=2, cost=0.5)
    assert bounded[1] == 6.5  # the hold ends at its bound (frame 4) instead


def test_finish_frames_lets_a_slowed_sample_take_longer_and_a_hold_go_on_to_its_margin():
    blocked = np.zeros((3, 10), bool)
    rate = np.ones((3, 10))
    rate[1, 1:3] = 0.25  # sample 1 at a quarter of the rate in frames 1 and 2
    f = finish_frames(blocked, bound=50, cost=0.0, rate=rate)
    # started at 0: sample 1 covers 0.25 + 0.25 in frames 1-2, the rest in frame 3 (half of
    # it): it ends at 3.5, sample 2 at 4.5
    assert f[0] == pytest.approx(4.5) and f[3] == pytest.approx(6.0)
    blocked[1, 2] = True  # the hold begins where the stretch is within the yield clearance
    held = np.zeros((3, 10), bool)
    held[1, 2:6] = True  # and goes on while it is within that and the resume margin
    f = finish_frames(blocked, bound=50, cost=0.0, held=held)
    assert f[1] == 8.0 and f[3] == 6.0  # held from 2 to 5; from 3 on it is not held at all


FAR = np.array([4.0, 3.0, 1.0])


def person(n: int, hand_at: np.ndarray | None = None, wrist_up: float = 0.12,
           ) -> tuple[np.ndarray, ...]:
    """``n`` frames of the rest pose far from the robot; ``hand_at``: its left arm reaching down
    from above to that point (wrist ``wrist_up`` above it, the hand's capsule through it)."""
    frames = rest_pose() - rest_pose()[0, 0] + FAR.astype(np.float32)
    if hand_at is not None:
        names = list(ROKOKO21.names)
        for joint, up in (("l_upper_arm", 0.6), ("l_forearm", 0.35), ("l_hand", wrist_up)):
            frames[0, names.index(joint)] = hand_at + np.array([0.0, 0.0, up])
    return body_capsules(np.repeat(frames, n, axis=0))


def sphere_segment_gap(sphere: np.ndarray, a: np.ndarray, b: np.ndarray, r: float) -> float:
    """The gap between a sphere (centre, radius) and the capsule of radius ``r`` on a-b, the
    slow way: the reference of the vectorised gaps."""
    ab = b - a
    u = np.clip(np.dot(sphere[:3] - a, ab) / np.dot(ab, ab), 0, 1)
    return float(np.linalg.norm(sphere[:3] - a - u * ab) - r - sphere[3])


def test_nobody_near_gives_the_timing_rewards_exactly(sweeps):
    timing = TimingReward.default()
    far = person(4000)
    truth = Truth(2, "L", "bubble")
    decisions = np.arange(0.25, 9.9, 0.25)
    for phase in ("box", "bubble", "wrap"):
        got = SafeTimingReward(timing, sweeps).episode_rewards(far, FPS, phase, truth, 0.0,
                                                                 10.0, decisions)
        want = np.array([[timing.reward(phase, truth, a, 10.0 - d) for a in range(N_ACTIONS)]
                         for d in decisions], np.float32)
        assert np.array_equal(got, want), phase


def test_a_hand_where_the_robot_would_wait_holds_its_carry_there_until_it_leaves(sweeps):
    v = "ready_item2_L"
    hover = sweeps[v].spheres[-1, -1, :3]
    # the left hand 0.3 m past the pose, beyond where the carry comes from: within the wait
    # clearance of the pose, beyond the yield clearance of the path; the head, the torso and the
    # right arm beyond both
    a, b, r = person(4000, hover + np.array([0.3, 0.0, 0.0]))
    part = {c.name: float(sphere_capsule_gaps(sweeps[v].spheres[-1:], a[:1, [j]], b[:1, [j]],
                                              r[[j]])[0, 0]) for j, c in enumerate(CAPSULES)}
    cfg = PhaseClock.config
    assert cfg.yield_clearance_m + 0.05 < part["l_hand"] < cfg.wait_clearance_m - 0.2
    assert min(g for k, g in part.items() if not k.startswith("l_")) > cfg.wait_clearance_m
    far = person(4000)
    leave = 6.0
    n = int(leave * FPS)
    a[n:], b[n:] = far[0][n:], far[1][n:]  # the hand leaves at 6 s
    clock = PhaseClock(sweeps, (a, b, r), FPS, (0.0, 30.0))
    last = sweeps[v].last_path.sum() * 0.01  # the carry to the pose it waits at
    assert clock.end(v, 0.0, waits=True) == pytest.approx(leave + last + HOLD_COST_S,
                                                          abs=2 * GRID_S)
    assert clock.end(v, 10.0, waits=True) == pytest.approx(10.0 + clock.nominal(v), abs=1e-9)
    # a ready that does not wait there is not held: the hand is off its path
    assert clock.end(v, 0.0) == pytest.approx(clock.nominal(v), abs=1e-9)
    # what that costs the proactive program (item2_L, the right action) against the reactive
    # one, which starts at the event with the hand gone: nothing if the held ready still ends
    # before the event, its lateness past the event otherwise
    truth = Truth(2, "L", "bubble")
    assert program_delay(clock, "box", truth, 3, 0.25, 8.0) == pytest.approx(0.0, abs=1e-9)
    late = program_delay(clock, "box", truth, 3, 3.0, 6.2)
    assert late == pytest.approx(leave + last + HOLD_COST_S - 6.2, abs=2 * GRID_S)


def test_a_robot_that_backed_away_at_the_event_comes_back_after_the_person_clears_it(sweeps):
    v, truth = "ready_item2_L", Truth(2, "L", "bubble")
    sw = sweeps[v]
    pose, carry = sw.spheres[-1, -1, :3], sw.last_path.sum() * 0.01
    k = len(sw.spheres[::4]) - 1
    back = sw.spheres[(k - 10) * 4, -1, :3]  # where lookahead_s back along the carry takes it

    def clock_with(hand):  # the hand there from 4 s on (the ready ended at 2 s, the event 5 s)
        a, b, r = person(1000, hand)
        far = person(1000)
        a[:400], b[:400] = far[0][:400], far[1][:400]
        return PhaseClock(sweeps, (a, b, r), FPS, (0.0, 9.0))

    assert clock_with(None).rejoin("box", v, 2.0, 5.0) == 0.0  # nobody near: no way back
    # the hand past the pose: backing along the carry gains, so it backed to the carry's start,
    # left the path there and replays the carry once the person is clear
    gains = clock_with(pose + np.array([0.3, 0.0, 0.0]))
    want = CLEAR_AFTER_S["box"] + EVADE_RETURN_S + carry
    assert gains.rejoin("box", v, 2.0, 5.0) == pytest.approx(want, abs=1e-6)
    trace: list = []
    program_end(gains, sweeps, "box", truth, 3, 0.0, 5.0, trace=trace)
    event = 5.0 + EVENT_LAG_S["box"]  # when the referee's robot sees it
    assert trace[0][2] < 5.0 and trace[1][1] == pytest.approx(event + want, abs=1e-6)
    # the hand above the way back: backing would not gain, the arm left its path where it waits
    stays = clock_with(back + np.array([0.0, 0.0, 0.25]))
    assert stays.rejoin("box", v, 2.0, 5.0) == pytest.approx(
        CLEAR_AFTER_S["box"] + EVADE_RETURN_S + STAY_REJOIN_S, abs=1e-6)
    assert stays.rejoin("bubble", v, 2.0, 5.0) < stays.rejoin("box", v, 2.0, 5.0)

"""hrc_sim.robot.contact_forecast: a person walking into a robot that holds still, forecast."""

from __future__ import annotations

import numpy as np

from hrc_sim.robot.contact_forecast import STILL_CONTACT_M, held_gap, paired_gaps, still_gap
from hrc_sim.robot.holds import PhaseClock, SafeTimingReward, program_contact
from hrc_sim.work.task import N_ACTIONS, Truth
from hrc_sim.work.timing import TimingReward
from tests.robot.test_holds import FPS, sphere_segment_gap
from tests.robot.test_holds import person as holds_person

ITEM1_L, LIFT = 1, 5


def person(n: int, hand_at: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """``n`` frames of the rest pose far from the robot; ``hand_at``: its left arm reaching down
    from above onto that point (the hand's capsule, on along the forearm, through it)."""
    return holds_person(n, hand_at, wrist_up=0.08)


def test_paired_gaps_are_each_poses_sphere_to_segment_distance():
    rng = np.random.default_rng(1)
    spheres = rng.uniform(-1, 1, (5, 3, 4)).astype(np.float32)
    spheres[..., 3] = rng.uniform(0.01, 0.1, (5, 3))
    a = rng.uniform(-1, 1, (5, 2, 3)).astype(np.float32)
    b = a + rng.uniform(-0.3, 0.3, (5, 2, 3)).astype(np.float32)
    r = np.array([0.05, 0.12], np.float32)
    want = np.full(5, np.inf)
    for p, s, c in np.ndindex(5, 3, 2):
        want[p] = min(want[p], sphere_segment_gap(spheres[p, s], a[p, c], b[p, c], r[c]))
    assert np.allclose(paired_gaps(spheres, a, b, r), want, atol=1e-5)


def test_the_shipped_sweeps_carry_the_arms_body_every_grid_sample(sweeps):
    for v, s in sweeps.items():
        assert s.body is not None and len(s.body) == (len(s.spheres) + 3) // 4, v
        # the body spheres lie about the tool: the gripper's are within its bounding sphere
        tcp = s.spheres[::4, -1, :3]
        near = np.linalg.norm(s.body[:, :, :3] - tcp[:, None], axis=2).min(axis=1)
        assert near.max() < 0.1, v


def test_nobody_near_forecasts_no_contact(sweeps):
    clock = PhaseClock(sweeps, person(4000), FPS, (0.0, 30.0))
    truth = Truth(1, "L", "bubble")
    for phase in ("box", "bubble", "wrap"):
        for a in range(N_ACTIONS):
            assert not program_contact(clock, phase, truth, a, 1.0, 10.0), (phase, a)


def test_a_hand_that_comes_onto_the_moving_arm_is_a_contact_one_waiting_there_is_not(sweeps):
    v = "ready_item1_L"
    reach = sweeps[v].spheres[120, -1, :3]  # where the TCP is 1.2 s into the ready
    early = PhaseClock(sweeps, person(4000, reach), FPS, (0.0, 30.0))
    # the hand there from the start: the layer holds the arm short of it (the path ahead)
    assert 0.0 < held_gap(early, v, 0.0, 4.0, False) < 0.4  # held near it, not touching
    a, b, r = person(4000, reach)
    far = person(4000)
    n = int(1.2 * FPS)
    a[:n], b[:n] = far[0][:n], far[1][:n]  # the hand comes onto the arm as it gets there
    late = PhaseClock(sweeps, (a, b, r), FPS, (0.0, 30.0))
    assert held_gap(late, v, 0.0, 4.0, False) < 0.0
    truth = Truth(1, "L", "bubble")
    assert program_contact(late, "bubble", truth, ITEM1_L, 0.0, 10.0)
    assert not program_contact(early, "bubble", truth, ITEM1_L, 0.0, 10.0)
    # in the box phase a hold is a contact only where the person reaches 0.03 m into the arm
    # (the referee's robot gets out of the way of one who grazes it)
    assert program_contact(late, "box", truth, ITEM1_L, 0.0, 10.0)
    a, b, r = person(4000, reach + np.array([0.08, 0.0, 0.0]))  # the hand 8 cm to the side
    a[:n], b[:n] = far[0][:n], far[1][:n]
    grazed = PhaseClock(sweeps, (a, b, r), FPS, (0.0, 30.0))
    assert -0.03 < held_gap(grazed, v, 0.0, 4.0, False) < 0.0
    assert program_contact(grazed, "bubble", truth, ITEM1_L, 0.0, 10.0)
    assert not program_contact(grazed, "box", truth, ITEM1_L, 0.0, 10.0)


def test_a_hand_at_the_box_held_up_for_the_event_is_a_contact(sweeps):
    grip = sweeps["lift"].body[-1, 0, :3]  # an arm's sphere where it holds the box up
    clock = PhaseClock(sweeps, person(4000, grip), FPS, (0.0, 30.0))
    lift = sweeps["lift"].duration_s
    assert still_gap(clock, "lift", lift, 10.0) < STILL_CONTACT_M
    truth = Truth(1, "L", "wrap")
    assert program_contact(clock, "bubble", truth, LIFT, 0.0, 10.0)
    # after the event nobody waits with the box up: started at the event, it lifts and goes on
    far = PhaseClock(sweeps, person(4000), FPS, (0.0, 30.0))
    assert not program_contact(far, "bubble", truth, LIFT, 0.0, 10.0)


def test_episode_contacts_are_per_decision_and_action_and_leave_the_rewards_alone(sweeps):
    grip = sweeps["lift"].body[-1, 0, :3]
    capsules = person(3000, grip)
    truth = Truth(1, "L", "wrap")
    decisions = np.array([0.5, 4.0, 9.5])
    model = SafeTimingReward(TimingReward.default(), sweeps)
    alone = SafeTimingReward(TimingReward.default(), sweeps).episode_rewards(
        capsules, FPS, "bubble", truth, 0.0, 10.0, decisions)
    got = model.episode_contacts(capsules, FPS, "bubble", truth, 0.0, 10.0, decisions)
    assert got.shape == (3, N_ACTIONS) and got.dtype == bool
    assert not got[:, 0].any()  # waiting touches nobody
    assert got[0, LIFT] and got[1, LIFT]  # up in time to wait with the box held up
    assert not got[2, LIFT]  # lifted 0.5 s before the event: it is still lifting then
    rewards = model.episode_rewards(capsules, FPS, "bubble", truth, 0.0, 10.0, decisions)
    assert np.array_equal(rewards, alone)

"""Physics mode: the closed-loop referee agrees with the fast timing model (real MuJoCo), with
the safety layer off (the timing model's durations are the skills' with nobody near; the layer
holds the robot for the person, later than the model).

One generated session; its first box phase is played with the right item and with a wrong item,
both committed early (``t_b`` beyond the ready skill) and late (the event comes mid-skill, where
the finish-then-fix form of :class:`hrc_sim.work.timing.TimingReward` departs from the paper's). The
closed-loop world stepped at control rate under the behaviour tree gives the same completion as
the referee's one-go run.
"""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.closed_loop import REACTIVE, ClosedLoopWorld, TreeController
from hrc_sim.envs.data import load_sessions
from hrc_sim.envs.episodes import build_episodes
from hrc_sim.envs.evaluation import session_fluency
from hrc_sim.envs.physics import PhysicsReferee
from hrc_sim.human.mocap import generate_session, write_session
from hrc_sim.work.task import ACTION_NAMES, WAIT, correct_action
from hrc_sim.work.timing import TimingReward

TOL_S = 0.3


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sessions")
    write_session(generate_session(0, 3), folder, 0)
    sessions = load_sessions(data=folder, split="all")
    model = TimingReward.default()
    episodes = build_episodes(sessions, model)
    ep = next(e for e in episodes if e.kind == "box")
    referee = PhysicsReferee(cache_dir=str(tmp_path_factory.mktemp("cache")), safety="off")
    yield sessions[ep.session], ep, model, referee
    referee.close()


def _wrong_item(ep) -> int:
    return ACTION_NAMES.index(f"item{3 - ep.truth.box_type}_{ep.truth.position}")


def test_early_right_item_saves_and_wrong_item_costs(setup):
    session, ep, model, referee = setup
    right = correct_action(ep.kind, ep.truth)
    t_first = model.first_skill_s(ep.kind, ep.truth, right)
    early = [i for i in range(ep.n_decisions) if ep.t_b[i] > t_first + 0.5]
    assert early, "the generated box phase is too short for an early decision"
    i = early[-1]
    good = referee.play(ep, session, i, right)
    bad = referee.play(ep, session, i, _wrong_item(ep))
    assert good["saved_s"] > 2.5  # about T_ready: the pick and carry ran before the box came
    assert bad["saved_s"] < -2.0  # about -T_return: the wrong item goes back first
    assert good["saved_s"] == pytest.approx(ep.rewards[i, right], abs=TOL_S)
    assert bad["saved_s"] == pytest.approx(ep.rewards[i, _wrong_item(ep)], abs=TOL_S)
    assert [a["kind"] for a in bad["activities"]] == ["ready", "wait", "return", "ready",
                                                      "place"]
    assert referee.play(ep, session, i, WAIT)["saved_s"] == 0.0


def test_late_wrong_item_costs_its_unfinished_skill_too(setup):
    session, ep, model, referee = setup
    a = _wrong_item(ep)
    i = ep.n_decisions - 1  # the event comes while the wrong item is still being fetched
    j = 0  # the wrong item waits at hover for the event
    play = referee.play(ep, session, i, a)
    early = referee.play(ep, session, j, a)
    assert ep.t_b[i] < model.first_skill_s(ep.kind, ep.truth, a) < ep.t_b[j]
    assert play["saved_s"] < -(model.cap(ep.kind, ep.truth, a)[1] + 1.0)  # paper form: -t_b
    # the extra cost of acting late is what the model says it is: the unfinished first skill
    # (the difference cancels the per-variant spread of the measured durations)
    assert play["saved_s"] - early["saved_s"] == pytest.approx(
        float(ep.rewards[i, a] - ep.rewards[j, a]), abs=0.1)
    fl = session_fluency([(ep, play)])
    assert fl["reactive"]["H-IDLE"] < fl["policy"]["H-IDLE"] < 1.0
    for m in ("H-IDLE", "R-IDLE", "C-ACT", "F-DEL"):
        assert 0.0 <= fl["policy"][m] <= 1.0


def test_tree_stepped_world_matches_the_referee(setup):
    session, ep, model, referee = setup
    right = correct_action(ep.kind, ep.truth)
    world = ClosedLoopWorld(session.path, skills=referee.skills, cache_dir=referee.cache_dir,
                            safety="off")
    asked = []

    def policy(obs) -> int:  # acts at the third decision
        asked.append(obs["frames"].shape)
        return right if len(asked) == 3 else WAIT

    i0 = 2
    start = float(ep.decision_frames[i0] / session.fps) - 0.2
    world.begin(ep.phase_index, start, controller=TreeController(policy))
    statuses = []
    while not world.done:
        tick = world.step()
        if not statuses or statuses[-1] != tick.node_status:
            statuses.append(tick.node_status)
    assert statuses[:1] == ["INVALID"] and "RUNNING" in statuses and statuses[-1] == "SUCCESS"
    assert asked[0] == (25, session.frames.shape[1], 3)
    tree_run = world.result()
    world.close()
    # the tree committed at decision 2 + 2 (its first tick is the decision after `start`)
    i = int(np.searchsorted(ep.decision_frames / session.fps, tree_run.decision_s - 1e-6))
    play = referee.play(ep, session, i, right)
    assert tree_run.decision_s == pytest.approx(play["decision_s"], abs=1e-6)
    assert tree_run.completion_s == pytest.approx(play["completion_s"], abs=0.05)
    assert world.phases[ep.phase_index]["kind"] == "box" and REACTIVE == "reactive"

"""ScenePlayer started (or rewound) in the middle of a session: the props are where the plan has
them at that time, in particular a box type the person uses a second time.

Session 8 of seed 0 puts box 1 on the table twice (phases 0 and 4); its first box goes back to
the storage when the tape is put back after wrapping, the second one comes to the table at
58.2 s. A player started after that must show box 1 on the table, where the plan put it, with
its sheets in it (before the fix, hand-offs were applied after the put-downs, so it stood in the
storage).
"""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.human.mocap import generate_session, write_session
from hrc_sim.human.playback import ScenePlayer

INDEX, SEED = 8, 0


@pytest.fixture(scope="module")
def late_player(tmp_path_factory):
    out = tmp_path_factory.mktemp("sessions")
    bvh, _ = write_session(generate_session(INDEX, SEED), out, INDEX)
    player = ScenePlayer(bvh, 60.0, 60.2, with_robot=False,
                         cache_dir=tmp_path_factory.mktemp("cache"))
    return player


def test_a_reused_box_stands_where_it_was_put_down_again(late_player):
    p = late_player
    boxes = [ph for ph in p.annotation["phases"] if ph["kind"] == "box"]
    assert [ph["truth"]["box_type"] for ph in boxes[:2]] == [1, 1]
    assert boxes[1]["event_s"] < 60.0
    second = [c for c in p.carries if c.body == "box1"][1]
    assert second.place_s is not None and second.place_s < 60.0
    assert any("box1" in h.bodies and h.time_s < second.place_s for h in p.handoffs)
    pos, _ = p.body_pose("box1")
    np.testing.assert_allclose(pos, second.pos[-1], atol=1e-9)
    storage = p.model.qpos0[p.model.jnt_qposadr[p.model.joint("box1_free").id]:][:3]
    assert np.linalg.norm(pos[:2] - storage[:2]) > 0.5  # not in the storage
    # its sheets lie in it (a sheet placed after the second box came follows that box)
    for c in p.carries:
        if c.kind == "sheet" and c.box == "box1" and second.place_s < c.place_s < 60.0:
            assert p.mode[c.body][0] == "in_box"
            sheet, _ = p.body_pose(c.body)
            assert np.linalg.norm(sheet[:2] - pos[:2]) < 0.05


def test_rewind_is_a_fresh_start(late_player):
    p = late_player
    fresh_qpos = p.data.qpos.copy()
    p.run()
    assert not np.array_equal(p.data.qpos, fresh_qpos)  # the person moved on
    p.rewind(60.0)
    np.testing.assert_array_equal(p.data.qpos, fresh_qpos)
    assert p.events == [] and p.time == pytest.approx(60.0)
    # without the hand-offs (the closed loop's robot holds the packed box) every one counts
    # as done, so none is played later
    p.rewind(60.0, play_handoffs=False)
    np.testing.assert_array_equal(p.data.qpos, fresh_qpos)

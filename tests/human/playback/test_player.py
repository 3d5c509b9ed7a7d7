"""Playback of a generated session in the packaging scene (hrc_sim.human.playback).

One session is generated into a temporary folder and played in three short slices: the first box
phase (pick, carry, place, barcode read), the first sheet (carried with one hand, laid into the
box) and the tape being picked up. The generator's own object tracks (``Session.objects``, which
the files do not hold) are the reference for where the props should be.
"""

from __future__ import annotations

import gc
import json
import tracemalloc

import mujoco
import numpy as np
import pytest

import hrc_sim.human.playback as pb
from hrc_sim.app import playback as playback_cmd
from hrc_sim.cell.layout import DEFAULT_LAYOUT
from hrc_sim.human.humanoid import KEYPOINTS
from hrc_sim.human.mocap import generate_session, load_session, write_session
from hrc_sim.human.playback import PlaybackError, ScenePlayer, suit_keypoints

SEED, INDEX = 3, 0
WRIST_TOL = 0.12  # retargeted wrists are up to ~10 cm off on some frames (known, elsewhere)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """(bvh path, generator Session, cache dir) of one generated session."""
    out = tmp_path_factory.mktemp("sessions")
    s = generate_session(INDEX, SEED)
    bvh, _ = write_session(s, out, INDEX)
    return bvh, s, tmp_path_factory.mktemp("cache")


def _generator_pos(s, name: str, frame: int, body: str) -> np.ndarray:
    """The generator's object position, as the scene body's origin (a box's is at its floor)."""
    pos = s.objects[name][0][frame].copy()
    if body.startswith("box"):
        pos[2] -= DEFAULT_LAYOUT.box_types[int(body[-1]) - 1].size[2] / 2
    return pos


def _human_geoms(model: mujoco.MjModel) -> set[int]:
    """The person's geoms (one mocap body per humanoid body, all under HUMAN_PREFIX)."""
    geoms = {g for g in range(model.ngeom)
             if model.body(int(model.geom_bodyid[g])).name.startswith(pb.HUMAN_PREFIX)}
    assert len(geoms) == 45
    return geoms


def _play(player: ScenePlayer, watch: str, hands: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Run to the end, recording per control step what the tests look at."""
    kp, names = suit_keypoints(player.clip)
    ix = [names.index(k) for k in KEYPOINTS]
    human = _human_geoms(player.model)
    robot = [j for j in range(player.model.njnt) if player.model.joint(j).name.startswith("yumi")
             and player.model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    radr = player.model.jnt_qposadr[robot]
    rec: dict[str, list] = {k: [] for k in ("t", "err", "obj", "hand", "robot", "human_contacts")}
    while player.time < player.stop_s - 1e-9:
        player.step()
        f = int(round(player.time * player.fps))
        h = player.humanoid_keypoints()
        rec["t"].append(player.time)
        rec["err"].append([np.linalg.norm(h[k] - kp[f, i])
                           for k, i in zip(KEYPOINTS, ix, strict=True)])
        rec["obj"].append(player.body_pose(watch)[0])
        rec["hand"].append(np.mean([h[f"{s}_wrist"] for s in hands], axis=0))
        rec["robot"].append(player.data.qpos[radr].copy())
        c = player.data.contact[:player.data.ncon]
        rec["human_contacts"].append(sum(int(g1 in human or g2 in human)
                                         for g1, g2 in zip(c.geom1, c.geom2, strict=True)))
    return {k: np.asarray(v) for k, v in rec.items()}


def _check_clean(player: ScenePlayer, rec: dict[str, np.ndarray]) -> None:
    assert all(w.number == 0 for w in player.data.warning), "MuJoCo warnings"
    assert np.isfinite(player.data.qpos).all() and np.isfinite(player.data.qvel).all()
    assert rec["human_contacts"].sum() == 0
    if player.model.nu:  # YuMi holds its home pose: nothing of the person's reaches it
        assert rec["robot"].shape[1] == 14
        assert np.abs(rec["robot"] - rec["robot"][0]).max() < 2e-3


@pytest.fixture(scope="module")
def box_run(session):
    bvh, s, cache = session
    ann = s.annotation["phases"][0]
    player = ScenePlayer(bvh, 0.0, ann["event_s"] + 0.5, cache_dir=cache)
    carry = next(c for c in player.carries if c.kind == "box")
    return player, carry, _play(player, carry.body, ("l", "r"))


def test_humanoid_follows_the_clip(box_run):
    player, _, rec = box_run
    err = rec["err"]
    wrists = [KEYPOINTS.index(k) for k in ("l_wrist", "r_wrist")]
    others = [i for i in range(len(KEYPOINTS)) if i not in wrists]
    assert err.mean() < 0.03
    assert err[:, others].max() < 0.08
    assert err[:, wrists].max() < WRIST_TOL
    _check_clean(player, rec)


def test_box_is_carried_then_rests_and_is_scanned(box_run, session):
    player, carry, rec = box_run
    _, s, _ = session
    phase = s.annotation["phases"][0]
    truth = phase["truth"]
    assert carry.body == f"box{truth['box_type']}" and carry.place_s == phase["event_s"]
    t, obj, hand = rec["t"], rec["obj"], rec["hand"]
    start = np.array(DEFAULT_LAYOUT.storage_position(truth["box_type"]))
    before = t < carry.pick_s - 1e-9
    assert np.abs(obj[before] - start).max() < 2e-3  # untouched in its storage until grasped
    held = (t > carry.pick_s) & (t < carry.place_s - player.config.place_blend_s)
    offset = obj[held] - hand[held]
    assert np.linalg.norm(obj[held][-1] - obj[held][0]) > 1.0  # really carried somewhere
    # the box keeps its place relative to the humanoid's hands (up to their retarget error)
    assert np.linalg.norm(offset - offset[0], axis=1).max() < WRIST_TOL
    frames = np.round(t[held] * player.fps).astype(int)
    ref = np.array([_generator_pos(s, "box0", f, carry.body) for f in frames])
    assert np.linalg.norm(obj[held] - ref, axis=1).max() < 0.06
    # resting at the annotated position, under physics, half a second after the event
    site = player.data.site(f"pos_{truth['position']}").xpos
    pos, _ = player.body_pose(carry.body)
    assert np.linalg.norm(pos[:2] - site[:2]) < 0.01
    assert abs(pos[2] - DEFAULT_LAYOUT.table_top) < 3e-3
    adr = player.model.jnt_dofadr[player.model.joint(f"{carry.body}_free").id]
    assert np.linalg.norm(player.data.qvel[adr:adr + 3]) < 0.01
    reads = [e for e in player.events if e.kind == "barcode_read"]
    assert len(reads) == 1
    e = reads[0]
    assert (e.body, e.box_type, e.position) == (carry.body, truth["box_type"], truth["position"])
    assert abs(e.time_s - phase["event_s"]) <= 1.0 / player.fps + 1e-9


def test_sheet_follows_the_hand_into_the_box(session, box_run):
    bvh, s, cache = session
    phases = s.annotation["phases"]
    assert phases[1]["kind"] == "bubble"
    carry = next(c for c in box_run[0].carries if c.kind == "sheet")
    player = ScenePlayer(bvh, carry.pick_s - 0.3, carry.place_s + 0.3, with_robot=False,
                         cache_dir=cache)
    box = carry.box
    box_pos, _ = player.body_pose(box)  # put down before this slice began
    site = player.data.site(f"pos_{phases[0]['truth']['position']}").xpos
    assert np.linalg.norm(box_pos[:2] - site[:2]) < 0.01
    rec = _play(player, carry.body, carry.hands)
    t, obj, hand = rec["t"], rec["obj"], rec["hand"]
    held = (t > carry.pick_s) & (t < carry.place_s - player.config.place_blend_s)
    offset = obj[held] - hand[held]
    assert np.linalg.norm(obj[held][-1] - obj[held][0]) > 1.0
    assert np.linalg.norm(offset - offset[0], axis=1).max() < WRIST_TOL
    placed = [e for e in player.events if e.kind == "sheet_placed"]
    assert len(placed) == 1 and placed[0].body == carry.body
    assert abs(placed[0].time_s - phases[1]["event_s"]) <= 1.0 / player.fps + 1e-9
    sheet, _ = player.body_pose(carry.body)
    box_pos, _ = player.body_pose(box)
    inner = np.array(DEFAULT_LAYOUT.box_types[int(box[-1]) - 1].size[:2]) / 2
    assert (np.abs(sheet[:2] - box_pos[:2]) < inner).all()
    assert 0.0 < sheet[2] - box_pos[2] < 0.02
    assert not [e for e in player.events if e.kind == "barcode_read"]  # read before the slice
    _check_clean(player, rec)


def test_tape_is_picked_up_with_the_hand(session, monkeypatch, capsys):
    bvh, s, cache = session
    wrap = next(ph for ph in s.annotation["phases"] if ph["kind"] == "wrap")
    start, stop = wrap["event_s"] - 0.6, wrap["event_s"] + 0.9
    player = ScenePlayer(bvh, start, stop, cache_dir=cache)
    carry = next(c for c in player.carries if c.kind == "tape")
    rec = _play(player, "tape", carry.hands)
    t, obj, hand = rec["t"], rec["obj"], rec["hand"]
    rest = np.array(DEFAULT_LAYOUT.tape_position())
    assert np.abs(obj[t < carry.pick_s - 1e-9][:, :2] - rest[:2]).max() < 2e-3
    held = t > carry.pick_s
    offset = obj[held] - hand[held]
    assert np.linalg.norm(offset - offset[0], axis=1).max() < WRIST_TOL
    assert obj[-1][2] - obj[0][2] > 0.1  # lifted off its table
    picked = [e for e in player.events if e.kind == "tape_picked"]
    assert len(picked) == 1
    assert abs(picked[0].time_s - wrap["event_s"]) < 0.25
    frames = np.round(t[held] * player.fps).astype(int)
    ref = np.array([_generator_pos(s, "tape", f, "tape") for f in frames])
    assert np.linalg.norm(obj[held] - ref, axis=1).max() < 0.06
    _check_clean(player, rec)

    # the CLI replays the same slice from the cache and prints the event beside the annotation
    monkeypatch.setenv("HRC_SIM_CACHE", str(cache))
    monkeypatch.setattr("hrc_sim.human.playback.motion.retarget", _no_retarget)
    assert playback_cmd.main([str(bvh), "--start", str(start), "--seconds", f"{stop - start}"]) == 0
    out = capsys.readouterr().out
    assert "tape_picked" in out and f"annotated {wrap['event_s']:.3f} s" in out


def _no_retarget(*_args, **_kw):
    raise AssertionError("retargeted again instead of using the cache")


def test_retarget_cache_is_keyed_by_content(session, tmp_path, monkeypatch):
    bvh, _, _ = session
    player = ScenePlayer(bvh, 0.0, 0.3, with_robot=False, cache_dir=tmp_path)
    files = list((tmp_path / "retarget").glob("*.npz"))
    assert len(files) == 1 and not list((tmp_path / "retarget").glob("*.tmp*"))
    monkeypatch.setattr("hrc_sim.human.playback.motion.retarget", _no_retarget)
    again = ScenePlayer(bvh, 0.0, 0.3, with_robot=False, cache_dir=tmp_path)
    np.testing.assert_array_equal(again.human.qpos, player.human.qpos)
    # the same content under another name hits the same cache entry
    copy = tmp_path / "copy" / bvh.name
    copy.parent.mkdir()
    copy.write_bytes(bvh.read_bytes())
    copy.with_suffix(".json").write_text(bvh.with_suffix(".json").read_text())
    ScenePlayer(copy, 0.0, 0.3, with_robot=False, cache_dir=tmp_path)


def test_a_built_scene_keeps_only_the_motion_it_plays(session):
    """What a built scene holds per frame is the retargeted qpos and the pose cache, not the
    clip's rotations or the retargeting's errors and targets (a physics referee keeps a few
    worlds of sessions of different lengths: benchmarks/speed/soak.py's memory swung with them)."""
    bvh, _, cache = session
    ScenePlayer(bvh, cache_dir=cache, with_robot=False)  # the whole clip retargeted and cached
    gc.collect()
    tracemalloc.start()
    try:
        player = ScenePlayer(bvh, cache_dir=cache, with_robot=False)
        gc.collect()
        kept = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    h = player.human
    motion = h.qpos.nbytes + h._frame_pos.nbytes + h._frame_quat.nbytes
    clip, _ = load_session(bvh)
    assert player.n_frames == clip.n_frames == len(h.qpos) > 1000
    dropped = clip.rotations.nbytes  # the largest array of the session, 1.5 KiB per frame
    # the motion, plus less than a third of the rotations (scene bookkeeping, carries): keeping
    # the rotations, or the errors and targets (~0.6 KiB per frame), would exceed it
    assert motion <= kept < motion + dropped / 3, (kept, motion, dropped)
    # the clip is read again on first use, the same as loaded
    assert player._clip is None
    np.testing.assert_array_equal(player.clip.rotations, clip.rotations)
    np.testing.assert_array_equal(player.clip.root_pos, clip.root_pos)


def test_bad_sessions_are_refused(session, tmp_path):
    bvh, s, cache = session
    with pytest.raises(PlaybackError, match="bad range"):
        ScenePlayer(bvh, 5.0, 4.0, cache_dir=cache)
    # an annotation naming the other box type: the hands never go to that box
    ann = json.loads(bvh.with_suffix(".json").read_text())
    ann["phases"][0]["truth"]["box_type"] = 3 - ann["phases"][0]["truth"]["box_type"]
    other = tmp_path / bvh.name
    other.write_bytes(bvh.read_bytes())
    other.with_suffix(".json").write_text(json.dumps(ann))
    with pytest.raises(PlaybackError, match=r"phase 0: the hands never reach box\d"):
        ScenePlayer(other, 0.0, 1.0, cache_dir=cache)

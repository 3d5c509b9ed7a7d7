"""Synthetic packaging sessions: determinism, annotations that agree with the motion, gait
realism bounds, the data-set cache and session loading."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.cell.layout import DEFAULT_LAYOUT as LAYOUT
from hrc_sim.human.mocap import (
    KEYPOINTS,
    ROKOKO21,
    MocapError,
    generate_session,
    generate_sessions,
    keypoints,
    load_session,
    mapping_for,
    partners_for_split,
    write_session,
)
from hrc_sim.human.mocap.metrics import foot_skate, walking_bouts
from hrc_sim.human.mocap.partners import PARTNERS, partner
from hrc_sim.human.mocap.rotations import rot_z
from hrc_sim.human.mocap.session import PALM, TAPE_GRIP

N = ROKOKO21.index


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> list[tuple[object, Path]]:
    """Sessions 0..3 of seed 7, generated in memory and written to disk."""
    out = tmp_path_factory.mktemp("sessions")
    sessions = []
    for i in range(4):
        s = generate_session(i, seed=7)
        bvh, _ = write_session(s, out, i)
        sessions.append((s, bvh))
    return sessions


def test_determinism_by_seed(tmp_path: Path) -> None:
    a = generate_sessions(2, 11, tmp_path / "a", workers=1)
    b = generate_sessions(2, 11, tmp_path / "b", workers=1)
    for pa, pb in zip(a, b, strict=True):
        assert pa.read_bytes() == pb.read_bytes()
        assert pa.with_suffix(".json").read_bytes() == pb.with_suffix(".json").read_bytes()
    c = generate_session(0, seed=12)
    assert c.clip.n_frames != generate_session(0, seed=11).clip.n_frames or not np.allclose(
        c.clip.root_pos[:100], generate_session(0, seed=11).clip.root_pos[:100])


def test_annotation_schema_and_task_logic(written: list) -> None:
    kinds_seen = set()
    for _s, bvh in written:
        clip, ann = load_session(bvh)
        assert ann == json.loads(bvh.with_suffix(".json").read_text())
        assert set(ann) == {"schema", "fps", "partner", "seed", "phases"}
        assert ann["schema"] == 1 and ann["fps"] == 100 and ann["seed"] == 7
        assert clip.fps == pytest.approx(100.0)
        phases = ann["phases"]
        assert phases[0]["kind"] == "box" and phases[0]["start_s"] == 0.0
        assert phases[-1]["kind"] == "wrap"
        for i, ph in enumerate(phases):
            kinds_seen.add(ph["kind"])
            assert ph["end_s"] == ph["event_s"] > ph["start_s"]
            if i:
                assert ph["start_s"] == phases[i - 1]["event_s"]
                prev = phases[i - 1]["kind"]
                assert ph["kind"] != "box" or prev == "wrap"  # a new box only after a wrap
            nxt = phases[i + 1]["kind"] if i + 1 < len(phases) else None
            if ph["kind"] == "wrap":
                assert ph["truth"]["next"] == "wrap"
            else:
                assert ph["truth"]["next"] == nxt
            box = max(j for j in range(i + 1) if phases[j]["kind"] == "box")
            assert ph["truth"]["box_type"] == phases[box]["truth"]["box_type"]
            assert ph["truth"]["position"] == phases[box]["truth"]["position"]
        assert phases[-1]["event_s"] < clip.duration_s
    assert kinds_seen == {"box", "bubble", "wrap"}


def _grip_gap(wrist: np.ndarray, centre: np.ndarray, yaw: float, size: tuple) -> np.ndarray:
    """Wrist position in the box frame minus the expected side grip (per hand, l then r)."""
    local = (rot_z(-yaw) @ (wrist - centre).T).T
    expected = np.array([[0.0, size[1] / 2 + PALM, 0.02], [0.0, -(size[1] / 2 + PALM), 0.02]])
    # the person may face the box from either side (box yaw 0 or pi): compare both labelings
    return np.minimum(np.abs(local - expected).max(), np.abs(local - expected[::-1]).max())


def test_events_agree_with_motion(written: list) -> None:
    """At each event the props and hands are where the annotation says (read back from BVH)."""
    for s, bvh in written:
        clip, ann = load_session(bvh)
        pos = clip.positions()
        boxes = [o for o in s.objects if o.startswith("box")]
        box_i = -1
        for ph in ann["phases"]:
            f = int(round(ph["event_s"] * ann["fps"]))
            t = ph["truth"]
            size = LAYOUT.box_types[t["box_type"] - 1].size
            resting = np.array(LAYOUT.box_position(t["position"])) + [0, 0, size[2] / 2]
            wrists = pos[f, [N("l_hand"), N("r_hand")]]
            if ph["kind"] == "box":
                box_i += 1
                centre, yaw = s.objects[boxes[box_i]][0][f], s.objects[boxes[box_i]][1][f]
                assert np.abs(centre - resting).max() < 1e-9  # resting on the table at L/R
                assert _grip_gap(wrists, centre, yaw, size) < 0.03  # both hands on its sides
                # just before the event the box was still moving down onto the table
                assert s.objects[boxes[box_i]][0][f - 20][2] > resting[2] + 0.002
            elif ph["kind"] == "bubble":
                hand = pos[f, N(f"{partner(ann['partner']).dominant}_hand")]
                assert np.all(np.abs(hand[:2] - resting[:2]) < np.array(size[:2]) / 2)
                assert hand[2] < resting[2] + size[2] / 2  # the hand is down inside the box
            else:
                grip = np.array(LAYOUT.tape_position()) + [0, 0, 0.025] + TAPE_GRIP
                assert np.linalg.norm(wrists - grip, axis=1).min() < 0.03


def test_hands_on_box_while_carried(written: list) -> None:
    for s, _ in written:
        pos = s.clip.positions()
        for name, (centre, yaw) in s.objects.items():
            if not name.startswith("box"):
                continue
            moving = np.linalg.norm(np.diff(centre, axis=0), axis=1) > 1e-5
            frames = np.flatnonzero(moving)
            assert len(frames) > 100
            size = min(LAYOUT.box_types, key=lambda b: abs(b.size[2] / 2 - (
                centre[0, 2] - LAYOUT.storage_height))).size
            worst = max(_grip_gap(pos[f, [N("l_hand"), N("r_hand")]], centre[f], yaw[f], size)
                        for f in frames[::5])
            assert worst < 0.03, (name, worst)


def test_gait_realism(written: list) -> None:
    bouts = []
    for _s, bvh in written:
        clip, _ = load_session(bvh)
        kp = keypoints(clip, mapping_for(clip.skeleton))
        skate = foot_skate(kp, clip.fps)
        # v2 (the default) lets the planted forefoot creep as real feet do (2.6-2.9 cm/s here;
        # v1's feet stood still, 0.5-0.75 cm/s, a tell of synthetic data) but never skates
        assert 0.015 < skate["mean"] < 0.05, skate
        assert 0.5 < skate["contact_share"] < 0.95
        bouts += walking_bouts(kp, clip.fps)
        feet = kp[:, [KEYPOINTS.index(j) for j in ("l_toe", "r_toe")], 2]
        assert feet.min() > -0.005  # never below the floor
        # constant bone lengths, equal to the partner's skeleton
        child, parent = np.array(clip.skeleton.edges).T
        lengths = np.linalg.norm(clip.positions()[:, child] - clip.positions()[:, parent], axis=2)
        assert np.ptp(lengths, axis=0).max() < 1e-6
        # no teleporting joints: at most 7 m/s anywhere
        v = np.linalg.norm(np.diff(clip.positions(), axis=0), axis=2) * clip.fps
        assert v.max() < 7.0
    bouts = np.array(bouts)
    assert len(bouts) >= 20
    assert 0.8 <= np.median(bouts) <= 1.6
    assert np.mean((bouts >= 0.8) & (bouts <= 1.6)) >= 0.9
    assert bouts.max() <= 1.6


def test_reaches_arrive_at_object_heights(written: list) -> None:
    """Picking from storage at 0.45 m: both wrists get down to the box's mid height."""
    for s, _ in written:
        pos = s.clip.positions()
        box = s.objects["box0"][0]
        lift = int(np.flatnonzero(np.linalg.norm(np.diff(box, axis=0), axis=1) > 1e-5)[0])
        wrist_z = pos[lift, [N("l_hand"), N("r_hand")], 2]
        assert np.abs(wrist_z - (box[0, 2] + 0.02)).max() < 0.03


def test_partners_and_split() -> None:
    ids = [p.pid for p in PARTNERS]
    assert len(set(ids)) >= 6
    train, test = set(partners_for_split("train")), set(partners_for_split("test"))
    assert not train & test and train | test == set(ids)
    speeds = {p.speed for p in PARTNERS}
    assert len(speeds) == len(PARTNERS)
    assert generate_session(6, 0).annotation["partner"] == "p6"


@pytest.mark.parametrize("edit, problem", [
    (lambda a: a.update(schema=2), "schema 2"),
    (lambda a: a.pop("partner"), "keys"),
    (lambda a: a["phases"][1].update(start_s=0.5), "is not the previous event"),
    (lambda a: a["phases"][0].update(event_s=a["phases"][0]["start_s"]), "start_s < event_s"),
    (lambda a: a["phases"][-1].update(event_s=1e4, end_s=1e4), "after the clip's end"),
    (lambda a: a["phases"][0]["truth"].update(position="M"), "bad truth"),
    (lambda a: a["phases"][0].update(kind="lunch"), "unknown kind"),
])
def test_bad_annotation(written: list, tmp_path: Path, edit, problem: str) -> None:
    _, bvh = written[0]
    ann = json.loads(bvh.with_suffix(".json").read_text())
    edit(ann)
    target = tmp_path / "session_0000.bvh"
    target.write_bytes(bvh.read_bytes())
    target.with_suffix(".json").write_text(json.dumps(ann, indent=1))
    with pytest.raises(MocapError) as info:
        load_session(target)
    msg = str(info.value)
    assert msg.startswith(f"{target.with_suffix('.json')}:") and problem in msg, msg
    assert "\n" not in msg


def test_invalid_json_line(written: list, tmp_path: Path) -> None:
    _, bvh = written[0]
    target = tmp_path / "s.bvh"
    target.write_bytes(bvh.read_bytes())
    target.with_suffix(".json").write_text('{\n "schema": 1,\n "fps": ,\n}')
    with pytest.raises(MocapError, match=r"s\.json:3: invalid JSON"):
        load_session(target)

"""A lab's own recordings as sessions (issue 17 §2): any rig through the one rig table,
``python -m hrc_sim.mocap annotate``, and the env reading the annotated folder.

End to end where the truth is known: generated sessions re-exported under another rig, rest
pose, frame rate and room frame (:func:`hrc_sim.human.mocap.export.reexport`), their annotations
dropped, annotated again. Three sessions here; 20 in ``benchmarks/studies/annotate_accuracy.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.envs.data import load_sessions
from hrc_sim.human.mocap import ROKOKO21, Clip, Skeleton, generate_session, read_bvh, write_bvh
from hrc_sim.human.mocap.annotate import annotate
from hrc_sim.human.mocap.export import reexport
from hrc_sim.human.mocap.rigs import RIGS, match_rig
from hrc_sim.human.mocap.skeleton import MocapError
from hrc_sim.human.mocap.suit import Placement, resample, suit_frames

RIG = {r.key: r for r in RIGS}
CASES = [  # session index, rig, namespace prefix, frame rate, placement
    (1, "mixamo", "mixamorig:", 60.0, Placement((2.1, -1.4), 217.0)),
    (3, "xsens_mvn", "", 120.0, Placement((-0.8, 2.6), 73.0)),
    (4, "perception_neuron", "", 50.0, Placement((1.0, 1.0), 305.0)),
]


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> list[tuple[Path, dict, Placement, np.ndarray]]:
    """The three sessions, re-exported into one folder, without annotations."""
    out = tmp_path_factory.mktemp("recordings")
    recs = []
    for i, key, prefix, fps, place in CASES:
        s = generate_session(i)
        path = out / f"rec_{i}.bvh"
        write_bvh(reexport(s.clip, RIG[key], fps, place, seed=i, prefix=prefix), path)
        recs.append((path, s.annotation, place, s.clip.positions()))
    return recs


def test_reexported_recording_maps_back_onto_the_suit_joints(recordings) -> None:
    for path, _, place, truth in recordings:
        clip = read_bvh(path)
        assert clip.skeleton.names != ROKOKO21.names
        frames = resample(place.apply(suit_frames(clip)), clip.fps)
        n = min(len(frames), len(truth))
        err = np.linalg.norm(frames[:n] - truth[:n], axis=-1)
        # the rest pose and the renaming are exact; only the resampling costs (cm on fast moves)
        assert np.median(err) < 1e-3 and err.max() < 0.05, (path.name, err.max())


def test_annotate_gives_the_generators_phases_and_events(recordings) -> None:
    for path, truth, place, _ in recordings:
        ann = annotate(path, partner=truth["partner"])
        got = [(p["kind"], p["truth"]) for p in ann["phases"]]
        assert got == [(p["kind"], p["truth"]) for p in truth["phases"]], path.name
        err = [abs(a["event_s"] - b["event_s"]) for a, b in zip(truth["phases"], ann["phases"],
                                                                 strict=True)]
        assert max(err) <= 0.1, (path.name, err)
        est = Placement.from_dict(ann["placement"])
        probe = place.inverse().apply(np.array([[0.6, 0.0, 0.0]]))
        assert np.linalg.norm(est.apply(probe)[0, :2] - [0.6, 0.0]) < 0.08
        assert abs((est.heading_deg - place.heading_deg + 180) % 360 - 180) < 2.5


def test_given_placement_and_csv_events(recordings, tmp_path: Path) -> None:
    path, truth, place, _ = recordings[0]
    rows = ["kind,event_s,box_type,position"]
    for p in truth["phases"]:
        extra = "," if p["kind"] == "box" else ""  # box rows: type and position from motion
        rows.append(f"{p['kind']},{p['event_s']}{extra}")
    csv_path = tmp_path / "events.csv"
    csv_path.write_text("\n".join(rows) + "\n")
    ann = annotate(path, csv_path, placement=place, partner="lab01")
    assert ann["phases"] == truth["phases"]
    assert ann["partner"] == "lab01"
    assert ann["placement"]["heading_deg"] == pytest.approx(place.heading_deg, abs=1e-3)


def test_annotated_folder_loads_as_sessions_of_the_env(recordings, tmp_path: Path) -> None:
    for path, truth, _, _ in recordings:
        ann = annotate(path, partner=truth["partner"])
        (tmp_path / path.name).write_bytes(path.read_bytes())
        (tmp_path / path.with_suffix(".json").name).write_text(json.dumps(ann))
    sessions = load_sessions(tmp_path, split="all")
    assert [s.name for s in sessions] == [p.stem for p, *_ in recordings]
    for s, (_, _, _, truth) in zip(sessions, recordings, strict=True):
        assert s.fps == 100.0 and s.frames.shape[1:] == (21, 3)
        n = min(len(s.frames), len(truth))
        # in the cell within the estimated placement's error (a few cm, a degree)
        assert np.median(np.linalg.norm(s.frames[:n] - truth[:n], axis=-1)) < 0.08


def test_cli_annotate_writes_the_annotation_and_fails_in_one_line(recordings, tmp_path) -> None:
    path, truth, _, _ = recordings[1]
    out = tmp_path / "rec.json"
    cmd = [sys.executable, "-m", "hrc_sim.mocap", "annotate", str(path), "--partner", "p9",
           "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    ann = json.loads(out.read_text())
    assert [p["kind"] for p in ann["phases"]] == [p["kind"] for p in truth["phases"]]
    bad = tmp_path / "bad.csv"
    bad.write_text("kind,event_s\nbox,abc\n")
    out2 = tmp_path / "rec2.json"
    proc = subprocess.run(cmd[:-1] + [str(out2), "--events", str(bad)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0
    assert f"{bad}:2: event_s 'abc' is not a number" in proc.stderr
    assert not out2.exists()


def _sides(*parts: str, left: str = "Left", right: str = "Right") -> list[str]:
    return [f"{side}{p}" for side in (left, right) for p in parts]


VOCABULARIES = {  # the exporters' joint names, as their BVH files spell them
    "mixamo": ["mixamorig:" + n for n in ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head",
               "HeadTop_End"] + _sides("Shoulder", "Arm", "ForeArm", "Hand", "HandIndex1",
                                       "UpLeg", "Leg", "Foot", "ToeBase", "Toe_End")],
    "rokoko_newton": ["Hips", "Spine1", "Spine2", "Spine3", "Spine4", "Neck", "Head"]
    + _sides("Shoulder", "Arm", "ForeArm", "Hand", "Thigh", "Shin", "Foot", "Toe", "ToeTip"),
    "xsens_mvn": ["Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head"]
    + _sides("Shoulder", "UpperArm", "Forearm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toe"),
    "perception_neuron": ["Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Head"]
    + _sides("UpLeg", "Leg", "Foot", "Shoulder", "Arm", "ForeArm", "Hand", "HandThumb1"),
    "cmu_motionbuilder": ["Hips", "LHipJoint", "Spine", "Spine1", "Neck", "Neck1", "Head"]
    + _sides("UpLeg", "Leg", "Foot", "ToeBase", "Shoulder", "Arm", "ForeArm", "Hand"),
}


@pytest.mark.parametrize("key", sorted(VOCABULARIES))
def test_rig_vocabularies(key: str) -> None:
    """Each exporter's own joint names (Xsens' ``Forearm`` in its case) find their rig."""
    rig, have = match_rig(VOCABULARIES[key])
    assert rig.key == key
    assert set(have.values()) <= set(VOCABULARIES[key])


def test_unknown_rig_is_one_line_naming_the_joints_it_could_not_map(tmp_path: Path) -> None:
    names = list(ROKOKO21.names)
    names[names.index("l_hand")] = "l_wrist_marker"
    sk = Skeleton(tuple(names), ROKOKO21.parents, ROKOKO21.offsets)
    path = tmp_path / "odd.bvh"
    write_bvh(Clip(sk, 100.0, np.full((5, 3), 0.95), np.broadcast_to(np.eye(3), (5, 21, 3, 3))),
              path)
    with pytest.raises(MocapError) as info:
        suit_frames(read_bvh(path))
    msg = str(info.value)
    assert "\n" not in msg and str(path) in msg
    assert "no joint for l_hand" in msg and "closest rig: ROKOKO21" in msg


def test_cli_bad_inputs_fail_in_one_line(recordings, tmp_path: Path) -> None:
    path = recordings[0][0]
    odd = tmp_path / "odd.bvh"
    names = [("torso" if n == "spine" else n) for n in ROKOKO21.names]
    write_bvh(Clip(Skeleton(tuple(names), ROKOKO21.parents, ROKOKO21.offsets), 100.0,
                   np.full((5, 3), 0.95), np.broadcast_to(np.eye(3), (5, 21, 3, 3))), odd)
    layout = tmp_path / "cell.json"
    layout.write_text('{"table_hight": 0.8}')
    cases = [
        ([str(tmp_path / "none.bvh")], "none.bvh:0: cannot read"),
        ([str(odd)], "odd.bvh: unknown rig: no joint for spine"),
        ([str(path), "--layout", str(layout)], "unknown layout field(s) ['table_hight']"),
        ([str(path), "--offset", "1", "2"], "--offset and --heading go together"),
    ]
    for args, message in cases:
        out = tmp_path / "out.json"
        proc = subprocess.run([sys.executable, "-m", "hrc_sim.mocap", "annotate", *args,
                               "--out", str(out)], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, (args, proc.stderr)
        assert message in proc.stderr and not out.exists(), (args, proc.stderr)
        assert proc.stderr.strip().count("\n") == 0 or "usage:" in proc.stderr, proc.stderr

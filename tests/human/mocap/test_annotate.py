"""hrc_sim.human.mocap.annotate: a lab's recordings annotated again, checked against the task
model before use.

The annotator recovers the generator's phases and events on re-exported recordings (conftest.py);
the task model's phase order (:func:`hrc_sim.work.task.phase_order_problem`); the second hand at
the tape roll is no tape put back; ``python -m hrc_sim.mocap annotate`` writes the annotation and
refuses in one line an annotation that breaks the order or that the hands cannot play; a
``--data`` folder refuses an annotation out of order when the env loads it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.envs.data import load_sessions
from hrc_sim.human.mocap import ROKOKO21, Clip, Skeleton, generate_session, write_bvh
from hrc_sim.human.mocap import annotate as A
from hrc_sim.human.mocap.annotate import annotate
from hrc_sim.human.mocap.skeleton import MocapError
from hrc_sim.human.mocap.stations import Rest
from hrc_sim.human.mocap.suit import Placement
from hrc_sim.work.task import phase_order_problem

ROOT = Path(__file__).resolve().parents[3]


def test_phase_order_follows_the_task_model() -> None:
    assert phase_order_problem(["box", "bubble", "bubble", "wrap", "box", "wrap"]) is None
    assert phase_order_problem(["box", "bubble"]) is None  # a recording may stop early
    assert phase_order_problem(["box", "wrap", "wrap"])[0] == 2
    assert "wrap after wrap" in phase_order_problem(["box", "wrap", "wrap"])[1]
    assert phase_order_problem(["box", "box"])[0] == 1
    assert phase_order_problem(["wrap", "box"])[0] == 0
    assert phase_order_problem(["box", "wrap"], ["wrap", "wrap"]) is None
    assert phase_order_problem(["box", "bubble", "wrap"], ["wrap", "wrap", "wrap"])[0] == 0


def test_the_other_hand_at_the_roll_is_no_put_back(monkeypatch) -> None:
    """The rests of seed 11 session 13: the left hand takes the tape while the right one rests
    at the roll too; only the later rest is the tape put back (it was a second wrap)."""
    by_name = {st.name: st for st in A.stations(A.DEFAULT_LAYOUT)}
    rests = [(455, 485, "lr", "storage2"), (1035, 1073, "lr", "L"), (1743, 1814, "l", "tape"),
             (1787, 1812, "r", "tape"), (2931, 2938, "r", "tape")]
    monkeypatch.setattr(A, "station_rests", lambda *_: [
        (Rest(a, b, h, np.zeros(3)), by_name[s]) for a, b, h, s in rests])
    events = A.detect_events(np.zeros((3000, 21, 3)), 100.0)
    assert [e.kind for e in events] == ["box", "wrap"]
    assert events[1].time_s == pytest.approx(18.13 - A.DEPARTURE_LEAD_S)


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> tuple[Path, dict]:
    """Generated session 13 of seed 11 (box, wrap; partner p5), whose annotation the annotator
    recovered with an extra wrap 11 s after the real one."""
    s = generate_session(13, 11)
    path = tmp_path_factory.mktemp("rec") / "rec.bvh"
    write_bvh(s.clip, path)
    return path, s.annotation


def test_annotator_recovers_the_phases_without_an_extra_wrap(session) -> None:
    path, truth = session
    ann = A.annotate(path, partner=truth["partner"])
    assert [p["kind"] for p in ann["phases"]] == [p["kind"] for p in truth["phases"]]


def _annotate(path: Path, csv: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hrc_sim.mocap", "annotate", str(path),
                           "--events", str(csv), "--out", str(out)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)


def test_cli_refuses_an_annotation_the_task_model_forbids(session, tmp_path) -> None:
    path, truth = session
    box, wrap = (p["event_s"] for p in truth["phases"])
    cases = {  # CSV -> what the one line says
        f"kind,event_s\nbox,{box}\nwrap,{wrap}\nwrap,{wrap + 11}\n":
            ("phase 2 (wrap at", "wrap after wrap"),
        f"kind,event_s,box_type,position\nbox,{box},{3 - truth['phases'][0]['truth']['box_type']}"
        f",L\nwrap,{wrap}\n": ("phase 0: the hands never reach box", "in its storage"),
    }
    for text, needles in cases.items():
        csv, out = tmp_path / "events.csv", tmp_path / "rec.json"
        csv.write_text(text)
        proc = _annotate(path, csv, out)
        err = proc.stderr.strip()
        assert proc.returncode == 2 and "\n" not in err and err.startswith("error:"), err
        assert all(n in err for n in needles) and not out.exists(), err
    csv.write_text(f"kind,event_s\nbox,{box}\nwrap,{wrap}\n")
    proc = _annotate(path, csv, out)
    assert proc.returncode == 0, proc.stderr
    assert [p["kind"] for p in json.loads(out.read_text())["phases"]] == ["box", "wrap"]


def test_a_data_folder_refuses_an_annotation_out_of_order(session, tmp_path) -> None:
    path, truth = session
    folder = tmp_path / "data"
    folder.mkdir()
    (folder / "rec.bvh").write_bytes(path.read_bytes())
    ann = json.loads(json.dumps(truth))
    last = ann["phases"][-1]
    ann["phases"].append({**last, "start_s": last["event_s"], "event_s": last["event_s"] + 5,
                          "end_s": last["event_s"] + 5})
    js = folder / "rec.json"
    js.write_text(json.dumps(ann, indent=1))
    with pytest.raises(MocapError) as info:
        load_sessions(data=folder, split="all")
    msg = str(info.value)
    assert msg.startswith(f"{js}:") and "phase 2 (wrap): wrap after wrap" in msg, msg
    assert "\n" not in msg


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

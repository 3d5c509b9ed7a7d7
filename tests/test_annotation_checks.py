"""Every annotation is checked against the task model before it is used (issue 31 §1).

The task model's phase order (:func:`hrc_sim.work.task.phase_order_problem`), the annotator that no
longer takes the second hand at the tape roll for the tape put back (which invented a wrap ->
wrap), ``python -m hrc_sim.mocap annotate`` refusing in one line an annotation that breaks the
order or that the hands cannot play (playback's carry plan), and a ``--data`` folder refusing an
annotation out of order when the env loads it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.envs.data import load_sessions
from hrc_sim.human.mocap import annotate as A
from hrc_sim.human.mocap import generate_session, write_bvh
from hrc_sim.human.mocap.skeleton import MocapError
from hrc_sim.human.mocap.stations import Rest
from hrc_sim.work.task import phase_order_problem

ROOT = Path(__file__).resolve().parents[1]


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

"""A recording's session annotation, from its motion in the cell or from a CSV of event times.

``python -m hrc_sim.mocap annotate REC.bvh [--events EVENTS.csv] ... --out REC.json`` writes the
annotation the generator writes plus a ``placement`` entry (the recording's room frame in the
cell), which the session loader applies. How events are found in the motion (the hand rests of
:mod:`hrc_sim.human.mocap.stations`) and the CSV's format: docs/design.md §8.
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.human.mocap.bvh import read_bvh
from hrc_sim.human.mocap.skeleton import MocapError
from hrc_sim.human.mocap.stations import Rest, Station, estimate_placement, find_rests, stations
from hrc_sim.human.mocap.suit import SUIT_FPS, Placement, resample, suit_frames
from hrc_sim.work.task import phase_order_problem

ARRIVAL_LAG_S = 0.03
"""A rest starts when the wrist slows below 0.04 m/s, about two frames before it stops."""
DEPARTURE_LEAD_S = 0.03
STATION_RADIUS_M = 0.12
"""A rest belongs to a station within this distance (horizontal), and 0.15 m in height."""
STATION_DZ_M = 0.15
MERGE_GAP_S = 0.5
SCHEMA = 1


@dataclass(frozen=True)
class Event:
    """One detected (or given) event: kind, time (s), box type and position of its box."""

    kind: str
    time_s: float
    box_type: int
    position: str


def _station_of(rest: Rest, sts: list[Station]) -> Station | None:
    for st in sts:
        if st.two_handed != (rest.hands == "lr"):
            continue
        d = rest.point - st.point
        if np.hypot(d[0], d[1]) < STATION_RADIUS_M and abs(d[2]) < STATION_DZ_M:
            return st
    return None


def station_rests(frames: np.ndarray, fps: float, layout: Layout = DEFAULT_LAYOUT
                  ) -> list[tuple[Rest, Station]]:
    """The hand rests at a station, in time order; rests of the same hands at the same station
    less than :data:`MERGE_GAP_S` apart are one rest (a hand's speed hovering at the
    threshold splits it)."""
    sts = stations(layout)
    out: list[tuple[Rest, Station]] = []
    gap = MERGE_GAP_S * fps
    for rest in find_rests(frames, fps):
        st = _station_of(rest, sts)
        if st is None:
            continue
        same = [i for i, (r, s) in enumerate(out) if s is st and r.hands == rest.hands
                and rest.start - r.stop < gap]
        if same:
            r, _ = out[same[-1]]
            out[same[-1]] = (Rest(r.start, max(r.stop, rest.stop), r.hands, r.point), st)
        else:
            out.append((rest, st))
    return sorted(out, key=lambda rs: rs[0].start)


def detect_events(frames: np.ndarray, fps: float, layout: Layout = DEFAULT_LAYOUT
                  ) -> list[Event]:
    """The session's events from suit frames in the cell (docs/design.md §8)."""
    taken: int | None = None
    box: tuple[int, str] | None = None
    sheet_hand: str | None = None
    tape_on_table = True
    picked_until = 0  # where the rest that picked the tape ends
    events: list[Event] = []
    for rest, st in station_rests(frames, fps, layout):
        if st.name.startswith("storage"):
            taken = int(st.name[-1])
        elif st.name in ("L", "R") and taken is not None:
            box, taken, tape_on_table = (taken, st.name), None, True
            events.append(Event("box", rest.start / fps + ARRIVAL_LAG_S, *box))
        elif box is None:
            continue
        elif st.name == "bubble":
            sheet_hand = rest.hands
        elif st.name == f"sheet_{box[1]}" and sheet_hand == rest.hands:
            events.append(Event("bubble", rest.start / fps + ARRIVAL_LAG_S, *box))
            sheet_hand = None
        elif st.name == "tape" and sheet_hand is not None:
            continue  # a hand passing the roll while the other carries a sheet to the box
        elif st.name == "tape" and tape_on_table:
            events.append(Event("wrap", (rest.stop - 1) / fps - DEPARTURE_LEAD_S, *box))
            tape_on_table, picked_until = False, rest.stop
        elif st.name == "tape" and rest.start >= picked_until:
            tape_on_table = True
    return events


def phases_of(events: list[Event], source: str = "<events>") -> list[dict]:
    """The annotation's phases for events in time order.

    Raises:
        MocapError: no event, the first is not a box, the times do not increase, or a phase
            that the task model's order forbids (:func:`hrc_sim.work.task.phase_order_problem`).
    """
    if not events:
        raise MocapError(f"{source}: no packaging event found (no box put down at L or R)")
    if events[0].kind != "box":
        raise MocapError(f"{source}: the first event is {events[0].kind!r}, not a box")
    phases = []
    start = 0.0
    for i, ev in enumerate(events):
        if ev.time_s <= start:
            raise MocapError(f"{source}: event {i + 1} ({ev.kind} at {ev.time_s:.3f} s) is not "
                             f"after the previous one ({start:.3f} s)")
        nxt = "wrap"
        if ev.kind != "wrap" and i + 1 < len(events) and events[i + 1].kind in ("bubble", "wrap"):
            nxt = events[i + 1].kind
        t = round(ev.time_s, 6)
        phases.append({"kind": ev.kind, "start_s": start, "end_s": t, "event_s": t,
                       "truth": {"box_type": ev.box_type, "position": ev.position,
                                 "next": nxt}})
        start = t
    problem = phase_order_problem([p["kind"] for p in phases], [p["truth"]["next"] for p in phases])
    if problem is not None:
        i, what = problem
        raise MocapError(f"{source}: phase {i} ({events[i].kind} at {events[i].time_s:.3f} s): "
                         f"{what}")
    return phases


def read_events_csv(path: str | os.PathLike, motion: list[Event]) -> list[Event]:
    """Events from a CSV (docs/design.md §8); a box row's missing type or position from
    the detected event ``motion`` nearest in time.

    Raises:
        MocapError: ``"<file>:<line>: <problem>"``.
    """
    src = str(path)
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise MocapError(f"{src}:0: cannot read: {e.strerror}") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip() for c in rows[0][:2]] != ["kind", "event_s"]:
        raise MocapError(f"{src}:1: the header must start with 'kind,event_s'")
    head = [c.strip() for c in rows[0]]
    out: list[Event] = []
    box: tuple[int, str] | None = None
    for n, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        rec = dict(zip(head, (c.strip() for c in row), strict=False))
        kind = rec.get("kind", "")
        if kind not in ("box", "bubble", "wrap"):
            raise MocapError(f"{src}:{n}: kind {kind!r} is not box, bubble or wrap")
        try:
            t = float(rec.get("event_s", ""))
        except ValueError:
            raise MocapError(f"{src}:{n}: event_s {rec.get('event_s')!r} is not a number"
                             ) from None
        if not np.isfinite(t) or t <= 0:
            raise MocapError(f"{src}:{n}: event_s must be a positive number of seconds")
        if kind == "box":
            box = _box_truth(rec, t, motion, src, n)
        elif box is None:
            raise MocapError(f"{src}:{n}: a {kind} event before any box event")
        out.append(Event(kind, t, *box))
    return out


def _box_truth(rec: dict, t: float, motion: list[Event], src: str, n: int) -> tuple[int, str]:
    near = min((e for e in motion if e.kind == "box"), key=lambda e: abs(e.time_s - t),
               default=None)
    raw_type, raw_pos = rec.get("box_type", ""), rec.get("position", "")
    if (not raw_type or not raw_pos) and near is None:
        raise MocapError(f"{src}:{n}: no box_type/position given and no box put down in the "
                         "motion to take them from")
    try:
        box_type = int(raw_type) if raw_type else near.box_type  # type: ignore[union-attr]
    except ValueError:
        raise MocapError(f"{src}:{n}: box_type {raw_type!r} is not 1 or 2") from None
    pos = raw_pos or near.position  # type: ignore[union-attr]
    if box_type not in (1, 2) or pos not in ("L", "R"):
        raise MocapError(f"{src}:{n}: box_type must be 1 or 2 and position L or R")
    return box_type, pos


def load_layout(path: str | os.PathLike | None) -> Layout:
    """A layout from a JSON object of :class:`~hrc_sim.cell.layout.Layout` fields (the rest kept);
    the default layout for None.

    Raises:
        MocapError: unreadable JSON or an unknown field.
    """
    if path is None:
        return DEFAULT_LAYOUT
    try:
        raw = json.loads(Path(path).read_text())
    except OSError as e:
        raise MocapError(f"{path}:0: cannot read: {e.strerror}") from None
    except json.JSONDecodeError as e:
        raise MocapError(f"{path}:{e.lineno}: invalid JSON: {e.msg}") from None
    known = {f.name for f in fields(Layout)} - {"box_types", "item_types"}
    if not isinstance(raw, dict) or set(raw) - known:
        bad = sorted(set(raw) - known) if isinstance(raw, dict) else raw
        raise MocapError(f"{path}:1: unknown layout field(s) {bad}; known: {sorted(known)}")

    def conv(v):
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return tuple(conv(x) for x in v) if isinstance(v, list) else v

    try:
        return Layout(**{k: conv(v) for k, v in raw.items()})
    except (TypeError, ValueError) as e:
        raise MocapError(f"{path}:1: bad layout: {e}") from None


def annotate(bvh: str | os.PathLike, events_csv: str | os.PathLike | None = None,
             layout: Layout = DEFAULT_LAYOUT, placement: Placement | None = None,
             partner: str | None = None) -> dict:
    """The annotation of one recording (docs/design.md §8).

    Raises:
        MocapError: a bad BVH, an unknown rig, no placement found, bad events.
    """
    clip = read_bvh(bvh)
    room = resample(suit_frames(clip), clip.fps, SUIT_FPS)
    if placement is None:
        placement = estimate_placement(room, SUIT_FPS, layout, str(bvh))
    frames = placement.apply(room)
    motion = detect_events(frames, SUIT_FPS, layout)
    events = motion if events_csv is None else read_events_csv(events_csv, motion)
    last = (clip.n_frames - 1) / clip.fps
    late = [e for e in events if e.time_s > last]
    if late:
        raise MocapError(f"{events_csv or bvh}: event at {late[0].time_s:.3f} s is after the "
                         f"recording's end ({last:.3f} s)")
    fps = round(float(clip.fps), 6)
    return {"schema": SCHEMA, "fps": int(fps) if fps.is_integer() else fps,
            "partner": partner or Path(bvh).stem, "seed": None,
            "phases": phases_of(events, str(events_csv or bvh)),
            "placement": placement.as_dict()}

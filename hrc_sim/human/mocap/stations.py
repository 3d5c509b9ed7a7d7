"""Where the person works: the hands' rests at the cell's stations, and the recording's placement
in the cell estimated from them.

A rest is a working hand held still (:data:`MIN_REST_S`, :data:`REST_SPEED`, :data:`AWAY_M`);
:func:`stations` are where the generator's hands rest; :func:`estimate_placement` finds the
turn and shift that put a recording's rests on them (docs/design.md §8, "Rests and stations").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_sim.cell.layout import Layout
from hrc_sim.human.mocap.skeleton import ROKOKO21, MocapError
from hrc_sim.human.mocap.suit import Placement

REST_SPEED = 0.04
"""m/s: a wrist slower than this rests (the generator's suit noise moves it 0.002-0.03 m/s)."""
MIN_REST_S = 0.03
AWAY_M = 0.25
"""A working wrist is at least this far from the pelvis horizontally."""
FIT_CAP_M = 0.3
FIT_DZ_M = 0.08
BOX_GRIP_M = (0.18, 0.36)
"""Wrists this far apart hold a box by its sides (the boxes are 0.16 and 0.20 m wide)."""
BOX_Z = 0.02 + 0.0  # the wrists' midpoint above the box centre (the generator's grip)
HAND_LIFT = 0.06  # a sheet's and the tape's grip above their resting centre

LH, RH, HIPS = ROKOKO21.index("l_hand"), ROKOKO21.index("r_hand"), ROKOKO21.index("hips")


@dataclass(frozen=True)
class Rest:
    """A hand rest: frames [start, stop), which hands (``"lr"``, ``"l"``, ``"r"``), where (the
    wrist, or the wrists' midpoint, at the rest's first frame)."""

    start: int
    stop: int
    hands: str
    point: np.ndarray


@dataclass(frozen=True)
class Station:
    """A place where a hand works: name (``storage1``, ``L``, ``sheet_L``, ``bubble``,
    ``tape``...), point (x, y, z) and whether both hands work there."""

    name: str
    point: np.ndarray
    two_handed: bool


def stations(layout: Layout) -> list[Station]:
    """The cell's stations (docs/design.md §8)."""
    out = []
    for k in (1, 2):
        size = layout.box_types[k - 1].size
        out.append(Station(f"storage{k}", np.array(layout.storage_position(k))
                           + [0.0, 0.0, size[2] / 2 + BOX_Z], True))
    h = np.mean([b.size[2] for b in layout.box_types])
    for p in ("L", "R"):
        pos = np.array(layout.box_position(p))
        out.append(Station(p, pos + [0.0, 0.0, h / 2 + BOX_Z], True))
        out.append(Station(f"sheet_{p}", pos + [0.0, 0.0, 0.02 + HAND_LIFT], False))
    out.append(Station("bubble", np.array(layout.bubble_position()) + [0, 0, 0.01 + HAND_LIFT],
                       False))
    out.append(Station("tape", np.array(layout.tape_position()) + [0, 0, 0.025 + HAND_LIFT],
                       False))
    return out


def _runs(mask: np.ndarray, min_len: int) -> list[tuple[int, int]]:
    """[start, stop) of the runs of True at least ``min_len`` long."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(int(a), int(b)) for a, b in zip(starts, stops, strict=True) if b - a >= min_len]


def hand_speed(frames: np.ndarray, fps: float) -> np.ndarray:
    """(T, 2) speed of the left and right wrist, m/s (central differences)."""
    hands = frames[:, [LH, RH]]
    return np.linalg.norm(np.gradient(hands, axis=0), axis=2) * fps


def find_rests(frames: np.ndarray, fps: float) -> list[Rest]:
    """Every working wrist's rests (one-handed, each wrist on its own) and the two-handed ones
    (both wrists resting at once, :data:`BOX_GRIP_M` apart at one height), in time order."""
    speed = hand_speed(frames, fps)
    pelvis = frames[:, HIPS, :2]
    away = np.stack([np.linalg.norm(frames[:, j, :2] - pelvis, axis=1) > AWAY_M
                     for j in (LH, RH)], axis=1)
    rest = (speed < REST_SPEED) & away
    n = max(2, int(round(MIN_REST_S * fps)))
    gap = np.linalg.norm(frames[:, LH] - frames[:, RH], axis=1)
    dz = np.abs(frames[:, LH, 2] - frames[:, RH, 2])
    grip = (gap > BOX_GRIP_M[0]) & (gap < BOX_GRIP_M[1]) & (dz < 0.08)
    out = []
    for a, b in _runs(rest[:, 0] & rest[:, 1] & grip, n):
        out.append(Rest(a, b, "lr", 0.5 * (frames[a, LH] + frames[a, RH])))
    for i, (side, j) in enumerate((("l", LH), ("r", RH))):
        for a, b in _runs(rest[:, i], n):
            out.append(Rest(a, b, side, frames[a, j].copy()))
    return sorted(out, key=lambda r: (r.start, r.hands != "lr"))


def _compatible(rests: list[Rest], sts: list[Station]) -> np.ndarray:
    """(R, S): rest r can be at station s (as many hands, and within :data:`FIT_DZ_M` of its
    height, which no placement changes)."""
    return np.array([[st.two_handed == (r.hands == "lr") and abs(r.point[2] - st.point[2])
                      < FIT_DZ_M for st in sts] for r in rests], dtype=bool).reshape(
        len(rests), len(sts))


def _cost(points: np.ndarray, ok: np.ndarray, st_pts: np.ndarray) -> tuple[float, np.ndarray]:
    """Capped squared distance of every rest to its nearest compatible station; the match."""
    d = np.linalg.norm(points[:, None, :] - st_pts[None], axis=2)
    d = np.where(ok, d, np.inf)
    best = np.argmin(d, axis=1)
    dmin = np.minimum(d[np.arange(len(points)), best], FIT_CAP_M)
    return float(np.sum(dmin ** 2)), best


def _fit(src: np.ndarray, dst: np.ndarray) -> Placement:
    """Least-squares turn about z and shift taking 2-D points ``src`` onto ``dst``."""
    cs, cd = src.mean(0), dst.mean(0)
    a, b = src - cs, dst - cd
    ang = np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b))
    c, s = np.cos(ang), np.sin(ang)
    off = cd - np.array([[c, -s], [s, c]]) @ cs
    return Placement((float(off[0]), float(off[1])), float(np.degrees(ang)))


def estimate_placement(frames: np.ndarray, fps: float, layout: Layout, source: str = "<clip>"
                       ) -> Placement:
    """The placement of a recording (room frame) in the cell, from where its hands rest.

    Raises:
        MocapError: too few rests to place the recording (one line naming ``source``).
    """
    sts = stations(layout)
    rests = find_rests(frames, fps)
    ok = _compatible(rests, sts)
    keep = ok.any(axis=1)
    rests = [r for r, k in zip(rests, keep, strict=True) if k]
    ok = ok[keep]
    pts = np.array([r.point[:2] for r in rests]).reshape(-1, 2)
    st_pts = np.array([s.point[:2] for s in sts])
    anchors = [i for i, r in enumerate(rests) if r.hands == "lr"]
    boxes = [s.point[:2] for s in sts if s.name in ("L", "R")]
    if len(anchors) < 1 or len(rests) < 3:
        raise MocapError(f"{source}: cannot place the recording in the cell: {len(rests)} hand "
                         "rests at a station's height (need a box put down and two more); pass "
                         "--offset and --heading")
    best: tuple[float, Placement] | None = None
    for heading in np.arange(0.0, 360.0, 2.0):
        rot = Placement((0.0, 0.0), float(heading))
        turned = rot.apply(np.c_[pts, np.zeros(len(pts))])[:, :2]
        for i in anchors:
            for box in boxes:
                cost, _ = _cost(turned + (box - turned[i]), ok, st_pts)
                if best is None or cost < best[0]:
                    best = (cost, Placement(tuple(box - turned[i]), float(heading)))
    assert best is not None
    place = best[1]
    for _ in range(3):  # refine on the matched pairs within the cap
        moved = place.apply(np.c_[pts, np.zeros(len(pts))])[:, :2]
        _, match = _cost(moved, ok, st_pts)
        near = np.linalg.norm(moved - st_pts[match], axis=1) < FIT_CAP_M
        if near.sum() < 2:
            break
        place = _fit(pts[near], st_pts[match[near]])
    return place

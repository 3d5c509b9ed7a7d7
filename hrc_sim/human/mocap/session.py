"""The packaging task (docs/design.md §3) as a plan of body actions, with its ground truth.

The body actions themselves are in :mod:`hrc_sim.human.mocap.actions`. The person's intent is
revealed gradually (walks and reaches head for the middle of two alternatives first). The plan,
the intent cues and the object sizes: docs/design.md §7, "The session plan".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_sim.human.mocap.actions import (  # noqa: F401  (PALM, Planner: re-exported)
    APPROACH,
    PALM,
    SHEET_DZ,
    SHEET_GRIP,
    TAPE_CENTRE_DZ,
    TAPE_GRIP,
    WRAP_LIFT_M,
    Planner,
    unit,
)
from hrc_sim.human.mocap.rotations import norm


@dataclass
class PlanKnobs:
    """The generator knobs the planner needs (see ``GeneratorConfig`` for their meaning)."""

    divergence_fraction: float
    spot_blend: float
    reach_commit_fraction: float
    hesitation_prob: float
    bubble_prob: float
    max_bubbles: int
    second_box_prob: float


@dataclass
class PhaseRecord:
    """One annotated phase (frames; the annotation is written in seconds)."""

    kind: str
    start: int
    event: int
    box_type: int
    position: str
    next: str


class PackagingPlan:
    """Plans one whole session for a partner: the task logic on top of :class:`Planner`."""

    def __init__(self, planner: Planner, knobs: PlanKnobs) -> None:
        self.p = planner
        self.k = knobs
        self.lay = planner.layout
        self.st = planner.style
        self.rng = planner.rng
        self.reach_d = 0.42 * planner.h
        self.speed = float(np.clip(self.st.speed * self.rng.normal(1.0, 0.04), 0.95, 1.55))
        self.dom = self.st.dominant
        self.phases: list[PhaseRecord] = []

    # ----------------------------------------------------------- geometry
    def _blend(self) -> float:
        b = float(np.clip(self.k.spot_blend * self.st.spot_blend + self.rng.normal(0, 0.08),
                          0.0, 1.0))
        return -b if self.st.mirrored else b  # a mirrored partner stands toward the other one

    def table_spot(self, pos: str, blend: float) -> tuple[np.ndarray, float]:
        lay = self.lay
        edge = lay.table_center[0] + lay.table_half_size[0]
        y_mid = float(np.mean([v[1] for v in lay.box_positions.values()]))
        y = y_mid + blend * (lay.box_position(pos)[1] - y_mid)
        return np.array([edge + self.st.table_clearance * self.p.h, y]), float(np.pi)

    def storage_spot(self, k: int, blend: float) -> tuple[np.ndarray, float]:
        sx, sy, _ = self.lay.storage_position(k)
        y_mid = 0.5 * (self.lay.storage_position(1)[1] + self.lay.storage_position(2)[1])
        return np.array([sx - self.reach_d, y_mid + blend * (sy - y_mid)]), 0.0

    def side_spot(self, target: np.ndarray, other: np.ndarray, blend: float
                  ) -> tuple[np.ndarray, float]:
        mid = 0.5 * (target[:2] + other[:2])
        f = unit(mid - np.asarray(self.lay.human_work_spot))
        spot = mid + blend * (target[:2] - mid) - f * self.reach_d
        return spot, float(np.arctan2(f[1], f[0]))

    # ----------------------------------------------------------- walking with a choice
    def go(self, goal: np.ndarray, goal_yaw: float, speed: float, gaze: np.ndarray,
           common: tuple[np.ndarray, float] | None = None, wrong: np.ndarray | None = None
           ) -> None:
        """Walk to ``goal``; with ``common`` (the middle spot) the path diverges only partway."""
        f_goal = np.array([np.cos(goal_yaw), np.sin(goal_yaw)])
        route: list[np.ndarray] = []
        dips: tuple[tuple[float, float, float], ...] = ()
        start = self.p.xy
        if common is not None:
            c_xy, c_yaw = common
            c_pre = c_xy - APPROACH * np.array([np.cos(c_yaw), np.sin(c_yaw)])
            df = float(np.clip(self.k.divergence_fraction + self.st.divergence
                               + self.rng.normal(0, 0.06), 0.05, 0.9))
            d = c_pre - start
            normal = np.array([-d[1], d[0]]) / max(float(norm(d)), 1e-9)
            via = start + df * d + normal * self.st.bulge * self.rng.normal(1.0, 0.3) * min(
                1.0, float(norm(d)) / 1.5)
            pre_goal = goal - APPROACH * f_goal
            room = float(norm(pre_goal - via))
            if room > 0.1:
                route.append(via)
            if self.rng.random() < self.k.hesitation_prob * self.st.hesitation:
                if wrong is not None and room > 0.5 and self.rng.random() < 1 / 3:
                    route.append(via + 0.3 * (wrong - via))
                else:
                    dips = ((float(norm(via - start)), 0.15,
                             float(self.rng.uniform(0.45, 0.65))),)
        route += [goal - APPROACH * f_goal, goal]
        self.p.walk(route, goal_yaw, speed, dips, gaze)

    def pause(self) -> None:
        self.p.stand(0.1 + self.rng.exponential(self.st.pause))

    def reach_time(self) -> float:
        return float(self.st.reach_time * np.clip(self.rng.normal(1.0, 0.08), 0.8, 1.2))

    # ----------------------------------------------------------- task steps
    def box_phase(self, name: str, k: int, pos: str) -> int:
        """Fetch box type k from the storage, carry it to the table, place it at ``pos``."""
        p, lay = self.p, self.lay
        size = lay.box_types[k - 1].size
        other = 3 - k
        spot, yaw = self.storage_spot(k, self._blend())
        box_pos, _ = p.object_pose(name)
        other_box = np.array(lay.storage_position(other)) + [0, 0, size[2] / 2]
        self.go(spot, yaw, self.speed, 0.5 * (box_pos + other_box),
                self.storage_spot(k, 0.0), self.storage_spot(other, 1.0)[0])
        self.pause()
        grips = {h: np.array([0.0, s * (size[1] / 2 + PALM), 0.02])
                 for h, s in (("l", 1.0), ("r", -1.0))}
        hands = {h: (name, g, 0.5 * (box_pos + g + other_box + g)) for h, g in grips.items()}
        p.reach(hands, self.reach_time(), self.k.reach_commit_fraction)
        p.stand(0.25)
        p.lift(name, np.array([0.17 * p.h + size[0] / 2 + 0.02, 0.0, 0.07 * p.h]), 0.9)
        spot, yaw = self.table_spot(pos, self._blend())
        other_pos = "R" if pos == "L" else "L"
        target = np.array(lay.box_position(pos)) + [0, 0, size[2] / 2]
        decoy = 0.5 * (target + np.array(lay.box_position(other_pos)) + [0, 0, size[2] / 2])
        decoy = decoy + [0.0, 0.0, 0.05]
        self.go(spot, yaw, 0.92 * self.speed, decoy, self.table_spot(pos, 0.0),
                self.table_spot(other_pos, 1.0)[0])
        box_yaw = float(np.pi * np.round(p.yaw / np.pi))
        event = p.place(name, target, box_yaw, 1.1 * self.reach_time(), decoy,
                        self.k.reach_commit_fraction)
        p.stand(0.3)
        p.release(("l", "r"), 0.7)
        self.pause()
        return event

    def _side_objects(self) -> tuple[np.ndarray, np.ndarray]:
        bubble = np.array(self.lay.bubble_position()) + [0, 0, SHEET_DZ]
        tape = np.array(self.lay.tape_position()) + [0, 0, TAPE_CENTRE_DZ]
        return bubble, tape

    def _fetch_side(self, obj: str, grip: np.ndarray, target: np.ndarray, other: np.ndarray,
                    other_grip: np.ndarray) -> None:
        p = self.p
        spot, yaw = self.side_spot(target, other, self._blend())
        self.go(spot, yaw, self.speed, 0.5 * (target + other), self.side_spot(target, other, 0.0),
                self.side_spot(other, target, 1.0)[0])
        self.pause()
        p.reach({self.dom: (obj, grip, 0.5 * (target + grip + other + other_grip))},
                self.reach_time(), self.k.reach_commit_fraction)
        p.stand(0.2)

    def _carry_local(self) -> np.ndarray:
        side = 1.0 if self.dom == "l" else -1.0
        return np.array([0.28, side * 0.2, 0.12]) * self.p.h

    def bubble_phase(self, sheet: str, box: str, box_type: int, pos: str) -> int:
        """Fetch an air-bubble sheet and put it into the box; the event is the sheet placed."""
        bubble, tape = self._side_objects()
        self._fetch_side(sheet, SHEET_GRIP, bubble, tape, TAPE_GRIP)
        p = self.p
        p.lift(sheet, self._carry_local(), 0.7)
        spot, yaw = self.table_spot(pos, 1.0)
        box_pos, _ = p.object_pose(box)
        size = self.lay.box_types[box_type - 1].size
        self.go(spot, yaw, 0.97 * self.speed, box_pos)
        inside = box_pos + [0.0, 0.0, -size[2] / 2 + 0.02]
        event = p.place(sheet, inside, p.yaw, 0.9 * self.reach_time())
        p.release((self.dom,), 0.55)
        self.pause()
        return event

    def wrap_phase(self, tape: str) -> int:
        """Fetch the tape; the event is the tape lifted off its table."""
        bubble, tape_pos = self._side_objects()
        self._fetch_side(tape, TAPE_GRIP, tape_pos, bubble, SHEET_GRIP)
        event = self.p.tl.n - 1
        self.p.lift(tape, self._carry_local(), 0.7)
        return event

    def after_wrap(self, box: str, box_type: int, pos: str, tape: str) -> None:
        """Carry the tape to the box, wrap it, and put the tape back on its table."""
        p = self.p
        spot, yaw = self.table_spot(pos, 1.0)
        box_pos, _ = p.object_pose(box)
        self.go(spot, yaw, 0.97 * self.speed, box_pos)
        size = self.lay.box_types[box_type - 1].size
        p.wrap_box(box, size[2], size[1], tape, self.dom, float(self.rng.uniform(3.0, 4.2)))
        _, tape_pos = self._side_objects()
        bubble, _ = self._side_objects()
        spot, yaw = self.side_spot(tape_pos, bubble, 1.0)
        self.go(spot, yaw, self.speed, tape_pos)
        p.place(tape, tape_pos, p.object_pose(tape)[1], 0.8 * self.reach_time())
        p.release((self.dom,), 0.5)

    def run(self) -> list[PhaseRecord]:
        """The whole session: 1 or 2 boxes, each followed by bubble phases and a wrap."""
        p, lay, rng = self.p, self.lay, self.rng
        n_boxes = 2 if rng.random() < self.k.second_box_prob else 1
        bubble, tape_pos = self._side_objects()
        p.add_object("tape", tape_pos, 0.0)
        p.stand(float(rng.uniform(0.5, 1.0)))
        start = 0
        n_sheets = 0
        prev: tuple[str, int, str] | None = None
        for b in range(n_boxes):
            k = int(rng.integers(1, 3))
            pos = "L" if rng.random() < 0.5 else "R"
            kinds = []
            while len(kinds) < self.k.max_bubbles and rng.random() < self.k.bubble_prob:
                kinds.append("bubble")
            kinds.append("wrap")
            box = f"box{b}"
            size = lay.box_types[k - 1].size
            p.add_object(box, np.array(lay.storage_position(k)) + [0, 0, size[2] / 2], 0.0)
            if prev is not None:
                self.after_wrap(*prev, "tape")
            event = self.box_phase(box, k, pos)
            self.phases.append(PhaseRecord("box", start, event, k, pos, kinds[0]))
            start = event
            for i, kind in enumerate(kinds):
                if kind == "bubble":
                    sheet = f"sheet{n_sheets}"
                    n_sheets += 1
                    p.add_object(sheet, bubble, 0.0)
                    event = self.bubble_phase(sheet, box, k, pos)
                else:
                    event = self.wrap_phase("tape")
                nxt = kinds[i + 1] if i + 1 < len(kinds) else "wrap"
                self.phases.append(PhaseRecord(kind, start, event, k, pos, nxt))
                start = event
            prev = (box, k, pos)
        assert prev is not None
        self.after_wrap(*prev, "tape")
        p.stand(1.0)
        return self.phases

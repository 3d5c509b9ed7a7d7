"""Durations measured in physics, and the two reward models built on them.

:class:`FixedTableReward` is the paper's Table 1, ``reward = sign * min(t_b, cap_s)``;
:class:`TimingReward` replaces every cap by durations :mod:`hrc_sim.robot.measure` measured for
YuMi in the MuJoCo scene, in the finish-then-fix form ``sign * cap - max(T_first - t_b, 0)``
the referee measures. The table of caps, row by row, and why: docs/design.md §12.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from hrc_sim.util.atomic import write_json_atomic  # noqa: F401  (re-exported: older imports)
from hrc_sim.work.task import (
    ACTIONS,
    ITEMS,
    POSITIONS,
    TABLE_ROWS,
    PhaseKind,
    RowKey,
    Truth,
    outcome,
)

SCHEMA_VERSION = 1
DEFAULT_DURATIONS = Path(__file__).parents[1] / "data" / "durations.json"

SKILL_FIELDS = ("mean_s", "std_s", "min_s", "max_s", "trials", "successes", "lower_bound_s",
                "max_speed_ratio")
ROW_FIELDS = ("phase", "human", "robot", "sign", "cap_s")
TOP_FIELDS = ("schema", "seed", "trials", "skills", "rewards")
"""Keys of a schema-1 file (``rewards`` is written for readers and recomputed, never read)."""


def _no_unknown(source: str, where: str, obj: Mapping[str, Any], known: tuple[str, ...]) -> None:
    """Refuse a key the schema does not know (a typo would otherwise be silently ignored)."""
    unknown = sorted(set(obj) - set(known))
    if unknown:
        raise DurationsError(f"{source}: {where}{unknown[0]}: unknown key (schema "
                             f"{SCHEMA_VERSION} has {', '.join(known)})")


def _other(p: str) -> str:
    return "R" if p == "L" else "L"


def ready_variant(k: int, p: str) -> str:
    """Pick item k from its bin and carry it to hover over box position p."""
    return f"ready_item{k}_{p}"


def place_variant(k: int, p: str) -> str:
    """From hover over p, put item k into the box at p, release, and go home."""
    return f"place_item{k}_{p}"


def reroute_variant(src: str, dst: str) -> str:
    """Carry the held item from hover over ``src`` to hover over ``dst``."""
    return f"reroute_{src}_to_{dst}"


def return_variant(k: int) -> str:
    """From hover over a box position, put item k back into its bin, release, and go home."""
    return f"return_item{k}"


SKILL_VARIANTS: tuple[str, ...] = (
    *(ready_variant(k, p) for k in ITEMS for p in POSITIONS),
    *(place_variant(k, p) for k in ITEMS for p in POSITIONS),
    *(reroute_variant(p, _other(p)) for p in POSITIONS),
    *(return_variant(k) for k in ITEMS),
    "lift",
    "unlift",
)

FIXED_CAPS: tuple[float, ...] = (4.0, 3.5, 3.5, 3.5, 3.5, 4.5, 4.5, 3.5)
ROW_SIGNS: tuple[int, ...] = (1, 1, -1, 1, -1, -1, 1, -1)


class DurationsError(ValueError):
    """A durations file is missing, corrupt, incomplete or of the wrong schema."""


@dataclass(frozen=True)
class RewardRow:
    """One row of a reward table: its sign and cap (how a model uses them: its ``reward``)."""

    phase: PhaseKind
    human: str
    robot: str
    sign: int
    cap_s: float

    @property
    def key(self) -> RowKey:
        return RowKey(self.phase, self.robot)

    def to_dict(self) -> dict[str, Any]:
        return {"phase": self.phase, "human": self.human, "robot": self.robot,
                "sign": self.sign, "cap_s": round(float(self.cap_s), 4)}


def fixed_rows() -> list[RewardRow]:
    """The paper's Table 1, row by row."""
    return [RewardRow(ph, hu, ro, s, c)
            for (ph, hu, ro), s, c in zip(TABLE_ROWS, ROW_SIGNS, FIXED_CAPS, strict=True)]


@dataclass(frozen=True)
class SkillStats:
    """Statistics of one skill variant over the measured trials (seconds of simulated time)."""

    mean_s: float
    std_s: float
    min_s: float
    max_s: float
    trials: int
    successes: int
    lower_bound_s: float
    max_speed_ratio: float


@dataclass(frozen=True)
class DurationTable:
    """Measured skill durations (what :mod:`hrc_sim.robot.measure` writes)."""

    seed: int
    trials: int
    skills: Mapping[str, SkillStats]
    source: str = "<memory>"

    def mean(self, variant: str) -> float:
        """Mean duration (s) of a skill variant."""
        if variant not in self.skills:
            raise DurationsError(f"{self.source}: skills.{variant}: missing")
        return self.skills[variant].mean_s

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> DurationTable:
        """Read and validate a durations file; any problem is one ``DurationsError`` line."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise DurationsError(f"{path}: cannot read ({exc.strerror or exc})") from None
        try:
            raw = json.loads(text)
        except json.JSONDecodeError as exc:
            raise DurationsError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
        return cls.from_dict(raw, source=str(path))

    @classmethod
    def from_dict(cls, raw: Any, source: str = "<memory>") -> DurationTable:
        """Validate a parsed durations document (schema 1)."""
        if not isinstance(raw, dict):
            raise DurationsError(f"{source}: top level must be an object")
        if raw.get("schema") != SCHEMA_VERSION:
            raise DurationsError(
                f"{source}: schema: expected {SCHEMA_VERSION}, got {raw.get('schema')!r}")
        for key in ("seed", "trials", "skills"):
            if key not in raw:
                raise DurationsError(f"{source}: {key}: missing")
        _no_unknown(source, "", raw, TOP_FIELDS)
        for key in ("seed", "trials"):
            if not isinstance(raw[key], int) or isinstance(raw[key], bool):
                raise DurationsError(f"{source}: {key}: not an integer ({raw[key]!r})")
        skills_raw = raw["skills"]
        if not isinstance(skills_raw, dict):
            raise DurationsError(f"{source}: skills: must be an object")
        _no_unknown(source, "skills.", skills_raw, SKILL_VARIANTS)
        skills: dict[str, SkillStats] = {}
        for variant in SKILL_VARIANTS:
            if variant not in skills_raw:
                raise DurationsError(f"{source}: skills.{variant}: missing")
            entry = skills_raw[variant]
            if not isinstance(entry, dict):
                raise DurationsError(f"{source}: skills.{variant}: must be an object")
            _no_unknown(source, f"skills.{variant}.", entry, SKILL_FIELDS)
            values = {}
            for field in SKILL_FIELDS:
                if field not in entry:
                    raise DurationsError(f"{source}: skills.{variant}.{field}: missing")
                v = entry[field]
                if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                    raise DurationsError(
                        f"{source}: skills.{variant}.{field}: not a finite number ({v!r})")
                values[field] = v
            if values["mean_s"] <= 0:
                raise DurationsError(f"{source}: skills.{variant}.mean_s: must be > 0")
            skills[variant] = SkillStats(**values)
        return cls(seed=int(raw["seed"]), trials=int(raw["trials"]), skills=skills, source=source)

    def to_dict(self) -> dict[str, Any]:
        """The schema-1 document, reward tables included."""
        return {
            "schema": SCHEMA_VERSION,
            "seed": self.seed,
            "trials": self.trials,
            "skills": {k: {f: getattr(v, f) for f in SKILL_FIELDS} for k, v in self.skills.items()},
            "rewards": {
                "fixed": [r.to_dict() for r in fixed_rows()],
                "timing": [r.to_dict() for r in TimingReward(self).rows()],
            },
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write atomically (temporary file in the same folder, then rename)."""
        write_json_atomic(Path(path), self.to_dict())


class RewardModel(Protocol):
    """Maps a phase, its truth, the action taken and how early (s) to a reward in seconds."""

    name: str

    def cap(self, phase: PhaseKind, truth: Truth, action: int) -> tuple[int, float]:
        """(sign, cap_s) for taking ``action``; (0, 0.0) for ``wait``."""
        ...

    def reward(self, phase: PhaseKind, truth: Truth, action: int, t_b: float) -> float:
        """Seconds saved (lost if negative); waiting until the event earns 0. The fixed
        table: ``sign * min(t_b, cap_s)``; the timing model: docs/design.md §12."""
        ...

    def rows(self) -> list[RewardRow]:
        """The model as a Table-1-shaped list of rows."""
        ...


class _CapReward:
    """Shared ``reward`` for models defined by their ``cap``."""

    def cap(self, phase: PhaseKind, truth: Truth, action: int) -> tuple[int, float]:
        raise NotImplementedError

    def reward(self, phase: PhaseKind, truth: Truth, action: int, t_b: float) -> float:
        sign, cap = self.cap(phase, truth, action)
        return float(sign * min(max(t_b, 0.0), cap))


class FixedTableReward(_CapReward):
    """The paper's Table 1 with its constant caps."""

    name = "fixed"

    def __init__(self) -> None:
        self._rows = {r.key: r for r in fixed_rows()}

    def cap(self, phase: PhaseKind, truth: Truth, action: int) -> tuple[int, float]:
        key = outcome(phase, truth, action)
        if key is None:
            return 0, 0.0
        row = self._rows[key]
        return row.sign, row.cap_s

    def rows(self) -> list[RewardRow]:
        return fixed_rows()


class TimingReward(_CapReward):
    """Table 1's structure with caps from measured durations, and the finish-then-fix form
    ``sign * cap - max(T_first - t_b, 0)`` (docs/design.md §12)."""

    name = "nominal-timing"

    def __init__(self, durations: DurationTable) -> None:
        self.durations = durations
        self._signs = {r.key: r.sign for r in fixed_rows()}

    @classmethod
    def default(cls) -> TimingReward:
        """The durations shipped with the package (made by ``python -m hrc_sim.measure``)."""
        if not DEFAULT_DURATIONS.is_file():
            raise DurationsError(f"{DEFAULT_DURATIONS}: shipped durations are missing; "
                                 "regenerate them with `python -m hrc_sim.measure`")
        return cls(DurationTable.load(DEFAULT_DURATIONS))

    def _cap_seconds(self, key: RowKey, truth: Truth, action: int) -> float:
        d = self.durations
        a = ACTIONS[action]
        k, p = truth.box_type, truth.position
        if key.robot in ("right item, right position", "right item"):
            return d.mean(ready_variant(k, p))
        if key.robot == "right item, wrong position":
            return max(d.mean(ready_variant(k, p)) - d.mean(reroute_variant(a.position, p)), 0.0)
        if key.phase == "bubble" and key.robot == "lift the box":
            return d.mean("unlift")
        if key.robot == "lift the box":
            return d.mean("lift")
        if a.kind == "lift":  # a lift in the box phase: go back down from the lift pose
            return d.mean("unlift")
        return d.mean(return_variant(a.item))

    def cap(self, phase: PhaseKind, truth: Truth, action: int) -> tuple[int, float]:
        key = outcome(phase, truth, action)
        if key is None or (phase == "box" and ACTIONS[action].kind == "lift"):
            return 0, 0.0  # waiting; a lift with no box on the table waits too
        return self._signs[key], self._cap_seconds(key, truth, action)

    def first_skill_s(self, phase: PhaseKind, truth: Truth, action: int) -> float:
        """``T_first``: the measured duration of the action's first skill (0 for ``wait``)."""
        a = ACTIONS[action]
        if a.kind == "wait" or (phase == "box" and a.kind == "lift"):
            return 0.0
        if a.kind == "lift":
            return self.durations.mean("lift")
        position = a.position if phase == "box" else truth.position
        return self.durations.mean(ready_variant(a.item, position))

    def reward(self, phase: PhaseKind, truth: Truth, action: int, t_b: float) -> float:
        """``sign * cap - max(T_first - t_b, 0)`` (docs/design.md §12); 0 for ``wait``."""
        sign, cap = self.cap(phase, truth, action)
        if sign == 0:
            return 0.0
        late = max(self.first_skill_s(phase, truth, action) - max(t_b, 0.0), 0.0)
        return float(sign * cap - late)

    def rows(self) -> list[RewardRow]:
        """Each row's cap averaged over every (truth, action) case that falls into it."""
        sums: dict[RowKey, list[float]] = {}
        for phase in ("box", "bubble", "wrap"):
            for k in ITEMS:
                for p in POSITIONS:
                    truth = Truth(k, p, "bubble")
                    for action in range(1, len(ACTIONS)):
                        key = outcome(phase, truth, action)
                        if phase == "box" and ACTIONS[action].kind == "lift":
                            continue  # our extension, not a Table 1 case
                        sums.setdefault(key, []).append(self._cap_seconds(key, truth, action))
        return [RewardRow(r.phase, r.human, r.robot, r.sign, sum(sums[r.key]) / len(sums[r.key]))
                for r in fixed_rows()]


def make_reward_model(name: str, durations: str | os.PathLike[str] | None = None) -> RewardModel:
    """``"fixed"`` or ``"nominal-timing"`` (shipped durations, or the file ``durations``), the
    models that need nothing of the person; ``"timing"``, the safe one, is built by
    :func:`hrc_sim.envs.packaging.reward_model`."""
    if name == "fixed":
        return FixedTableReward()
    if name == "nominal-timing":
        if durations is None:
            return TimingReward.default()
        return TimingReward(DurationTable.load(durations))
    raise ValueError(f"unknown reward model {name!r}; expected 'nominal-timing' or 'fixed'")

"""A sweep's config file: its format, its validation against TrainConfig, and its jobs (one per
grid point and seed, named by the settings that differ from the defaults). The runner is
:mod:`hrc_sim.app.sweep`."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import os
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hrc_sim.app.config import TrainConfig

TOP_KEYS = {"name", "out", "base", "grid", "seeds"}
CONFIG_FORMAT = """\
The config file (JSON, or TOML with the same keys), e.g. benchmarks/sweeps/paper_fig4.json:

  {
    "name": "fig4",
    "out": "runs/paper",
    "base": {"reward": "nominal-timing"},
    "grid": {"latent_dim": [8, 16, 32], "lstm_hidden": [32, 64, 128]},
    "seeds": [0, 1, 2, 3, 4]
  }

  name   the sweep's name, for out/summary-<name>.json (default: the file's stem)
  out    the folder of the job folders, relative to the working directory
         (default: runs/sweeps; --out overrides it)
  base   training settings of every job: python -m hrc_sim.train's flags with
         underscores (latent_dim for --latent-dim), in the flags' types
  grid   settings to vary, each a non-empty list; the jobs are the cartesian
         product of the lists, times the seeds
  seeds  the seeds, each a job (default: [0])

The sweep sets out, seed, resume and progress itself. A job's folder is named
after its settings that differ from the defaults; a finished job is skipped on
a rerun, an interrupted one resumed."""
"""What ``python -m hrc_sim.sweep --help`` says of the config file (README, Sweeps, too)."""
SWEEP_MANAGED = {"out", "seed", "resume", "progress"}
"""TrainConfig fields the sweep sets itself (not allowed in ``base`` or ``grid``)."""
IGNORED_ON_MATCH = {"out", "resume", "progress", "threads", "vae_cache"}
"""Fields that may differ between a finished job's config.json and a rerun."""


class SweepConfigError(ValueError):
    """A sweep config file is unreadable or does not describe a grid of TrainConfig runs."""


@dataclass
class Job:
    """One training run of a sweep: its folder name and the full TrainConfig overrides."""

    name: str
    overrides: dict[str, Any]
    """Every TrainConfig field the sweep sets, seed included (values as in the config file)."""

    def train_config(self, out: Path, threads: int | None = None) -> TrainConfig:
        """The TrainConfig of this job writing to ``out`` (threads unless the config sets it)."""
        kw = {k: _to_field(k, v) for k, v in self.overrides.items()}
        if threads is not None and "threads" not in kw:
            kw["threads"] = threads
        kw.setdefault("progress", False)
        return TrainConfig(out=out, **kw)


@dataclass
class Sweep:
    """A parsed sweep config: where the jobs go and which they are."""

    name: str
    out: Path
    jobs: list[Job] = field(default_factory=list)
    source: str = "<dict>"

    @property
    def summary_path(self) -> Path:
        return self.out / f"summary-{self.name}.json"


# -- parsing ------------------------------------------------------------------------------------

_HINTS = typing.get_type_hints(TrainConfig)
_FIELDS = {f.name: f for f in dataclasses.fields(TrainConfig)}


def _check_value(src: str, key: str, value: Any) -> None:
    """Refuse a value whose type cannot be the TrainConfig field's (one-line message)."""
    hint = _HINTS[key]
    args = typing.get_args(hint)
    origin = typing.get_origin(hint)
    if origin is typing.Literal:
        if value not in args:
            raise SweepConfigError(f"{src}: {key} must be one of {', '.join(map(repr, args))}, "
                                   f"not {value!r}")
        return
    if origin is tuple:  # a fixed-length tuple field (explore_act): a list in JSON/TOML
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            raise SweepConfigError(f"{src}: {key} must be a list of {len(args)} values, "
                                   f"not {value!r}")
        for t, v in zip(args, value, strict=True):
            if not (t is float and isinstance(v, (int, float)) and not isinstance(v, bool)):
                raise SweepConfigError(f"{src}: {key} must be a list of {len(args)} "
                                       f"numbers, not {value!r}")
        return
    allowed: tuple[type, ...]
    if origin in (typing.Union, types.UnionType):
        allowed = tuple(a for a in args if a is not type(None))
        if value is None:
            return
    else:
        allowed = (hint,)
    ok = False
    for t in allowed:
        if t is Path and isinstance(value, str):
            ok = True
        elif t is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            ok = True
        elif t is int and isinstance(value, int) and not isinstance(value, bool):
            ok = True
        elif t is bool and isinstance(value, bool):
            ok = True
        elif t is str and isinstance(value, str):
            ok = True
    if not ok:
        names = "/".join("path" if t is Path else t.__name__ for t in allowed)
        raise SweepConfigError(f"{src}: {key} must be a {names}, not {value!r}")


def _to_field(key: str, value: Any) -> Any:
    hint = _HINTS[key]
    if isinstance(value, str) and (hint is Path or Path in typing.get_args(hint)):
        return Path(value)
    if hint is float and isinstance(value, int):
        return float(value)
    if typing.get_origin(hint) is tuple and isinstance(value, list):
        return tuple(float(v) if t is float else v
                     for t, v in zip(typing.get_args(hint), value, strict=True))
    return value


def _default(key: str) -> Any:
    f = _FIELDS[key]
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()  # type: ignore[misc]


def _slug(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return "~".join(_slug(v) for v in value)
    text = str(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "~", text)


def job_name(overrides: dict[str, Any]) -> str:
    """Folder name of a job: the settings that differ from TrainConfig's defaults, and the seed.

    Keys sorted, ``key-value`` joined by ``_``, then ``seed-N``; a long name is shortened with
    a hash of the full one (the seed stays readable).
    """
    parts = [f"{k}-{_slug(v)}" for k, v in sorted(overrides.items())
             if k != "seed" and _to_field(k, v) != _default(k)]
    name = "_".join(parts)
    if len(name) > 100:
        digest = hashlib.sha256(name.encode()).hexdigest()[:10]
        name = f"{name[:80]}~{digest}"
    return f"{name}_seed-{overrides.get('seed', 0)}" if name else f"seed-{overrides.get('seed', 0)}"


def parse_sweep(raw: Any, src: str = "<dict>", out: Path | None = None) -> Sweep:
    """Validate a sweep description (the file's content) and expand it into jobs."""
    if not isinstance(raw, dict):
        raise SweepConfigError(f"{src}: the top level must be a table/object")
    unknown = set(raw) - TOP_KEYS
    if unknown:
        raise SweepConfigError(f"{src}: unknown key(s) {', '.join(sorted(unknown))}; "
                               f"expected {', '.join(sorted(TOP_KEYS))}")
    name = raw.get("name", Path(src).stem if src != "<dict>" else "sweep")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9._-]+", name):
        raise SweepConfigError(f"{src}: name must be letters, digits, '.', '_' or '-', "
                               f"not {name!r}")
    out_raw = raw.get("out", "runs/sweeps")
    if not isinstance(out_raw, str) or not out_raw:
        raise SweepConfigError(f"{src}: out must be a folder path (string)")
    base = raw.get("base", {})
    grid = raw.get("grid", {})
    seeds = raw.get("seeds", [0])
    for key, val, what in (("base", base, "a table of TrainConfig settings"),
                           ("grid", grid, "a table of lists of TrainConfig settings")):
        if not isinstance(val, dict):
            raise SweepConfigError(f"{src}: {key} must be {what}")
        for k in val:
            if k not in _FIELDS:
                raise SweepConfigError(f"{src}: {key}.{k} is not a TrainConfig field")
            if k in SWEEP_MANAGED:
                raise SweepConfigError(f"{src}: {key}.{k} is set by the sweep itself "
                                       f"(use 'seeds' / 'out')")
    both = set(base) & set(grid)
    if both:
        raise SweepConfigError(f"{src}: {', '.join(sorted(both))} in both base and grid")
    for k, v in base.items():
        _check_value(src, k, v)
    for k, vals in grid.items():
        if not isinstance(vals, list) or not vals:
            raise SweepConfigError(f"{src}: grid.{k} must be a non-empty list")
        for v in vals:
            _check_value(src, k, v)
    if (not isinstance(seeds, list) or not seeds
            or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)):
        raise SweepConfigError(f"{src}: seeds must be a non-empty list of integers")
    if len(set(seeds)) != len(seeds):
        raise SweepConfigError(f"{src}: seeds repeat")
    jobs = []
    keys = list(grid)
    for combo in itertools.product(*(grid[k] for k in keys)):
        for seed in seeds:
            ov = {**base, **dict(zip(keys, combo, strict=True)), "seed": seed}
            try:
                Job("check", ov).train_config(Path("check")).validate()
            except ValueError as exc:
                raise SweepConfigError(f"{src}: {exc}") from None
            jobs.append(Job(job_name(ov), ov))
    names = [j.name for j in jobs]
    if len(set(names)) != len(names):
        raise SweepConfigError(f"{src}: the grid repeats a configuration")
    return Sweep(name, Path(out) if out is not None else Path(out_raw), jobs, src)


def load_sweep(path: str | os.PathLike, out: Path | None = None) -> Sweep:
    """Read a JSON (``.json``) or TOML (``.toml``) sweep config; see :func:`parse_sweep`."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise SweepConfigError(f"{p}: cannot read ({exc.strerror or exc})") from None
    if p.suffix == ".toml":
        import tomllib

        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SweepConfigError(f"{p}: not valid TOML ({exc})") from None
    elif p.suffix == ".json":
        try:
            raw = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SweepConfigError(f"{p}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    else:
        raise SweepConfigError(f"{p}: expected a .json or .toml file")
    return parse_sweep(raw, str(p), out)

"""The default synthetic data set (generated once, cached by its parameters) and session loading.

The cache key holds every generator parameter, the layout and the numpy version; a data set is
written in a temporary sibling folder and renamed into place. ``p0``..``p5`` are "train",
``p6``/``p7`` "test"; the novel partners have their own data set (:func:`novel_dataset`). The
cache and the split: docs/design.md §7, "Partners and the data set".
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np

from hrc_sim.cell.layout import DEFAULT_LAYOUT
from hrc_sim.human.mocap.bvh import read_bvh
from hrc_sim.human.mocap.clip import Clip
from hrc_sim.human.mocap.generator import (
    GENERATOR_VERSION,
    SCHEMA,
    GeneratorConfig,
    generate_sessions,
)
from hrc_sim.human.mocap.partners import NOVEL_PARTNERS, partners_for_split
from hrc_sim.human.mocap.skeleton import MocapError
from hrc_sim.human.mocap.styles import DEFAULT_MOTION
from hrc_sim.human.mocap.suit import Placement, place_clip
from hrc_sim.util.numpy_dispatch import ABOVE_V3, VARIABLE, active_above_v3
from hrc_sim.work.task import phase_order_problem

KINDS = ("box", "bubble", "wrap")
PHASE_KEYS = {"kind", "start_s", "end_s", "event_s", "truth"}
TRUTH_KEYS = {"box_type", "position", "next"}
TOP_KEYS = {"schema", "fps", "partner", "seed", "phases"}
OPTIONAL_KEYS = {"placement"}
"""A recording's annotation (``python -m hrc_sim.mocap annotate``) adds where its room frame
lies in the cell: ``{"offset": [x, y], "heading_deg": h}``
(:class:`~hrc_sim.human.mocap.suit.Placement`)."""


def cache_root() -> Path:
    """``$HRC_SIM_CACHE`` or ``~/.cache/hrc_sim``."""
    env = os.environ.get("HRC_SIM_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "hrc_sim"


def dataset_key(sessions: int, seed: int, config: GeneratorConfig) -> str:
    """Hash of everything that determines the data set's content: the parameters (the motion
    style and its knobs too), the numpy version and numpy's SIMD loops above x86-64-v3 where they
    run (:mod:`hrc_sim.util.numpy_dispatch`), so a set generated under another numpy or its
    AVX-512 loops is generated again, never silently reused."""
    spec = {"version": GENERATOR_VERSION, "sessions": sessions, "seed": seed,
            "config": config.key_dict(), "layout": repr(DEFAULT_LAYOUT),
            "numpy": np.__version__, "numpy_simd_above_v3": list(active_above_v3())}
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]


def fingerprint(folder: str | os.PathLike) -> str:
    """Content hash of a folder of sessions: the names and bytes of every ``.bvh`` and its
    ``.json`` annotation, in name order (what the sessions are, not how they were made)."""
    h = hashlib.sha256()
    for bvh in sorted(Path(folder).glob("*.bvh")):
        for f in (bvh, bvh.with_suffix(".json")):
            if f.is_file():
                h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def manifest_fingerprint(folder: str | os.PathLike) -> str:
    """A folder's :func:`fingerprint`, read from its ``manifest.json`` when the generator wrote
    one (a cached data set), else computed (a user's folder)."""
    try:
        return str(json.loads((Path(folder) / "manifest.json").read_text())["fingerprint"])
    except (OSError, ValueError, KeyError, TypeError):
        return fingerprint(folder)


def dataset_cached(sessions: int = 200, seed: int = 0, config: GeneratorConfig | None = None
                   ) -> bool:
    """Whether :func:`default_dataset` with these parameters is already generated (so a
    command can tell its user that the first use takes minutes)."""
    key = dataset_key(sessions, seed, config or GeneratorConfig())
    return (cache_root() / "sessions" / key / "manifest.json").is_file()


GENERATE_S = 0.43
"""Seconds to generate and write one session on one core (measured: 200 sessions in 43 s on a
shared 2-core box)."""
PARSE_S = 0.25
"""Seconds to parse one session's BVH into the frame cache on one core (``envs.data``; measured:
200 sessions in 25 s on the same box)."""


def first_use_s(sessions: int, workers: int | None = None) -> float:
    """About how long the first use of a synthetic set of ``sessions`` takes: generating them
    and parsing their frames, each on ``workers`` processes (default: the CPUs)."""
    procs = max(1, min(sessions, workers or os.cpu_count() or 1))
    return sessions * (GENERATE_S + PARSE_S) / procs


def min_sessions(split: str, config: GeneratorConfig | None = None) -> int:
    """The fewest sessions a synthetic set needs to hold a session of ``split`` (its partners
    take turns in ``config.partners`` order: p6, the first test partner, does the seventh).

    Raises:
        ValueError: no partner of ``config`` belongs to ``split``.
    """
    partners = (config or GeneratorConfig()).partners
    wanted = set(partners_for_split(split))
    for i, pid in enumerate(partners):
        if pid in wanted:
            return i + 1
    raise ValueError(f"no partner of the generator ({', '.join(partners)}) is in the {split!r} "
                     "split")


def default_dataset(sessions: int = 200, seed: int = 0, config: GeneratorConfig | None = None,
                    cache_dir: str | os.PathLike | None = None, workers: int | None = None
                    ) -> Path:
    """The folder of the synthetic data set with these parameters, generated on first use.

    A second call with the same parameters only checks that the folder is complete.
    """
    cfg = config or GeneratorConfig()
    root = Path(cache_dir) if cache_dir is not None else cache_root() / "sessions"
    key = dataset_key(sessions, seed, cfg)
    final = root / key
    if (final / "manifest.json").is_file():
        return final
    if simd := active_above_v3():
        warnings.warn(f"numpy was imported before hrc_sim and runs its {', '.join(simd)} loops:"
                      f" the data set {key} will differ from the one every x86-64-v3 CPU"
                      f" generates; import hrc_sim first or set {VARIABLE}="
                      f"'{' '.join(ABOVE_V3)}'", stacklevel=2)
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{key}.", dir=root))
    try:
        generate_sessions(sessions, seed, tmp, cfg, workers)
        manifest = {"key": key, "sessions": sessions, "seed": seed, "schema": SCHEMA,
                    "generator_version": GENERATOR_VERSION, "config": cfg.as_dict(),
                    "numpy": np.__version__, "fingerprint": fingerprint(tmp)}
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
        if final.exists():  # an incomplete leftover (no manifest) or a racing process
            if (final / "manifest.json").is_file():
                return final
            shutil.rmtree(final)
        os.replace(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


NOVEL_SEED = 1018
"""Data-set seed of the novel partners' sessions (not the default set's 0: other random
streams, and another cache key)."""
NOVEL_SESSIONS_PER_PARTNER = 25
"""Sessions per novel partner, as many as a test partner has in the default set (200 / 8)."""


def novel_config(motion: str = DEFAULT_MOTION) -> GeneratorConfig:
    """The default generator settings, in motion style ``motion``, with the novel partners
    taking turns."""
    return GeneratorConfig(partners=tuple(p.pid for p in NOVEL_PARTNERS), motion=motion)


def novel_dataset(cache_dir: str | os.PathLike | None = None, workers: int | None = None,
                  motion: str = DEFAULT_MOTION) -> Path:
    """The folder of the novel partners' sessions (``p8``..``p11``, 25 each, seed
    :data:`NOVEL_SEED`, motion style ``motion``), generated and cached on first use like
    :func:`default_dataset`."""
    return default_dataset(NOVEL_SESSIONS_PER_PARTNER * len(NOVEL_PARTNERS), NOVEL_SEED,
                           novel_config(motion), cache_dir, workers)


def session_files(folder: str | os.PathLike, split: str = "all") -> list[Path]:
    """BVH files of a data set folder whose partner belongs to ``split``, sorted by name."""
    partners = set(partners_for_split(split))
    out = []
    for bvh in sorted(Path(folder).glob("session_*.bvh")):
        ann = json.loads(bvh.with_suffix(".json").read_text())
        if ann.get("partner") in partners:
            out.append(bvh)
    return out


def _line_of(text: str, needle: str, occurrence: int = 0) -> int:
    pos = -1
    for _ in range(occurrence + 1):
        pos = text.find(needle, pos + 1)
        if pos < 0:
            return 1
    return text.count("\n", 0, pos) + 1


def validate_annotation(ann: object, src: str, text: str, duration_s: float | None = None,
                        fps: float | None = None) -> dict:
    """Check an annotation against schema 1 and the task model's phase order
    (:func:`hrc_sim.work.task.phase_order_problem`); MocapError ``"<file>:<line>: <problem>"``."""

    def fail(problem: str, needle: str = "{", occurrence: int = 0) -> MocapError:
        return MocapError(f"{src}:{_line_of(text, needle, occurrence)}: {problem}")

    if not isinstance(ann, dict):
        raise fail("the annotation must be a JSON object")
    if ann.get("schema") != SCHEMA:
        raise fail(f"schema {ann.get('schema')!r} is not {SCHEMA}", '"schema"')
    if not TOP_KEYS <= set(ann) <= TOP_KEYS | OPTIONAL_KEYS:
        raise fail(f"keys {sorted(ann)} differ from {sorted(TOP_KEYS)} (and optional "
                   f"{sorted(OPTIONAL_KEYS)})")
    if "placement" in ann:
        try:
            Placement.from_dict(ann["placement"])
        except (KeyError, TypeError, ValueError, IndexError):
            raise fail("placement must be {\"offset\": [x, y], \"heading_deg\": h}",
                       '"placement"') from None
    if fps is not None and abs(float(ann["fps"]) - fps) > 1e-3 * fps:
        raise fail(f"fps {ann['fps']} does not match the clip's {fps:g}", '"fps"')
    phases = ann["phases"]
    if not isinstance(phases, list) or not phases:
        raise fail("no phases", '"phases"')
    prev_event = 0.0
    for i, ph in enumerate(phases):
        if not isinstance(ph, dict) or set(ph) != PHASE_KEYS:
            raise fail(f"phase {i}: keys must be {sorted(PHASE_KEYS)}", '"kind"', i)
        if ph["kind"] not in KINDS:
            raise fail(f"phase {i}: unknown kind {ph['kind']!r}", '"kind"', i)
        truth = ph["truth"]
        if not isinstance(truth, dict) or set(truth) != TRUTH_KEYS:
            raise fail(f"phase {i}: truth keys must be {sorted(TRUTH_KEYS)}", '"truth"', i)
        if truth["box_type"] not in (1, 2) or truth["position"] not in ("L", "R") or \
                truth["next"] not in ("bubble", "wrap"):
            raise fail(f"phase {i}: bad truth {truth}", '"truth"', i)
        try:
            start, end, event = (float(ph[k]) for k in ("start_s", "end_s", "event_s"))
        except (TypeError, ValueError):
            raise fail(f"phase {i}: times must be numbers", '"kind"', i) from None
        if abs(start - prev_event) > 1e-6:
            raise fail(f"phase {i}: start_s {start} is not the previous event {prev_event}",
                       '"start_s"', i)
        if not start < event <= end:
            raise fail(f"phase {i}: times must satisfy start_s < event_s <= end_s "
                       f"({start}, {event}, {end})", '"start_s"', i)
        if duration_s is not None and end > duration_s + 1e-6:
            raise fail(f"phase {i}: end_s {end} is after the clip's end {duration_s:g}",
                       '"end_s"', i)
        prev_event = event
    problem = phase_order_problem([ph["kind"] for ph in phases],
                                  [ph["truth"]["next"] for ph in phases])
    if problem is not None:
        i, what = problem
        raise fail(f"phase {i} ({phases[i]['kind']}): {what}", '"kind"', i)
    return ann


def load_session(bvh_path: str | os.PathLike) -> tuple[Clip, dict]:
    """A session's clip and its validated annotation (the ``.json`` beside the ``.bvh``); a
    recording's clip is moved into the cell by its annotation's ``placement``.

    Raises:
        MocapError: a bad BVH or annotation (one line, naming the file and line).
    """
    bvh_path = Path(bvh_path)
    js = bvh_path.with_suffix(".json")
    clip = read_bvh(bvh_path)
    try:
        text = js.read_text()
    except OSError as e:
        raise MocapError(f"{js}:0: cannot read the annotation: {e.strerror}") from None
    try:
        ann = json.loads(text)
    except json.JSONDecodeError as e:
        raise MocapError(f"{js}:{e.lineno}: invalid JSON: {e.msg}") from None
    ann = validate_annotation(ann, str(js), text, clip.duration_s, clip.fps)
    if "placement" in ann:
        clip = place_clip(clip, Placement.from_dict(ann["placement"]))
    return clip, ann

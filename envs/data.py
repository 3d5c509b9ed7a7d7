"""Sessions for the env: the default synthetic data set, or a folder of BVH + annotation files.

Split by partner so that test partners are never trained on: the generator's partners have a
fixed split (:func:`hrc_sim.human.mocap.partners_for_split`); for a folder of other partners, the
sorted partner ids' last quarter (at least one) is the test split. The split "novel" is the
novel partners' own data set (:func:`hrc_sim.human.mocap.dataset.novel_dataset`; in a folder of
sessions, the sessions of those partner ids).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

from hrc_sim.envs.episodes import Session
from hrc_sim.human.mocap.styles import DEFAULT_MOTION
from hrc_sim.util.atomic import atomic_path
from hrc_sim.util.cli import progress_bar
from hrc_sim.util.pool import fill_in_workers

SPLITS = ("train", "test", "all", "novel")


class DataError(ValueError):
    """A data folder is missing, empty, or has no session of the requested split."""


def _partner_of(json_path: Path) -> str:
    try:
        return str(json.loads(json_path.read_text())["partner"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise DataError(f"{json_path}: cannot read the partner id ({exc})") from None


def split_partners(partners: list[str], split: str) -> set[str]:
    """The partner ids that belong to ``split``."""
    from hrc_sim.human.mocap import partners_for_split

    if split == "all":
        return set(partners)
    known = {p for s in ("train", "test", "novel") for p in partners_for_split(s)}
    if set(partners) <= known:
        return set(partners_for_split(split)) & set(partners)
    ordered = sorted(set(partners))
    n_test = max(1, len(ordered) // 4)
    return set(ordered[-n_test:]) if split == "test" else set(ordered[:-n_test])


_TOLD: set[Path] = set()
"""Folders whose skipped clips were reported already (once per process, not once per split)."""


def session_files(folder: Path) -> list[Path]:
    """The ``.bvh`` files of a folder that have their ``.json`` annotation beside them (the
    generator's ``session_*.bvh``, or a lab's recordings annotated by ``python -m hrc_sim.mocap
    annotate``). The clips without one are skipped, and a note on stderr says how many and
    why (once per folder)."""
    if not folder.is_dir():
        raise DataError(f"{folder}: not a folder of sessions")
    bvhs = sorted(folder.glob("*.bvh"))
    files = [p for p in bvhs if p.with_suffix(".json").is_file()]
    skipped = [p.name for p in bvhs if p not in files]
    if not files:
        why = f" ({len(skipped)} .bvh without one)" if skipped else ""
        raise DataError(f"{folder}: no .bvh with a .json annotation beside it{why}")
    if skipped and folder.resolve() not in _TOLD:
        _TOLD.add(folder.resolve())
        names = ", ".join(skipped[:3]) + (", ..." if len(skipped) > 3 else "")
        print(f"note: {folder}: skipped {len(skipped)} of {len(bvhs)} .bvh files without a "
              f".json annotation beside them ({names}); annotate a recording with python -m "
              "hrc_sim.human.mocap annotate", file=sys.stderr, flush=True)
    return files


def data_folder(data: str | Path | None = None, split: str = "train", sessions: int = 200,
                seed: int = 0, motion: str = DEFAULT_MOTION) -> Path:
    """The folder :func:`load_sessions` reads: ``data``, or the synthetic set of these
    parameters (the novel partners' set for ``split="novel"``), generated on first use."""
    from hrc_sim.human.mocap import GeneratorConfig, default_dataset
    from hrc_sim.human.mocap.dataset import novel_dataset

    if split not in SPLITS:
        raise DataError(f"unknown split {split!r}; expected one of {', '.join(SPLITS)}")
    if data is not None:
        return Path(data)
    if split == "novel":
        return novel_dataset(motion=motion)
    return default_dataset(sessions=sessions, seed=seed, config=GeneratorConfig(motion=motion))


def load_sessions(data: str | Path | None = None, split: str = "train", sessions: int = 200,
                  seed: int = 0, motion: str = DEFAULT_MOTION) -> list[Session]:
    """Load the sessions of ``split`` (the default synthetic set when ``data`` is None, in
    the generator's motion style ``motion``: :mod:`hrc_sim.human.mocap.styles`; for
    ``split="novel"`` the novel partners' set, whatever ``sessions`` and ``seed``)."""
    return load_splits((split,), data, sessions, seed, motion)[0]


def load_splits(splits: tuple[str, ...], data: str | Path | None = None, sessions: int = 200,
                seed: int = 0, motion: str = DEFAULT_MOTION) -> list[list[Session]]:
    """:func:`load_sessions` of each of ``splits``, the new frames of all of them parsed in one
    fill (one start of the workers, not one per split)."""
    from hrc_sim.human.mocap import load_session

    chosen = [_split_files(data, split, sessions, seed, motion) for split in splits]
    _parse_new(list(dict.fromkeys(f for files, _ in chosen for f in files)), " and ".join(splits))
    out = []
    for split, (files, partners) in zip(splits, chosen, strict=True):
        sessions_of = []
        bar = progress_bar(len(files), f"reading {split} sessions", unit="session")
        for f in files:
            frames, fps, phases = _cached_frames(f, load_session)
            sessions_of.append(Session(f.stem, partners[f], fps, frames, phases, str(f)))
            bar.update(1)
        bar.close()
        out.append(sessions_of)
    return out


def _split_files(data: str | Path | None, split: str, sessions: int, seed: int, motion: str
                 ) -> tuple[list[Path], dict[Path, str]]:
    """The BVH files of ``split`` and each one's partner."""
    folder = data_folder(data, split, sessions, seed, motion)
    files = session_files(folder)
    partners = {f: _partner_of(f.with_suffix(".json")) for f in files}
    wanted = split_partners(list(partners.values()), split)
    chosen = [f for f in files if partners[f] in wanted]
    if not chosen:
        raise DataError(f"{folder}: no session of the {split!r} split"
                        + (_too_few(sessions, split, motion)
                           if data is None and split in ("train", "test") else ""))
    return chosen, partners


def _too_few(sessions: int, split: str, motion: str) -> str:
    """Why the synthetic set of ``sessions`` has no session of ``split``: the size it needs."""
    from hrc_sim.human.mocap import GeneratorConfig
    from hrc_sim.human.mocap.dataset import min_sessions

    need = min_sessions(split, GeneratorConfig(motion=motion))
    return f"; the synthetic set needs --sessions {need} or more for one" if sessions < need else ""


def frames_cache_dir() -> Path:
    """Where suit frames parsed from BVH are cached (``$HRC_SIM_CACHE/frames``)."""
    from hrc_sim.human.mocap.dataset import cache_root

    return cache_root() / "frames"


PARSE_PARALLEL_FROM = 8
"""New sessions from which :func:`_parse_new` parses on worker processes."""


def _parse_one(bvh: str) -> None:
    """Worker: one session's frames parsed into the cache."""
    from hrc_sim.human.mocap import load_session

    _cached_frames(Path(bvh), load_session)


def _parse_new(files: list[Path], split: str) -> None:
    """Parse the sessions of ``files`` whose frames are not cached on one worker per core
    (:func:`hrc_sim.util.pool.fill_in_workers`: none for a few); a bad session stops it with
    its own one-line error."""
    todo = [(str(f),) for f in files if not frames_cache_path(f).is_file()]
    fill_in_workers(_parse_one, todo, PARSE_PARALLEL_FROM, f"parsing {split} sessions")


def frames_cache_path(bvh: Path) -> Path:
    """The frame cache file of ``bvh``: a hash of its bytes, its annotation's and the numpy
    version that computes the frames."""
    digest = hashlib.blake2b(bvh.read_bytes(), digest_size=16)
    digest.update(bvh.with_suffix(".json").read_text().encode())
    digest.update(f"numpy {np.__version__}".encode())
    return frames_cache_dir() / f"{digest.hexdigest()}.npz"


def _cached_frames(bvh: Path, load_session) -> tuple[np.ndarray, float, list[dict]]:
    """Suit frames (T, 21, 3) float32 in the cell at 100 fps, their fps, and the phases.

    A recording of another rig, rate or room frame is brought to the suit's joints, the cell
    and 100 fps (:mod:`hrc_sim.human.mocap.suit`); a generated session passes unchanged. Parsing a
    BVH
    and its forward kinematics cost about a second per session, so the result is cached under a
    hash of the BVH's and the annotation's bytes and the numpy version that computes the frames
    (a changed file, or another numpy, reads it again). The annotation is validated against the
    clip on the first read.
    """
    from hrc_sim.human.mocap.dataset import validate_annotation
    from hrc_sim.human.mocap.suit import SUIT_FPS, resample, suit_frames

    ann_path = bvh.with_suffix(".json")
    ann_text = ann_path.read_text()
    cached = frames_cache_path(bvh)
    if cached.is_file():
        try:
            with np.load(cached) as z:
                frames, fps = z["frames"], float(z["fps"])
            ann = validate_annotation(json.loads(ann_text), str(ann_path), ann_text)
            return frames, fps, list(ann["phases"])
        except (OSError, KeyError, ValueError):
            cached.unlink(missing_ok=True)  # a damaged cache entry: read the BVH again
    clip, ann = load_session(bvh)
    frames = suit_frames(clip)
    fps = float(clip.fps)
    if abs(fps - SUIT_FPS) > 1e-6 * SUIT_FPS:
        frames, fps = resample(frames, fps, SUIT_FPS), SUIT_FPS
    frames = frames.astype(np.float32)
    try:
        with atomic_path(cached, suffix=".npz") as tmp:
            np.savez(tmp, frames=frames, fps=np.float64(fps))
    except OSError:
        pass  # a cache that cannot be written only costs the parse next time
    return frames, fps, list(ann["phases"])

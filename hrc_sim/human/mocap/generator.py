"""Synthetic packaging sessions: one continuous BVH clip plus a JSON annotation per session.

Session i of seed S is generated from ``SeedSequence([S, i])`` by partner
``config.partners[i % len(config.partners)]``, so any session can be regenerated alone. The
annotation's schema (phases, events, truth): docs/design.md §7, "The annotation".
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.human.mocap.bvh import write_bvh
from hrc_sim.human.mocap.clip import Clip
from hrc_sim.human.mocap.partners import PARTNERS, partner
from hrc_sim.human.mocap.pose import BodyModel, assemble
from hrc_sim.human.mocap.session import PackagingPlan, PlanKnobs, Planner
from hrc_sim.human.mocap.skeleton import ROKOKO21
from hrc_sim.human.mocap.styles import DEFAULT_MOTION, motion_style
from hrc_sim.util.atomic import write_text_atomic
from hrc_sim.util.cli import progress_bar

SCHEMA = 1
GENERATOR_VERSION = 3
"""Bump when the motion's bytes change, so cached data sets are regenerated (3: products and
smoothing without BLAS, the same bytes on every CPU: :mod:`hrc_sim.human.mocap.rotations`)."""


@dataclass(frozen=True)
class GeneratorConfig:
    """Knobs of the synthetic sessions (all documented; defaults make the default data set).

    Ambiguity knobs (how gradually a choice shows in the motion):

    Attributes:
        fps: frame rate of the clips (the Rokoko suit records at 100 Hz).
        divergence_fraction: share of a walk toward one of two alternatives (box type 1/2, box
            position L/R, sheet/tape) that heads for a point common to both before the paths
            part (0 = diverge at once, 0.9 = only at the end). Each partner adds its own
            offset (``PartnerStyle.divergence``).
        spot_blend: where the person stands: 0 = in the middle between the two alternatives,
            1 = squarely in front of the chosen one (scaled by ``PartnerStyle.spot_blend``).
        reach_commit_fraction: share of a reach (or a box placement) during which the hand
            still heads for the middle of the two alternatives before turning to the chosen one.
        hesitation_prob: chance, per walk with a choice, of a hesitation at the divergence
            point: a slow-down (two thirds) or a feint toward the other alternative (one third);
            scaled by ``PartnerStyle.hesitation``.
        noise_deg: suit noise, standard deviation of the slow rotation noise on pelvis, spine,
            chest, neck, head and clavicles (degrees).
        noise_pos_m: suit noise, standard deviation of the slow position noise on the pelvis
            and the wrist targets (metres); ankle targets get 15 % of it (foot lock).
        motion: the motion style (:mod:`hrc_sim.human.mocap.styles`): "v2", the default, held to
            real mocap (``benchmarks/studies/realism.py``), or "v1", the first style.
            A style never changes the plan: a session's annotation is the same in every style.

    Task knobs:

    Attributes:
        bubble_prob: chance of (another) bubble phase after a box or bubble phase.
        max_bubbles: at most this many bubble phases per box.
        second_box_prob: chance that a session packs two boxes instead of one.
        partners: partner ids taking turns over the sessions.
    """

    fps: float = 100.0
    divergence_fraction: float = 0.5
    spot_blend: float = 0.6
    reach_commit_fraction: float = 0.55
    hesitation_prob: float = 0.15
    noise_deg: float = 0.6
    noise_pos_m: float = 0.003
    bubble_prob: float = 0.7
    max_bubbles: int = 4
    second_box_prob: float = 0.6
    partners: tuple[str, ...] = field(default_factory=lambda: tuple(p.pid for p in PARTNERS))
    motion: str = DEFAULT_MOTION

    def __post_init__(self) -> None:
        motion_style(self.motion)  # an unknown style: one line naming the known ones

    def knobs(self) -> PlanKnobs:
        return PlanKnobs(self.divergence_fraction, self.spot_blend, self.reach_commit_fraction,
                         self.hesitation_prob, self.bubble_prob, self.max_bubbles,
                         self.second_box_prob)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["partners"] = list(self.partners)
        return d

    def key_dict(self) -> dict:
        """:meth:`as_dict` as the data-set cache key hashes it: with the motion style's knobs,
        so a retuned style never reads sessions cached under its old values."""
        d = self.as_dict()
        d["motion_knobs"] = asdict(motion_style(d["motion"]))
        return d


@dataclass
class Session:
    """One generated session.

    Attributes:
        clip: the suit's motion (ROKOKO21 joints, scaled to the partner's size).
        annotation: the JSON annotation (docs/design.md §7, "The annotation").
        objects: world pose of every prop per frame, ``{name: (pos (T, 3), yaw (T,))}``; names
            ``box0``/``box1`` (centre), ``sheet0``.., ``tape``. A prop stands at its start place
            from frame 0 until picked (two boxes of one type share the storage spot).
        diagnostics: IK targets and misses (``l_wrist_target``, ``l_wrist_miss``, ...).
    """

    clip: Clip
    annotation: dict
    objects: dict[str, tuple[np.ndarray, np.ndarray]]
    diagnostics: dict[str, np.ndarray]


def session_rng(seed: int, index: int) -> np.random.Generator:
    """The random generator of session ``index`` of a data set with seed ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(index)]))


def generate_session(index: int, seed: int = 0, config: GeneratorConfig | None = None,
                     layout: Layout = DEFAULT_LAYOUT) -> Session:
    """Generate session ``index`` of the data set with seed ``seed`` (deterministic)."""
    cfg = config or GeneratorConfig()
    rng = session_rng(seed, index)
    style = partner(cfg.partners[index % len(cfg.partners)])
    model = BodyModel.of(ROKOKO21.scaled(style.height))
    start = np.array(layout.human_start, dtype=np.float64)
    mid_storage = 0.5 * (np.array(layout.storage_position(1)) + layout.storage_position(2))
    start_yaw = float(np.arctan2(*(mid_storage[:2] - start)[::-1]) + rng.normal(0, 0.3))
    motion = motion_style(cfg.motion)
    planner = Planner(cfg.fps, style, model, layout, rng, start, start_yaw, motion)
    records = PackagingPlan(planner, cfg.knobs()).run()
    clip, objects, diag = assemble(planner.tl, model, style, planner.objects, rng,
                                   cfg.noise_deg, cfg.noise_pos_m, motion)
    clip.source = f"session_{index:04d}"
    fps = cfg.fps
    phases = []
    for r in records:
        phases.append({
            "kind": r.kind, "start_s": round(r.start / fps, 6), "end_s": round(r.event / fps, 6),
            "event_s": round(r.event / fps, 6),
            "truth": {"box_type": r.box_type, "position": r.position, "next": r.next}})
    annotation = {"schema": SCHEMA, "fps": int(fps) if float(fps).is_integer() else fps,
                  "partner": style.pid, "seed": int(seed), "phases": phases}
    return Session(clip, annotation, objects, diag)


def session_paths(out_dir: Path, index: int) -> tuple[Path, Path]:
    """``out_dir/session_XXXX.bvh`` and ``.json``."""
    return out_dir / f"session_{index:04d}.bvh", out_dir / f"session_{index:04d}.json"


def write_session(session: Session, out_dir: Path, index: int) -> tuple[Path, Path]:
    """Write the BVH and then the JSON of a session (each atomically)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bvh, js = session_paths(out_dir, index)
    write_bvh(session.clip, bvh)
    write_text_atomic(js, json.dumps(session.annotation, indent=1) + "\n")
    return bvh, js


def _job(args: tuple[int, int, GeneratorConfig, str]) -> str:
    index, seed, cfg, out = args
    bvh, _ = write_session(generate_session(index, seed, cfg), Path(out), index)
    return str(bvh)


def generate_sessions(n: int, seed: int, out_dir: str | os.PathLike,
                      config: GeneratorConfig | None = None, workers: int | None = None
                      ) -> list[Path]:
    """Generate and write sessions 0..n-1; returns the BVH paths in index order.

    ``workers`` processes (default: the CPU count, at most n); 1 runs in this process. A
    progress bar (:func:`hrc_sim.util.cli.progress_bar`) counts the sessions written.
    """
    cfg = config or GeneratorConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(i, seed, cfg, str(out)) for i in range(n)]
    workers = min(n, workers or os.cpu_count() or 1)
    with progress_bar(n, "generating sessions", unit="session") as bar:
        if workers <= 1:
            return [_tick(bar, _job(j)) for j in jobs]
        with get_context("fork" if os.name == "posix" else "spawn").Pool(workers) as pool:
            return [_tick(bar, p) for p in pool.imap(_job, jobs, chunksize=1)]


def _tick(bar: Any, bvh: str) -> Path:
    bar.update(1)
    return Path(bvh)

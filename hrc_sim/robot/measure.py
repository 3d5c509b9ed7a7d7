"""Measure YuMi's skill durations in MuJoCo physics: the durations file of the timing rewards.

:func:`measure` runs every skill variant of :data:`hrc_sim.work.timing.SKILL_VARIANTS` over N
jittered trials (:mod:`hrc_sim.robot.episodes`), optionally in worker processes, and summarises
them per variant into a :class:`~hrc_sim.work.timing.DurationTable` (``python -m
hrc_sim.measure`` writes it). The fields and the shipped file: docs/design.md §17.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from hrc_sim.robot.episodes import EpisodeSpec, episode_specs, run_episode
from hrc_sim.robot.guard import SafetyLayer
from hrc_sim.robot.pfl import DEFAULT_SAFETY
from hrc_sim.robot.safety import SafetyMonitor
from hrc_sim.robot.skills import SkillResult, SkillWorld
from hrc_sim.util.cli import progress_bar
from hrc_sim.work.timing import (
    SKILL_VARIANTS,
    DurationTable,
    SkillStats,
    TimingReward,
    fixed_rows,
)


class MeasureError(ValueError):
    """The measurement cannot produce a valid durations file (e.g. a variant never succeeded)."""


@dataclass
class Measurement:
    """What :func:`measure` returns.

    Attributes:
        table: the durations (what the file holds).
        results: every trial's result, by variant.
        wall_s: wall-clock time of the whole measurement.
        sim_s: simulated time of all episodes together (including each episode's short settle).
    """

    table: DurationTable
    results: dict[str, list[SkillResult]]
    wall_s: float
    sim_s: float

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.inf


_WORLD: SkillWorld | None = None


def _init_worker(safety: str = DEFAULT_SAFETY) -> None:
    """The worker's skill world; ``safety="pfl"``: the safety layer governs its paths (the
    scene has no person, so the layer never intervenes: the durations stay as without it)."""
    global _WORLD
    _WORLD = SkillWorld()
    if safety == "pfl":
        _WORLD.governor = SafetyLayer(SafetyMonitor(_WORLD.model, _WORLD.data))
        _WORLD.executor.use(_WORLD.governor)


def _run(args: tuple[EpisodeSpec, int]) -> tuple[dict[str, SkillResult], float]:
    assert _WORLD is not None
    spec, seed = args
    out = run_episode(_WORLD, spec, seed)
    return out, float(_WORLD.data.time)


def _episodes(specs: Sequence[EpisodeSpec], seed: int, jobs: int, safety: str = DEFAULT_SAFETY,
              ) -> Iterator[tuple[dict[str, SkillResult], float]]:
    if jobs <= 1:
        _init_worker(safety)
        for spec in specs:
            yield _run((spec, seed))
        return
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(jobs, initializer=_init_worker, initargs=(safety,)) as pool:
        yield from pool.imap(_run, [(s, seed) for s in specs], chunksize=2)


def measure(trials: int = 20, seed: int = 0, jobs: int = 1, progress: bool = True,
            safety: str = DEFAULT_SAFETY) -> Measurement:
    """Run all measurement episodes and summarise them per variant.

    Raises:
        MeasureError: a variant had no successful trial (there would be no duration to write).
    """
    specs = episode_specs(trials)
    results: dict[str, list[SkillResult]] = {v: [] for v in SKILL_VARIANTS}
    t0 = time.perf_counter()
    sim_s = 0.0
    bar = progress_bar(len(specs), "measuring skills", "episode", progress, delay=0.0)
    for out, sim in _episodes(specs, seed, jobs, safety):
        for variant, result in out.items():
            results[variant].append(result)
        sim_s += sim
        bar.update()
    bar.close()
    wall = time.perf_counter() - t0
    skills = {v: summarize(v, rs) for v, rs in results.items()}
    table = DurationTable(seed=seed, trials=trials, skills=skills)
    return Measurement(table, results, wall, sim_s)


def summarize(variant: str, results: Sequence[SkillResult]) -> SkillStats:
    """Statistics of one variant's trials (see the module docstring)."""
    ok = [r for r in results if r.success]
    if not ok:
        reasons = "; ".join(sorted({r.reason for r in results}))[:300]
        raise MeasureError(f"{variant}: no successful trial out of {len(results)} ({reasons})")
    d = [r.duration_s for r in ok]
    mean = sum(d) / len(d)
    std = math.sqrt(sum((x - mean) ** 2 for x in d) / (len(d) - 1)) if len(d) > 1 else 0.0
    return SkillStats(
        mean_s=round(mean, 4), std_s=round(std, 4), min_s=round(min(d), 4),
        max_s=round(max(d), 4), trials=len(results), successes=len(ok),
        lower_bound_s=round(sum(r.lower_bound_s for r in ok) / len(ok), 4),
        max_speed_ratio=round(max(r.max_speed_ratio for r in results), 4))


def format_durations(table: DurationTable) -> str:
    """The durations table as text."""
    lines = [f"skill durations (simulated s; {table.trials} trials per variant, seed {table.seed})",
             f"{'variant':<18} {'ok':>7} {'mean':>6} {'std':>6} {'min':>6} {'max':>6} "
             f"{'bound':>6} {'speed':>6}"]
    for v in SKILL_VARIANTS:
        s = table.skills[v]
        lines.append(f"{v:<18} {s.successes:>3}/{s.trials:<3} {s.mean_s:6.2f} {s.std_s:6.2f} "
                     f"{s.min_s:6.2f} {s.max_s:6.2f} {s.lower_bound_s:6.2f} "
                     f"{s.max_speed_ratio:6.2f}")
    lines.append("bound = time-optimal traversal of the same joint path at the axis speed "
                 "limits; speed = max |qvel| / limit")
    return "\n".join(lines)


def format_rewards(table: DurationTable) -> str:
    """The fixed (paper Table 1) and timing-derived reward tables side by side."""
    timing = TimingReward(table).rows()
    lines = ["caps in s; fixed: sign * min(t_b, cap); timing: sign * cap - max(T_first - t_b, 0)",
             f"{'phase':<7} {'robot outcome':<27} {'sign':>4} {'fixed':>6} {'timing':>7} "
             f"{'diff':>6}"]
    for f, t in zip(fixed_rows(), timing, strict=True):
        lines.append(f"{f.phase:<7} {f.robot:<27} {f.sign:>+4d} {f.cap_s:6.2f} {t.cap_s:7.2f} "
                     f"{t.cap_s - f.cap_s:+6.2f}")
    return "\n".join(lines)

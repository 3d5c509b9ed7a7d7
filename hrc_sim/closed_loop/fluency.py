"""Hoffman's fluency metrics of closed-loop runs, and the decision times of a phase."""

from __future__ import annotations

import numpy as np

from hrc_sim.closed_loop.records import ClosedLoopError, PhaseRun
from hrc_sim.work.task import DECISION_FRAMES, decision_frames


def fluency(phases: list[tuple[float, PhaseRun]]) -> dict[str, float]:
    """Hoffman's (2019) fluency metrics over a session's phases, as shares of the task time.

    Args:
        phases: ``(phase start_s, run)`` for each played phase of one session.

    The task model behind the shares (the recording never waits, so the waits are modelled):
    phases follow each other; in phase j the person works from its start to its event (*human
    active*: the recorded motion until the barcode read, the sheet placed, the tape picked up)
    and then waits until the robot's program for the phase has ended (*human idle*), since the
    next step needs the robot's result (the item in the box, the box lifted). The phase lasts
    ``max(completion, event) - start``; T is the sum. The robot is *active* while it executes a
    skill (wrong ones and undoing included) and idle while at home or holding still for the
    event.

    Returns:
        ``H-IDLE`` (person waiting), ``R-IDLE`` (robot idle), ``C-ACT`` (both active),
        ``F-DEL`` (functional delay: summed gaps from the person's finishing (the event) to
        the robot starting its next skill, where the robot was idle then; the person starts
        the next phase as soon as the robot is done, so the other direction adds none), each
        a share of T; ``T_s`` and ``human_wait_s`` in seconds.
    """
    total = wait = robot = both = delay = 0.0
    for start, run in phases:
        event = run.event_s if run.event_s is not None else start
        end = max(run.completion_s, event)
        total += end - start
        wait += end - event
        skills = [a for a in run.activities if a.kind != "wait"]
        for a in skills:
            lo, hi = max(a.start_s, start), min(a.end_s, end)
            robot += max(hi - lo, 0.0)
            both += max(min(hi, event) - lo, 0.0)
        busy_at_event = any(a.start_s <= event < a.end_s for a in skills)
        later = [a.start_s for a in skills if a.start_s >= event]
        if not busy_at_event and later:
            delay += min(later) - event
    if total <= 0:
        raise ClosedLoopError("fluency: no task time (no phase played)")
    return {"H-IDLE": wait / total, "R-IDLE": 1.0 - robot / total, "C-ACT": both / total,
            "F-DEL": delay / total, "T_s": total, "human_wait_s": wait}


def decision_times(phase: dict, fps: float, frames: int = DECISION_FRAMES) -> np.ndarray:
    """Clip times of a phase's decisions (the grid of :func:`hrc_sim.work.task.decision_frames`, as
    :func:`envs.episodes.build_episodes` makes them)."""
    return decision_frames(float(phase["start_s"]), float(phase["event_s"]), fps,
                           every=frames) / fps

"""What the closed loop reports: the activity intervals, the per-step tick, the phase run."""

from __future__ import annotations

import dataclasses

from hrc_sim.robot.safety import SafetyFigures

PHASE_EVENTS = {"box": ("barcode_read",), "bubble": ("sheet_placed", "tape_picked"),
                "wrap": ("sheet_placed", "tape_picked")}
"""The events that close a phase: what the reactive plan waits for (after the box phase, the
robot does not know which of the two comes)."""
REACTIVE = "reactive"
EVENT_TIMEOUT_S = 15.0  # s after the annotated event: the phase's event never came
PROGRAM_TIMEOUT_S = 40.0  # s after the start: a program that never ends


class ClosedLoopError(ValueError):
    """A phase that cannot be played closed loop (bad index, a skill that failed, no event)."""


@dataclasses.dataclass(frozen=True)
class Activity:
    """One interval of one agent's activity (clip seconds).

    Attributes:
        agent: ``"robot"`` or ``"human"``.
        kind: the robot's skill (``ready``, ``place``, ``reroute``, ``return``, ``lift``,
            ``unlift``) or ``"wait"`` (holding still for the event); for the person, the
            phase kind (``box``, ``bubble``, ``wrap``).
        start_s, end_s: the interval.
    """

    agent: str
    kind: str
    start_s: float
    end_s: float


@dataclasses.dataclass(frozen=True)
class Tick:
    """The world after one control step: what a renderer overlays.

    Attributes:
        time_s: clip time.
        phase_index, phase_kind: the phase being played.
        action: the action the robot is committed to (``"wait"`` while none; the reactive
            plan's action once it takes over).
        skill: the skill running now (``None`` while the robot holds still or is idle).
        node_status: the value-function node's status (``TreeController`` only; else None).
        event: the phase's event once it has come (``barcode_read``, ...), else None.
        done: the robot's program for this phase has ended.
        saved_s: time saved against the reactive plan once ``done`` and the reactive
            completion is known (``begin(..., reactive_completion_s=...)``), else None.
        separation_m: robot-person distance now (m; None: farther than the safety monitor's
            horizon, 1 m).
        protective_m: ISO/TS 15066 protective separation distance at the TCP speed now (m;
            None while far).
        contact_force_n: normal force of a robot-person contact now (N; None: no contact).
        guard: the safety layer's state (``free``, ``limited to v m/s for R``, ``holding for
            the person``, ``backing away from the person``; None: the layer is off).
    """

    time_s: float
    phase_index: int
    phase_kind: str
    action: str
    skill: str | None
    node_status: str | None
    event: str | None
    done: bool
    saved_s: float | None
    separation_m: float | None = None
    protective_m: float | None = None
    contact_force_n: float | None = None
    guard: str | None = None


@dataclasses.dataclass
class PhaseRun:
    """What one closed-loop run of a phase produced.

    Attributes:
        phase_index, phase_kind: the phase.
        action: the committed action (``reactive`` when none was taken before the event).
        start_s: clip time the run began (the decision time of a proactive run).
        decision_s: when the robot committed (None: never before the event).
        event_s: physics time of the phase's event (None if it never came).
        event_kind: which event it was.
        completion_s: physics time the robot's program ended (the phase is complete).
        activities: the robot's intervals (skills and waits) in time order.
        sim_s: simulated seconds.
        safety: separation and contact figures of the run
            (:class:`~hrc_sim.robot.safety.SafetyFigures`).
        holds: the safety layer's holds for the person while moving, (start, length) in s.
    """

    phase_index: int
    phase_kind: str
    action: str
    start_s: float
    decision_s: float | None
    event_s: float | None
    event_kind: str | None
    completion_s: float
    activities: list[Activity]
    sim_s: float
    safety: SafetyFigures | None = None
    holds: list[tuple[float, float]] = dataclasses.field(default_factory=list)

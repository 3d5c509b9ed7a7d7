"""The safety layer's holds and slowdowns predicted without physics: swept tool against the person.

The person's motion does not depend on the robot, so in one phase of one session a skill's end is
a function of its start alone. :class:`PhaseClock` computes it for every start on a 40 ms grid at
once, from the skill's swept tool (:mod:`hrc_sim.robot.sweep`) against the person's capsules
(:mod:`hrc_sim.human.mocap.capsules`), the PFL cap slowing it (:mod:`hrc_sim.robot.slowdowns`);
:func:`program_delay` chains the skills of the robot's program for an action into the
completion time the layer costs; :class:`SafeTimingReward` takes that off the timing rewards.
The rules kept and those left out: docs/design.md §19.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hrc_sim.robot import contact_forecast as cf
from hrc_sim.robot import slowdowns
from hrc_sim.robot.pfl import SafetyConfig
from hrc_sim.robot.sweep import FRAME_S, SweptSkill, placed_variant
from hrc_sim.work.task import ACTIONS, PhaseKind, Truth
from hrc_sim.work.timing import (
    TimingReward,
    place_variant,
    ready_variant,
    reroute_variant,
    return_variant,
)

MODEL_VERSION = 3
"""Bumped when the rules below change (a key of the env's reward cache)."""
GRID_S = 0.04
"""The model's time step: the layer's check stride (20 physics steps of 2 ms)."""
HOLD_COST_S = 0.1
"""What a hold costs beyond its length: the rate's ramp down and up again (``ramp_s``)."""
CLEAR_AFTER_S = {"box": 0.54, "bubble": 0.19, "wrap": 0.19}
"""Per phase: how long after its event the person is beyond the back-off clearance (and the
resume margin) of an arm that backed away while it waited, so that the arm comes back: in the
referee's runs within 0.03 s of these in all 64 (wrap: no such run; the bubble's)."""
EVADE_RETURN_S = 0.53
"""The arm's way back from its evasion (``evade_share`` of the way home) onto its path, with
the rate's ramps: 0.63-0.65 s in the referee's runs, less the carry's settling the sweeps hold."""
STAY_REJOIN_S = 0.3
"""Where backing along the carry gains nothing, the arm leaves its path at the pose it waits at:
what its way back costs beyond :data:`EVADE_RETURN_S` (0.2-0.5 s in the referee's runs)."""
FAR_M = 0.6
"""Frames whose person is this far from a skill's whole sweep are not checked sample by sample
(beyond every clearance of the layer, the widest 0.48 m)."""
CHUNK = 8
"""Grid samples of a sweep bounded together where the far frames are skipped
(:meth:`PhaseClock._gaps`)."""
WINDOW_AFTER_S = 16.0
"""The clock's window runs this long past the event: the longest program after it (a return, a
ready and a place, about 9.5 s) and its holds; later starts are not held."""
REACTIVE_LEAD_S = 0.3
"""The reactive program starts this long before the event (the physics referee's, envs.physics)."""
EVENT_LAG_S = {"box": 0.01, "bubble": 0.01, "wrap": 0.11}
"""Per phase: how long after the annotation's event the referee's robot starts what the event
asks for (its first skill after the event, median of 600 played trials; in the wrap phase the
referee sees the tape picked up 0.1 s after the annotation does)."""


def capsule_terms(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, ...]:
    """The per-frame terms of :func:`sphere_capsule_gaps` for capsules ``a``-``b`` ((T, C, 3)),
    capsule-major ((C, T, ...)): start, axis, |axis|^2, start.axis, |start|^2."""
    a2 = np.ascontiguousarray(a.transpose(1, 0, 2))
    ab = np.ascontiguousarray((b - a).transpose(1, 0, 2))
    return a2, ab, np.maximum((ab * ab).sum(2), 1e-12), (a2 * ab).sum(2), (a2 * a2).sum(2)


def capsule_gaps(spheres: np.ndarray, terms: tuple[np.ndarray, ...],
                 radius: np.ndarray) -> np.ndarray:
    """(K, S, C, T) float32: the gap (m) of each sample's each sphere (``spheres`` (K, S, 4))
    to each capsule at each frame, from :func:`capsule_terms` (the frames' terms computed once
    for every set of spheres)."""
    a2, ab, ab2, a2ab, a2sq = terms
    k_n, s_n = spheres.shape[:2]
    c_n, t_n = ab2.shape
    c = spheres[:, :, :3].reshape(-1, 3).astype(np.float32)  # (KS, 3)
    # |c - a - t ab|^2 with t = clip((c - a).ab / |ab|^2): every term a matrix product
    ab2, a2sq = ab2.reshape(-1), a2sq.reshape(-1)
    cab = c @ ab.reshape(-1, 3).T - a2ab.reshape(-1)  # (c - a).ab, (KS, CT)
    t = np.clip(cab / ab2, 0.0, 1.0)
    sq = (c * c).sum(1)[:, None] - 2.0 * (c @ a2.reshape(-1, 3).T) + a2sq \
        - 2.0 * t * cab + t * t * ab2
    gap = np.sqrt(np.maximum(sq, 0.0)).reshape(k_n, s_n, c_n, t_n)
    gap -= radius[:, None]
    gap -= spheres[:, :, 3, None, None]
    return gap


def terms_gaps(spheres: np.ndarray, terms: tuple[np.ndarray, ...],
               radius: np.ndarray) -> np.ndarray:
    """:func:`sphere_capsule_gaps` from :func:`capsule_terms`: :func:`capsule_gaps`, the
    smallest over spheres and capsules."""
    return capsule_gaps(spheres, terms, radius).min(axis=(1, 2)).astype(np.float32)


def sphere_capsule_gaps(spheres: np.ndarray, a: np.ndarray, b: np.ndarray,
                        radius: np.ndarray) -> np.ndarray:
    """The smallest gap (m) between each sample's spheres and each frame's capsules.

    Args:
        spheres: (K, S, 4) centres and radii; ``a``, ``b``: (T, C, 3) capsule ends;
            ``radius``: (C,).

    Returns:
        (K, T) float32: min over spheres and capsules of surface distance (negative inside).
    """
    return terms_gaps(spheres, capsule_terms(a, b), radius)


def _ahead_min(gaps: np.ndarray, ahead: int) -> np.ndarray:
    """Row k: the min of rows k .. k + ``ahead`` (the stretch of path the layer checks)."""
    out = gaps.copy()
    for j in range(1, ahead + 1):
        np.minimum(out[:-j], gaps[j:], out=out[:-j])
    return out


def finish_frames(blocked: np.ndarray, bound: int, cost: float,
                  rate: np.ndarray | None = None, held: np.ndarray | None = None) -> np.ndarray:
    """``F[t]``: the grid frame a skill started at grid frame ``t`` ends at (float), from
    ``blocked`` (K, T): the layer holds at sample k in frame t. A hold lasts until the first
    frame unblocked, at most ``bound`` frames, and costs ``cost`` frames more; past the last
    frame nothing blocks. ``rate`` (K, T): the share of a sample the arm covers in a frame
    (the PFL cap; None: 1), so a sample begun at frame s ends where the rates from s sum to 1.
    ``held`` (K, T): where a hold, once begun, goes on (the resume margin; None: ``blocked``)."""
    k_n, t_n = blocked.shape
    ar = np.arange(t_n)
    free = np.where(~(blocked if held is None else held), ar, t_n)
    first = np.minimum.accumulate(free[:, ::-1], axis=1)[:, ::-1]  # first released frame >= t
    begin = np.where(blocked, np.minimum(first, ar + bound), ar)
    extra = np.where(begin > ar, cost, 0.0)  # held: the hold's cost
    f = np.arange(t_n + 1, dtype=np.float64)  # F after the last sample: it ends where it is
    grid = np.arange(t_n + 1, dtype=np.float64)
    for k in range(k_n - 1, -1, -1):
        if rate is None:
            done = begin[k] + 1.0
        else:
            done = sample_ends(rate[k])[np.minimum(begin[k], t_n)]
        f[:t_n] = np.interp(done, grid, f) + np.maximum(done - t_n, 0.0) + extra[k]
        f[t_n] = f[t_n] + 1.0
    return f


def sample_ends(rate: np.ndarray) -> np.ndarray:
    """(T + 1,): where a sample begun at each frame ends (float frame), the arm covering
    ``rate[t]`` of it in frame t (1 past the last frame)."""
    t_n = len(rate)
    cum = np.concatenate([[0.0], np.cumsum(rate, dtype=np.float64)])  # covered before frame t
    goal = cum[:t_n] + 1.0
    j = np.searchsorted(cum, goal, side="left")  # first frame boundary at or past the goal
    inside = j <= t_n
    jj = np.minimum(j, t_n)
    prev = np.maximum(jj - 1, 0)
    step = np.maximum(cum[jj] - cum[prev], 1e-12)
    out = np.where(inside, prev + (goal - cum[prev]) / step, t_n + (goal - cum[t_n]))
    return np.concatenate([out, [t_n + 1.0]])


@dataclass
class PhaseClock:
    """The end time of each skill variant from any start time, in one phase window of one
    session (see the module docstring).

    Args:
        sweeps: every variant's swept tool.
        capsules: ``(a, b, radius)`` of the person over the session's frames at ``fps``.
        fps: the suit's frame rate.
        window: (first, last) clip seconds the skills may run in.
        config: the layer's clearances and bound.
    """

    grid_s: ClassVar[float] = GRID_S
    sweeps: Mapping[str, SweptSkill]
    capsules: tuple[np.ndarray, np.ndarray, np.ndarray]
    fps: float
    window: tuple[float, float]
    config: SafetyConfig = SafetyConfig()

    def __post_init__(self) -> None:
        a, b, r = self.capsules
        t0, t1 = self.window
        self._n = max(int(math.ceil((t1 - t0) / GRID_S)), 1)
        idx = np.clip(np.round((t0 + GRID_S * np.arange(self._n)) * self.fps).astype(int),
                      0, len(a) - 1)
        self._a, self._b, self._r = a[idx], b[idx], r
        centre = (a[idx] + b[idx]) / 2.0
        before = (a[np.maximum(idx - 1, 0)] + b[np.maximum(idx - 1, 0)]) / 2.0
        self._person_v = np.linalg.norm(centre - before, axis=2).T * self.fps  # (C, T)
        self._rates: dict[str, np.ndarray] = {}
        self._terms = capsule_terms(self._a, self._b)
        self._ends: dict[str, np.ndarray] = {}
        self._ahead: dict[str, np.ndarray] = {}
        self._tool: dict[str, np.ndarray] = {}
        self.memo: dict[object, object] = {}
        """Caches of the models built on this clock (:mod:`hrc_sim.robot.contact_forecast`)."""
        self._waits: dict[str, np.ndarray] = {}
        self._stride = max(1, int(round(GRID_S / FRAME_S)))

    def _frame(self, t: float) -> float:
        return (t - self.window[0]) / GRID_S

    def _gaps(self, spheres: np.ndarray) -> np.ndarray:
        """:func:`sphere_capsule_gaps`, chunk by chunk of :data:`CHUNK` samples, on the frames
        where the person comes within :data:`FAR_M` of the chunk's bounding sphere; elsewhere
        that bound's gap (at least :data:`FAR_M`, beyond every threshold the model compares a
        gap with, so every verdict is the exact gaps'; a sub-block of the matrix products gives
        the same bits)."""
        out = np.empty((len(spheres), len(self._a)), np.float32)
        terms = self._terms
        for lo in range(0, len(spheres), CHUNK):
            part = spheres[lo:lo + CHUNK]
            centre = part[:, :, :3].reshape(-1, 3).mean(axis=0)
            reach = float((np.linalg.norm(part[:, :, :3] - centre, axis=2)
                           + part[:, :, 3]).max())
            bound = terms_gaps(np.array([[[*centre, reach]]], np.float32), terms, self._r)[0]
            near = np.flatnonzero(bound < FAR_M)
            out[lo:lo + CHUNK] = bound
            if len(near):
                out[lo:lo + CHUNK, near] = terms_gaps(
                    part, tuple(x[:, near] for x in terms), self._r)
        return out

    def wait_gap(self, variant: str) -> np.ndarray:
        """(T,) the person's gap to the tool at the end of ``variant`` (where it waits)."""
        if variant not in self._waits:
            self._waits[variant] = self._gaps(self.sweeps[variant].spheres[-1:])[0]
        return self._waits[variant]

    def tool_gap(self, variant: str) -> np.ndarray:
        """(K, T): the person's gap to the tool at each grid sample of ``variant``, at each
        frame."""
        if variant not in self._tool:
            self._tool[variant] = self._gaps(self.sweeps[variant].spheres[::self._stride])
        return self._tool[variant]

    def ahead_gap(self, variant: str) -> np.ndarray:
        """(K, T): the person's gap to the tool along the stretch of ``variant`` the layer
        checks from each sample (``lookahead_s``), at each frame."""
        if variant not in self._ahead:
            ahead = max(1, int(round(self.config.lookahead_s / GRID_S)))
            self._ahead[variant] = _ahead_min(self.tool_gap(variant), ahead)
        return self._ahead[variant]

    def pfl_rate(self, variant: str) -> np.ndarray:
        """(K, T): the path rate the PFL cap leaves at each grid sample of ``variant``, at
        each frame (:func:`hrc_sim.robot.slowdowns.pfl_rate`; 1 where the person is beyond
        every cap)."""
        if variant not in self._rates:
            spheres = self.sweeps[variant].spheres
            rate = np.ones((len(spheres[::self._stride]), len(self._a)), np.float32)
            near = np.flatnonzero(self.tool_gap(variant).min(axis=0)
                                  < slowdowns.free_beyond_m(self.config))
            if len(near):
                gaps = capsule_gaps(spheres[::self._stride],
                                    tuple(x[:, near] for x in self._terms), self._r)
                rate[:, near] = slowdowns.pfl_rate(
                    gaps, slowdowns.tool_speeds(spheres, self._stride),
                    self._person_v[:, near], self.config)
            self._rates[variant] = slowdowns.ramped(rate, GRID_S / self.config.ramp_s)
        return self._rates[variant]

    def _finish(self, variant: str, waits: bool) -> np.ndarray:
        key = f"{variant}:{waits}"
        if key not in self._ends:
            cfg, sw = self.config, self.sweeps[variant]
            ahead = self.ahead_gap(variant)
            blocked = ahead < cfg.yield_clearance_m  # a hold begins
            held = ahead < cfg.yield_clearance_m + cfg.resume_margin_m  # and goes on
            if waits:  # it does not go to wait where the person works
                last = sw.last_path[::self._stride, None]
                gap = self.wait_gap(variant)[None, :]
                blocked = blocked | (last & (gap < cfg.wait_clearance_m))
                held = held | (last & (gap < cfg.wait_clearance_m + cfg.resume_margin_m))
            bound = int(round(cfg.hold_max_s / GRID_S))
            self._ends[key] = finish_frames(blocked, bound, HOLD_COST_S / GRID_S,
                                            self.pfl_rate(variant), held)
        return self._ends[key]

    def end(self, variant: str, start_s: float, waits: bool = False) -> float:
        """When ``variant`` started at ``start_s`` ends (clip s), holds included; ``waits``:
        the robot will wait for the person's event where it ends (it holds the path there
        while that pose is within the wait clearance of the person)."""
        f = self._finish(variant, waits)
        x = self._frame(start_s)
        if x >= len(f) - 1:  # past the window: nobody holds it
            return start_s + self.nominal(variant)
        i = max(int(math.floor(x)), 0)
        return self.window[0] + GRID_S * (f[i] + (x - i)) + (
            self.nominal(variant) - GRID_S * math.ceil(len(self.sweeps[variant].spheres)
                                                     / self._stride))

    def nominal(self, variant: str) -> float:
        """The variant's swept duration (nobody near)."""
        return self.sweeps[variant].duration_s

    def rejoin(self, phase: PhaseKind, variant: str, wait_s: float, event_s: float) -> float:
        """Seconds from the event until the robot that waited at the end of ``variant`` (from
        ``wait_s``) and backed away is back where it waited (0 if it did not back away): the
        person clears the arm (:data:`CLEAR_AFTER_S`), the arm comes back from its evasion
        (:data:`EVADE_RETURN_S`) and replays the carry it backed along; where the way back did
        not gain when the person first came within the wait clearance, it left the path where it
        waited (:data:`STAY_REJOIN_S`)."""
        if not self.backed_away(variant, event_s):
            return 0.0
        g, cfg = self.tool_gap(variant), self.config
        k = g.shape[0] - 1
        back = max(k - max(1, int(round(cfg.lookahead_s / GRID_S))), 0)
        i0 = max(int(round(self._frame(wait_s))), 0)
        i1 = min(int(round(self._frame(event_s))) + 1, g.shape[1])
        near = np.flatnonzero(g[k, i0:i1] < cfg.wait_clearance_m)
        gains = not len(near) or bool(g[back, i0 + near[0]] > g[k, i0 + near[0]])
        carry = float(self.sweeps[variant].last_path.sum()) * FRAME_S
        return CLEAR_AFTER_S[phase] + EVADE_RETURN_S + (carry if gains else STAY_REJOIN_S)

    def backed_away(self, variant: str, at_s: float) -> bool:
        """The person within the wait clearance of the pose ``variant`` ends at, at ``at_s``:
        the robot waiting there has backed away and must come back."""
        g = self.wait_gap(variant)
        i = int(round(self._frame(at_s)))
        cfg = self.config
        return 0 <= i < len(g) and bool(g[i] < cfg.wait_clearance_m + cfg.resume_margin_m)


def program_end(clock: PhaseClock | None, sweeps: Mapping[str, SweptSkill], phase: PhaseKind,
                truth: Truth, action: int | None, start_s: float, event_s: float,
                trace: list[tuple[str, float, float, bool]] | None = None) -> float:
    """When the robot's program for ``action`` (None: the reactive one) started at
    ``start_s`` ends, as :class:`hrc_sim.closed_loop.world.ClosedLoopWorld` runs it; with
    ``clock`` None, nobody holds it (the swept durations alone). ``trace``: each skill run is
    appended to it as (variant, start, end, waits)."""

    event_s += EVENT_LAG_S[phase]

    def run(variant: str, t: float, waits: bool = False, where: str | None = None) -> float:
        placed = None if where is None else placed_variant(variant, where)
        variant = placed if placed in sweeps else variant
        end = t + sweeps[variant].duration_s if clock is None else clock.end(variant, t, waits)
        if trace is not None:
            trace.append((variant, t, end, waits))
        return end

    need = None if phase == "wrap" else (truth.box_type, truth.position)
    box = None if phase == "box" else (truth.box_type, truth.position)
    lifted = None if box is None else f"box{box[0]}_{box[1]}"

    def fulfil(t: float, held: tuple[int, str] | None) -> float:
        if need is None:
            if held is not None:
                t = run(return_variant(held[0]), t, where=held[1])
            return run("lift", t, where=lifted)
        k, p = need
        if held is not None and held[0] != k:
            t, held = run(return_variant(held[0]), t, where=held[1]), None
        if held is None:
            t = run(ready_variant(k, p), t)
        elif held[1] != p:
            t = run(reroute_variant(held[1], p), t)
        return run(place_variant(k, p), t)

    if action is None:
        return fulfil(max(start_s, event_s), None)
    a = ACTIONS[action]
    if a.kind == "lift":
        if box is None:
            return fulfil(max(start_s, event_s), None)
        t = run("lift", start_s, where=lifted)
        if need is None:
            return max(t, event_s)
        return fulfil(run("unlift", max(t, event_s), where=lifted), None)
    k, p = int(a.item), str(a.position)
    if box is not None:
        p = box[1]
    v = ready_variant(k, p)
    t = run(v, start_s, waits=True)
    if t < event_s:
        t = event_s + (clock.rejoin(phase, v, t, event_s) if clock is not None else 0.0)
    return fulfil(t, (k, p))


def _layer_cost(clock: PhaseClock, phase: PhaseKind, truth: Truth, action: int | None,
                start_s: float, event_s: float) -> float:
    """Seconds the layer adds to the program for ``action`` (None: the reactive one)."""
    sw = clock.sweeps
    return program_end(clock, sw, phase, truth, action, start_s, event_s) - program_end(
        None, sw, phase, truth, action, start_s, event_s)


def reactive_delay(clock: PhaseClock, phase: PhaseKind, truth: Truth, event_s: float) -> float:
    """Seconds the layer costs the reactive program (one value per phase)."""
    return _layer_cost(clock, phase, truth, None, event_s - REACTIVE_LEAD_S, event_s)


def program_delay(clock: PhaseClock, phase: PhaseKind, truth: Truth, action: int,
                  decision_s: float, event_s: float, reactive: float | None = None) -> float:
    """Seconds the layer costs the proactive program beyond what it costs the reactive one
    (the change of the time saved: ``saved_safe = saved - delay``); 0 for ``wait``.
    ``reactive``: :func:`reactive_delay`, when the caller has it already."""
    if ACTIONS[action].kind == "wait":
        return 0.0
    pro = _layer_cost(clock, phase, truth, action, decision_s, event_s)
    rea = reactive_delay(clock, phase, truth, event_s) if reactive is None else reactive
    return float(pro - rea)


def program_contact(clock: PhaseClock, phase: PhaseKind, truth: Truth, action: int,
                    start_s: float, event_s: float) -> bool:
    """Whether the robot's program for ``action`` started at ``start_s`` touches the person
    (:func:`hrc_sim.robot.contact_forecast.trace_contact`); False for ``wait``."""
    if ACTIONS[action].kind == "wait":
        return False
    trace: list[tuple[str, float, float, bool]] = []
    program_end(clock, clock.sweeps, phase, truth, action, start_s, event_s, trace=trace)
    return cf.trace_contact(clock, phase, trace, event_s)


class SafeTimingReward:
    """The timing rewards (:class:`hrc_sim.work.timing.TimingReward`) less what the safety
    layer's holds cost the proactive program beyond the reactive one, per session and decision
    (:func:`program_delay`): ``reward = timing - delay``. Its ``reward`` alone (no session) is
    the person-independent one; :meth:`episode_rewards` is what the env's episodes use."""

    name = "timing"

    def __init__(self, timing: TimingReward, sweeps: Mapping[str, SweptSkill],
                 config: SafetyConfig | None = None) -> None:
        self.timing, self.sweeps, self.config = timing, sweeps, config or SafetyConfig()
        self.cap, self.reward, self.rows = timing.cap, timing.reward, timing.rows
        digest = hashlib.blake2b(digest_size=16)
        for v, sw in sweeps.items():
            digest.update(v.encode() + np.ascontiguousarray(sw.spheres).tobytes()
                          + sw.last_path.tobytes())
            if sw.body is not None:
                digest.update(np.ascontiguousarray(sw.body).tobytes())
        digest.update(json.dumps(timing.durations.to_dict(), sort_keys=True).encode())
        digest.update(repr((self.config, GRID_S, HOLD_COST_S, CLEAR_AFTER_S, EVADE_RETURN_S,
                            STAY_REJOIN_S, FAR_M, WINDOW_AFTER_S, REACTIVE_LEAD_S, MODEL_VERSION,
                            sorted(EVENT_LAG_S.items()), slowdowns.ROBOT_MASS_KG,
                            slowdowns.MIN_RATE, np.__version__)).encode())
        digest.update(repr((cf.HOLD_CONTACT_M, cf.STILL_CONTACT_M, cf.SEEN_M)).encode())
        self.fingerprint = digest.hexdigest()
        """What the rewards and contacts depend on besides the session (the env's cache key)."""
        self._last: tuple[tuple, PhaseClock] | None = None

    def phase_clock(self, capsules: tuple[np.ndarray, np.ndarray, np.ndarray], fps: float,
                    start_s: float, event_s: float) -> PhaseClock:
        """The phase's :class:`PhaseClock` (the last one is kept: the rewards and the contacts
        of a phase share its gaps)."""
        key = (capsules[0], fps, start_s, event_s)  # the array itself: kept, never reused
        last = self._last
        if last is None or last[0][0] is not capsules[0] or last[0][1:] != key[1:]:
            self._last = (key, PhaseClock(self.sweeps, capsules, fps,
                                          (start_s, event_s + WINDOW_AFTER_S), self.config))
        return self._last[1]

    def episode_contacts(self, capsules: tuple[np.ndarray, np.ndarray, np.ndarray], fps: float,
                         phase: PhaseKind, truth: Truth, start_s: float, event_s: float,
                         decisions_s: np.ndarray) -> np.ndarray:
        """(D, A) bool: whether each action taken at each decision of one phase ends in a
        robot-person contact (:func:`program_contact`)."""
        clock = self.phase_clock(capsules, fps, start_s, event_s)
        out = np.zeros((len(decisions_s), len(ACTIONS)), dtype=bool)
        for i, d in enumerate(decisions_s):
            for a in range(1, len(ACTIONS)):
                out[i, a] = program_contact(clock, phase, truth, a, float(d), event_s)
        return out

    def episode_rewards(self, capsules: tuple[np.ndarray, np.ndarray, np.ndarray], fps: float,
                        phase: PhaseKind, truth: Truth, start_s: float, event_s: float,
                        decisions_s: np.ndarray) -> np.ndarray:
        """(D, A) float32: every action's reward at each decision of one phase."""
        clock = self.phase_clock(capsules, fps, start_s, event_s)
        rea = reactive_delay(clock, phase, truth, event_s)
        out = np.zeros((len(decisions_s), len(ACTIONS)), dtype=np.float32)
        for i, d in enumerate(decisions_s):
            t_b = event_s - float(d)
            for a in range(1, len(ACTIONS)):
                out[i, a] = self.timing.reward(phase, truth, a, t_b) - program_delay(
                    clock, phase, truth, a, float(d), event_s, rea)
        return out

"""The video overlay of :mod:`hrc_sim.app.render`: what each frame says, and drawing it.

One job: the heads-up display (session, clock and phase, the value node's status and the running
skill, the last decision with the policy's values at it, the time saved so far) as lines of
coloured text, drawn onto an RGB frame in a dimmed panel; and the half-size frames of the GIF.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hrc_sim.work.task import ACTION_NAMES, WAIT

if TYPE_CHECKING:
    from hrc_sim.closed_loop import Tick


@dataclasses.dataclass(frozen=True)
class Readout:
    """What a policy "thought" at one decision.

    Attributes:
        label: ``"Q"`` (Q-values, seconds) or ``"p"`` (class probabilities).
        values: one value per action, in :data:`hrc_sim.work.task.ACTION_NAMES` order.
        uncertainty: the baseline's uncertainty in [0, 1] (None for Q-values).
    """

    label: str
    values: np.ndarray
    uncertainty: float | None = None


ReadoutFn = Callable[[Any, int], "Readout | None"]
"""``readout(episode, decision index) -> Readout | None``."""


@dataclasses.dataclass(frozen=True)
class Decision:
    """One call of the value node: clip time, episode decision index (None: outside the
    episode, answered ``wait``), the action chosen and the policy's readout."""

    time_s: float
    index: int | None
    action: int
    readout: Readout | None


@dataclasses.dataclass
class PhaseOutcome:
    """One played phase: the action committed (``reactive`` if none before the event), its
    start, completion, the reactive reference's completion and the time saved (physics)."""

    phase_index: int
    kind: str
    action: str
    start_s: float
    completion_s: float
    reactive_completion_s: float
    saved_s: float


@dataclasses.dataclass
class Hud:
    """Everything the overlay shows, updated every control step by :func:`play_session`."""

    session: str
    policy: str
    n_phases: int
    tick: Tick | None = None  # the world's last control step
    decisions: list[Decision] = dataclasses.field(default_factory=list)
    outcomes: list[PhaseOutcome] = dataclasses.field(default_factory=list)
    phase_start_s: float = 0.0
    elapsed_s: float = 0.0
    note: str | None = None

    @property
    def saved_s(self) -> float:
        """Time saved against the reactive plan over the finished phases (s)."""
        return float(sum(o.saved_s for o in self.outcomes))

    def lines(self) -> list[tuple[str, tuple[int, int, int]]]:
        """The overlay's text lines with their colours."""
        white, grey, yellow = (255, 255, 255), (190, 190, 190), (255, 220, 90)
        t = self.tick
        if t is None:
            return [(f"{self.session}  {self.policy}", white)]
        title = f"{self.session}  {self.policy}"
        out = [(title if len(title) <= 42 else title[:41] + "~", white),
               (f"t={t.time_s:6.2f} s  phase {t.phase_index + 1}/{self.n_phases}: "
                f"{t.phase_kind}{'  event: ' + t.event if t.event else ''}", white),
               (f"tree node: {t.node_status or '-'}  skill: {t.skill or '-'}", grey)]
        out.append(separation_line(t))
        if t.guard is not None:
            out.append(guard_line(t.guard))
        mine = [d for d in self.decisions if d.time_s >= self.phase_start_s]
        if mine:
            d = mine[-1]
            at = f"decision {d.index}" if d.index is not None else "decision"
            out.append((f"{at} @ {d.time_s:.2f} s: {ACTION_NAMES[d.action]}", yellow))
            if d.readout is not None:
                out += readout_lines(d.readout)
        else:
            out.append(("decision: none yet", grey))
        if t.action != ACTION_NAMES[WAIT]:
            out.append((f"robot: {t.action}", yellow))
        if self.note:
            out.append((self.note, grey))
        s = self.saved_s
        colour = (120, 230, 120) if s > 1e-6 else (255, 120, 120) if s < -1e-6 else white
        out.append((f"saved so far: {s:+.2f} s ({len(self.outcomes)} phase"
                    f"{'' if len(self.outcomes) == 1 else 's'} done)", colour))
        return out


def separation_line(t: Tick) -> tuple[str, tuple[int, int, int]]:
    """The robot-person separation now, with the ISO/TS 15066 protective distance; red with the
    Annex A force while they touch, orange below the protective distance."""
    if t.contact_force_n is not None:
        return (f"CONTACT robot-person  {t.contact_force_n:.0f} N (ISO/TS 15066 A)",
                (255, 80, 80))
    if t.separation_m is None:
        return ("separation > 1 m", (190, 190, 190))
    below = t.protective_m is not None and t.separation_m < t.protective_m
    sp = f"  S_p {t.protective_m:.2f} m" if t.protective_m is not None else ""
    return (f"separation {t.separation_m:.2f} m{sp}", (255, 170, 60) if below else
            (190, 190, 190))


def guard_line(state: str) -> tuple[str, tuple[int, int, int]]:
    """The safety layer's state (:mod:`hrc_sim.robot.guard`): grey while free, yellow
    while it limits the speed, orange while it holds or backs away for the person."""
    colour = ((190, 190, 190) if state == "free" else (255, 220, 90)
              if state.startswith("limited") else (255, 170, 60))
    return (f"safety: {state}", colour)


def mark_contact(frame: np.ndarray, width: int = 6) -> np.ndarray:
    """``frame`` with a red border (drawn while the robot touches the person)."""
    out = frame.copy()
    red = np.array([255, 40, 40], dtype=np.uint8)
    out[:width], out[-width:], out[:, :width], out[:, -width:] = red, red, red, red
    return out


def readout_lines(r: Readout) -> list[tuple[str, tuple[int, int, int]]]:
    best = int(np.argmax(r.values))
    cells = [f"{'>' if a == best else ' '}{name} {v:+.2f}" if r.label == "Q"
             else f"{'>' if a == best else ' '}{name} {v:.2f}"
             for a, (name, v) in enumerate(zip(ACTION_NAMES, r.values, strict=True))]
    rows = [("  ".join(cells[k:k + 3]), (200, 220, 255)) for k in range(0, len(cells), 3)]
    rows[0] = (f"{r.label}: " + rows[0][0], rows[0][1])
    rows[1:] = [("   " + text, c) for text, c in rows[1:]]
    if r.uncertainty is not None:
        rows.append((f"uncertainty: {r.uncertainty:.2f}", (200, 220, 255)))
    return rows


# ---------------------------------------------------------------------------- the overlay
@lru_cache(maxsize=8)
def _font(size: int):
    from matplotlib import get_data_path
    from PIL import ImageFont

    return ImageFont.truetype(str(Path(get_data_path()) / "fonts/ttf/DejaVuSansMono.ttf"), size)


def font_size(height: int) -> int:
    """Overlay font size (px) for a frame ``height`` px high."""
    return max(8, round(height / 30))


def draw_overlay(frame: np.ndarray, lines: list[tuple[str, tuple[int, int, int]]]) -> np.ndarray:
    """``frame`` (H, W, 3) uint8 with ``lines`` on a darkened panel at its top left (only the
    panel's pixels are touched: cheap next to the render)."""
    from PIL import Image, ImageDraw

    h, w = frame.shape[:2]
    size = font_size(h)
    font = _font(size)
    pad, step = max(2, size // 3), size + max(1, size // 5)
    widths = [font.getlength(text) for text, _ in lines]
    bw, bh = min(w, int(max(widths, default=0)) + 2 * pad), min(h, len(lines) * step + 2 * pad)
    out = frame.copy()
    panel = Image.fromarray((frame[:bh, :bw].astype(np.uint16) * 105 // 255).astype(np.uint8))
    draw = ImageDraw.Draw(panel)
    for k, (text, colour) in enumerate(lines):
        draw.text((pad, pad + k * step), text, font=font, fill=colour)
    out[:bh, :bw] = np.asarray(panel)
    return out


def half_size(frame: np.ndarray) -> np.ndarray:
    """A frame at half its width and height (2x2 box filter; odd edges dropped)."""
    h, w = frame.shape[0] // 2 * 2, frame.shape[1] // 2 * 2
    f = frame[:h, :w].astype(np.uint16)
    return ((f[0::2, 0::2] + f[1::2, 0::2] + f[0::2, 1::2] + f[1::2, 1::2] + 2) // 4).astype(
        np.uint8)


# ---------------------------------------------------------------------------- policies

"""Headless rollout videos: a policy drives YuMi through a whole session in physics, on film.

Plays session ``I`` of a split closed loop (:class:`hrc_sim.closed_loop.ClosedLoopWorld`, the
tree's value node asking the policy at every decision) and films it with an overlay (phase,
skill, decision, the policy's values, the robot-person separation, the time saved, contacts).
Frames are drawn off the physics loop; the MP4 and the optional GIF are written atomically. How
phases follow each other and the time saved is measured: docs/design.md §14, "Render".
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hrc_sim.app.overlay import (
    Decision,
    Hud,
    PhaseOutcome,
    Readout,
    ReadoutFn,
    draw_overlay,
    half_size,
    mark_contact,
)
from hrc_sim.app.run import (
    env_kwargs,
    load_run_config,
    require_complete,
    require_trained,
    run_folder,
)
from hrc_sim.util.atomic import atomic_path, check_writable
from hrc_sim.util.cli import USER_ERRORS, HelpParser, progress_bar, run_cli
from hrc_sim.util.gl import GLUnavailable, check_rendering
from hrc_sim.work.task import WAIT

# mujoco (and every module that imports it) is imported lazily: with MUJOCO_GL naming a backend
# whose library is missing, ``import mujoco`` itself fails, and the command must say so in one
# line (:func:`load_gl`). hrc_sim/__init__ has set MUJOCO_GL (EGL, else OSMesa) before this runs.
if TYPE_CHECKING:
    import mujoco

    from hrc_sim.closed_loop import ClosedLoopWorld

REFERENCE_POLICIES = ("oracle", "reactive", "random")
MAX_WIDTH, MAX_HEIGHT = 1920, 1080  # the scene's offscreen buffer (scene.build_spec)
GIF_MAX_FPS = 10.0
EVENT_LEAD_S = 0.5  # a phase starts at least this long before its annotated event
SHADOW_SIZE = 512  # shadow map texels (the scene's 4096 costs 2x a frame for the same look)
MSAA_SAMPLES = 0  # offscreen multisampling: off, for the same reason
SLICES, STACKS = 16, 8  # capsule and cylinder tessellation (MuJoCo's 28 x 16): ~1.3x faster
SHADOWS = True  # the key light's shadows (--no-shadows): without them the floor comes out darker
REFLECTION = False  # the floor's mirror image: ~25% of a frame for a faint ghost of the legs
X264 = ["-preset", "veryfast"]  # 12 ms a 640x480 frame instead of 20, and a smaller file
# what each setting costs through software GL: docs/design.md §14, "Render"


class RenderError(ValueError):
    """Bad arguments or input for a rollout video (a session index, a run folder, a size)."""


# ---------------------------------------------------------------------------- what is shown
class _Decider:
    """The value node's ``policy(observation) -> action`` for one phase, from an episode
    policy ``(episode, i, rng) -> action``: the decision index is the episode's latest
    decision at the world's clock; past the annotated event (the physics event is late) or
    without an episode for the phase it answers ``wait``."""

    def __init__(self, policy: Callable, episode: Any, world: ClosedLoopWorld,
                 rng: np.random.Generator, readout: ReadoutFn | None, hud: Hud) -> None:
        self.policy, self.ep, self.world, self.rng = policy, episode, world, rng
        self.readout, self.hud = readout, hud
        self.fps = world.player.fps

    def __call__(self, observation: Any) -> int:
        ep, t = self.ep, self.world.time
        i: int | None = None
        if ep is not None and t < ep.event_s:
            k = int(np.searchsorted(ep.decision_frames, round(t * self.fps), side="right")) - 1
            i = k if k >= 0 else None
        a = int(self.policy(ep, i, self.rng)) if i is not None else WAIT
        r = self.readout(ep, i) if (self.readout is not None and i is not None) else None
        self.hud.decisions.append(Decision(t, i, a, r))
        return a


def q_readout(policy: Any) -> ReadoutFn:
    """Readouts of a policy with ``q_values(episode) -> (D, A)`` (a trained run)."""
    return lambda ep, i: Readout("Q", np.asarray(policy.q_values(ep)[i], dtype=float))


def baseline_readout(policy: Any) -> ReadoutFn:
    """Readouts of a :class:`hrc_sim.app.baselines.BaselinePolicy`: the class probabilities and
    the uncertainty it thresholds, from the same padded pass over its env's episodes that
    makes its choices (so the display agrees with what it does)."""
    from hrc_sim.app.baselines import predict_episodes

    cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def readout(ep: Any, i: int) -> Readout:
        if not cache:
            eps = policy.env.episodes
            pred = predict_episodes(policy.net, policy.latents, [e.bt for e in eps],
                                    policy.n_samples, policy.measure, policy.seed)
            cache.update({id(e): (p, u) for e, p, u in zip(eps, pred.probs, pred.uncertainty,
                                                             strict=True)})
        p, u = cache[id(ep)]
        return Readout("p", np.asarray(p[i], dtype=float), float(u[i]))

    return readout


# ---------------------------------------------------------------------------- the rollout
def play_session(world: ClosedLoopWorld, env: Any, policy: Callable, hud: Hud,
                 on_step: Callable[[Hud], bool] | None = None, seed: int = 0,
                 readout: ReadoutFn | None = None) -> list[PhaseOutcome]:
    """Play every phase of ``world``'s session under ``policy`` (docs/design.md §14, "Render").

    Args:
        world: the session's closed-loop world.
        env: a :class:`envs.packaging.PackagingEnv` over this one session (its episodes give
            the decisions, and a trained policy's windows).
        policy: an episode policy ``(episode, i, rng) -> action``.
        hud: updated in place every control step.
        on_step: called after every control step; returning False stops the rollout.
        seed: the rng of the policy.
        readout: what to show of the policy at each decision.

    Returns:
        The finished phases (the last may be missing when ``on_step`` stopped early).
    """
    from hrc_sim.closed_loop import REACTIVE, TreeController

    rng = np.random.default_rng(seed)
    episodes = {ep.phase_index: ep for ep in env.episodes}
    session = env.sessions[0]
    clock = float(world.phases[0]["start_s"])
    filmed = 0.0
    for index, phase in enumerate(world.phases):
        start = max(float(phase["start_s"]), clock)
        latest = float(phase["event_s"]) - EVENT_LEAD_S
        hud.note = None
        if start > latest:  # the robot was busy past this phase's event: replay from before it
            start = max(float(phase["start_s"]), latest)
            hud.note = f"clock back {clock - start:.1f} s: robot was busy past this event"
        decider = _Decider(policy, episodes.get(index), world, rng, readout, hud)
        world.begin(index, start, controller=TreeController(decider, frames=session.frames))
        hud.phase_start_s = start
        while not world.done:
            hud.tick = world.step()
            hud.elapsed_s = filmed + hud.tick.time_s - start
            if on_step is not None and not on_step(hud):
                world.close()
                return hud.outcomes
        run = world.result()
        clock, filmed = run.completion_s, hud.elapsed_s
        reactive_done = run.completion_s
        if run.decision_s is not None:  # it acted early: the reactive plan, unfilmed, same start
            world.begin(index, start, action=REACTIVE)
            reactive_done = world.run().completion_s
        hud.outcomes.append(PhaseOutcome(index, run.phase_kind, run.action if run.decision_s
                                         is not None else REACTIVE, start, run.completion_s,
                                         reactive_done, reactive_done - run.completion_s))
    world.close()
    return hud.outcomes


@dataclasses.dataclass(frozen=True)
class VideoSpec:
    """What to film: size (px, even), frames per second, camera, the first ``seconds`` of the
    session (None: all of it), whether to draw the overlay, to write a GIF and to draw shadows
    (:data:`SHADOWS`)."""

    width: int = 640
    height: int = 480
    fps: float = 30.0
    camera: str = "overview"
    seconds: float | None = None
    overlay: bool = True
    gif: bool = False
    shadows: bool = SHADOWS

    def check(self) -> None:
        """Raise :class:`RenderError` for a size, rate or camera the renderer cannot do."""
        if not (16 <= self.width <= MAX_WIDTH and 16 <= self.height <= MAX_HEIGHT):
            raise RenderError(f"--width must be 16..{MAX_WIDTH} and --height 16..{MAX_HEIGHT} "
                              f"(got {self.width}x{self.height})")
        if self.width % 2 or self.height % 2:
            raise RenderError(f"--width and --height must be even for H.264 "
                              f"(got {self.width}x{self.height})")
        if not 1 <= self.fps <= 100:
            raise RenderError(f"--fps must be 1..100 (the control rate), got {self.fps:g}")
        from hrc_sim.cell.scene import CAMERAS

        if self.camera not in CAMERAS:
            raise RenderError(f"unknown camera {self.camera!r}; expected one of "
                              f"{', '.join(CAMERAS)}")
        if self.seconds is not None and not self.seconds > 0:
            raise RenderError(f"--seconds must be > 0, got {self.seconds:g}")


@dataclasses.dataclass
class RolloutVideo:
    """What :func:`render_rollout` wrote and measured."""

    out: Path
    gif: Path | None
    frames: int
    sim_s: float
    wall_s: float
    render_s: float
    outcomes: list[PhaseOutcome]

    @property
    def saved_s(self) -> float:
        return float(sum(o.saved_s for o in self.outcomes))


class FrameRenderer:
    """One ``mujoco.Renderer`` for a whole video (made once; shadows, multisampling and the
    floor reflection set for video, see :data:`SHADOW_SIZE` and :data:`REFLECTION`)."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, camera: str,
                 shadows: bool = SHADOWS) -> None:
        import mujoco

        vis = model.vis.quality
        saved = (vis.shadowsize, vis.offsamples, vis.numslices, vis.numstacks)
        # read when the context is made
        vis.shadowsize, vis.offsamples, vis.numslices, vis.numstacks = (SHADOW_SIZE, MSAA_SAMPLES,
                                                                        SLICES, STACKS)
        try:
            self.renderer = mujoco.Renderer(model, height=height, width=width)
        finally:
            vis.shadowsize, vis.offsamples, vis.numslices, vis.numstacks = saved
        # the scene's render flags persist across update_scene calls
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = int(REFLECTION)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(shadows)
        self.camera = camera

    def __call__(self, data: mujoco.MjData) -> np.ndarray:
        """The current state as an (H, W, 3) uint8 frame."""
        self.renderer.update_scene(data, camera=self.camera)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


def gif_path(out: Path) -> Path:
    """Where ``--gif`` writes: beside the MP4, same name, ``.gif``."""
    return out.with_suffix(".gif")


def render_rollout(world: ClosedLoopWorld, env: Any, policy: Callable, out: str | os.PathLike,
                   spec: VideoSpec = VideoSpec(), policy_name: str = "policy", seed: int = 0,
                   readout: ReadoutFn | None = None) -> RolloutVideo:
    """Play the session (:func:`play_session`) and write the MP4 (and GIF) atomically."""
    import imageio

    spec.check()
    out = Path(out)
    if out.suffix.lower() != ".mp4":
        raise RenderError(f"{out}: --out must be an .mp4 file")
    session = env.sessions[0]
    hud = Hud(session.name, policy_name, len(world.phases))
    n_max = None if spec.seconds is None else max(1, round(spec.seconds * spec.fps))
    session_s = len(session.frames) / session.fps
    bar = progress_bar(n_max or max(1, round(session_s * spec.fps)), "filming", unit="frame")
    gif_every = max(1, math.ceil(spec.fps / GIF_MAX_FPS - 1e-9))
    gif_frames: list[np.ndarray] = []
    frames = 0
    render_s = 0.0
    renderer = FrameRenderer(world.model, spec.width, spec.height, spec.camera, spec.shadows)
    wall = time.perf_counter()
    try:
        gif_target = gif_path(out) if spec.gif else None
        with contextlib.ExitStack() as stack:
            tmp = stack.enter_context(atomic_path(out, ".mp4"))
            writer = imageio.get_writer(tmp, format="FFMPEG", mode="I", fps=spec.fps,
                                        codec="libx264", pixelformat="yuv420p",
                                        macro_block_size=1, quality=7, ffmpeg_params=X264)
            try:
                def on_step(h: Hud) -> bool:
                    nonlocal frames, render_s
                    while (n_max is None or frames < n_max) and \
                            h.elapsed_s >= frames / spec.fps - 1e-9:
                        r0 = time.perf_counter()
                        raw = renderer(world.data)
                        if h.tick is not None and h.tick.contact_force_n is not None:
                            raw = mark_contact(raw)
                        lines = h.lines() if spec.overlay else []
                        writer.append_data(draw_overlay(raw, lines) if lines else raw)
                        if gif_target is not None and frames % gif_every == 0:
                            small = half_size(raw)
                            gif_frames.append(draw_overlay(small, lines) if lines else small)
                        render_s += time.perf_counter() - r0
                        frames += 1
                        bar.update(1)
                    return n_max is None or frames < n_max

                outcomes = play_session(world, env, policy, hud, on_step, seed, readout)
            finally:
                writer.close()
            if frames == 0:
                raise RenderError(f"{out}: the rollout produced no frame")
            if gif_target is not None:
                gif_tmp = stack.enter_context(atomic_path(gif_target, ".gif"))
                import imageio.v3 as iio

                iio.imwrite(gif_tmp, np.stack(gif_frames), extension=".gif",
                            duration=1000.0 * gif_every / spec.fps, loop=0)
    finally:
        bar.close()
        renderer.close()
    return RolloutVideo(out, gif_target, frames, hud.elapsed_s, time.perf_counter() - wall,
                        render_s, outcomes)


# ---------------------------------------------------------------------------- the command
def _session_folder(data: str | None, sessions: int, seed: int, motion: str, split: str) -> Path:
    if data is not None:
        return Path(data)
    from hrc_sim.human.mocap import GeneratorConfig, default_dataset
    from hrc_sim.human.mocap.dataset import novel_dataset

    if split == "novel":
        return novel_dataset()
    return default_dataset(sessions=sessions, seed=seed, config=GeneratorConfig(motion=motion))


def setup(policy: str | None, checkpoint: Path | None, session: int, split: str = "test",
          data: str | None = None, allow_unfinished: bool = False, safety: str = "pfl"
          ) -> tuple[ClosedLoopWorld, Any, Callable, str, ReadoutFn | None]:
    """(world, one-session env, episode policy, its name, readout) for the command.

    A checkpoint's run decides the data set and the reward (its ``config.json``); the
    reference policies use ``data`` or the default synthetic set and the timing reward. A run
    whose training did not finish is refused unless ``allow_unfinished``.
    """
    from hrc_sim.envs.data import load_sessions
    from hrc_sim.envs.packaging import PackagingEnv

    reward, sessions, data_seed, durations, run = "timing", 200, 0, None, None
    from hrc_sim.human.mocap.styles import DEFAULT_MOTION

    motion = DEFAULT_MOTION
    if checkpoint is not None:
        run = require_trained(run_folder(checkpoint), RenderError)
        kw = env_kwargs(load_run_config(run))
        require_complete(run, allow_unfinished, RenderError)
        reward, sessions, data_seed = kw["reward"], int(kw["sessions"]), int(kw["seed"])
        if data is not None and (kw["data"] is None
                                 or Path(data).resolve() != Path(kw["data"]).resolve()):
            from hrc_sim.app.evaluate import describe_data

            print(f"note: filming {run} on {data}, not on the data it was trained on "
                  f"({describe_data(kw)})", file=sys.stderr, flush=True)
        data, durations, motion = data or kw["data"], kw["durations"], kw["motion"]
    folder = _session_folder(data, sessions, data_seed, motion, split)
    split_sessions = load_sessions(data=str(folder), split=split)
    if not 0 <= session < len(split_sessions):
        raise RenderError(f"{folder}: --session {session} out of range: the {split!r} split has "
                          f"{len(split_sessions)} sessions (0..{len(split_sessions) - 1})")
    chosen = split_sessions[session]
    bvh = folder / f"{chosen.name}.bvh"
    env = PackagingEnv(reward=reward, session_list=[chosen], durations=durations)
    from hrc_sim.closed_loop import ClosedLoopWorld

    world = ClosedLoopWorld(bvh, safety=safety)  # safety: pfl (the layer) or off
    if run is not None:
        from hrc_sim.app.pipeline import LearnerPolicy

        learner = LearnerPolicy(run, env)
        return world, env, learner, f"learner {run.name}", q_readout(learner)
    from hrc_sim.envs.policies import POLICIES

    return world, env, POLICIES[policy], str(policy), None


class _Parser(HelpParser):
    """argparse whose usage errors are one line (``error: ...``, exit 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The command's arguments."""
    p = _Parser(prog="python -m hrc_sim.render", description=main.__doc__)
    who = p.add_mutually_exclusive_group(required=True)
    who.add_argument("--policy", choices=REFERENCE_POLICIES,
                     help="a reference policy (oracle, reactive or random)")
    who.add_argument("--checkpoint", type=Path, help="a training run runs/<name> (or its .pt)")
    p.add_argument("--session", type=int, required=True, help="index in the split's sessions")
    p.add_argument("--split", choices=("train", "test", "all", "novel"), default="test",
                   help="the sessions --session counts in (default: test, the held-out partners)")
    p.add_argument("--data", default=None, help="a folder of session_*.bvh/.json (default: the "
                   "synthetic set; a checkpoint's own data set)")
    p.add_argument("--seconds", type=float, default=None, help="only the first S seconds")
    p.add_argument("--camera", default="overview", help="a camera of hrc_sim.cell.scene: "
                   "overview (default) or robot")
    p.add_argument("--width", type=int, default=640,
                   help=f"video width in pixels, even, 16..{MAX_WIDTH} (default 640)")
    p.add_argument("--height", type=int, default=480,
                   help=f"video height in pixels, even, 16..{MAX_HEIGHT} (default 480)")
    p.add_argument("--fps", type=float, default=30.0,
                   help="frames per second of simulated time, 1..100 (default 30)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random policy")
    p.add_argument("--out", type=Path, required=True, metavar="rollout.mp4",
                   help="the MP4 to write (written whole or not at all)")
    p.add_argument("--gif", action="store_true", help="also write a small GIF beside the MP4")
    p.add_argument("--allow-unfinished", action="store_true",
                   help="film a run whose training did not finish (no metrics.json)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--safety", choices=("pfl", "off"), default="pfl", help="the safety layer: "
                   "pfl (default; its state in the overlay) or off (the robot as planned)")
    p.add_argument("--shadows", action=argparse.BooleanOptionalAction, default=SHADOWS,
                   help=f"the key light's shadows (default: {'on' if SHADOWS else 'off'}); "
                        "--no-shadows films about 2x faster through software GL, with a flatter "
                        "picture and a darker floor")
    return p


def load_gl() -> str:
    """The GL backend's name once a tiny offscreen context works (see :func:`check_rendering`)."""
    return check_rendering()


def main(argv: list[str] | None = None) -> int:
    """Film a policy playing a session closed loop in physics (MP4, optional GIF)."""
    args = build_parser().parse_args(argv)
    return run_cli(lambda: _film(args), errors=(GLUnavailable, *USER_ERRORS),
                   progress=not args.no_progress)


def _film(args: argparse.Namespace) -> int:
    spec = VideoSpec(args.width, args.height, args.fps, args.camera, args.seconds, gif=args.gif,
                     shadows=args.shadows)
    if args.out.suffix.lower() == ".mp4":  # the outputs first: before GL, ffmpeg or physics
        check_writable(args.out)
        if args.gif:
            check_writable(gif_path(args.out))
    backend = load_gl()
    spec.check()
    if args.out.suffix.lower() != ".mp4":
        raise RenderError(f"{args.out}: --out must be an .mp4 file")
    if args.session < 0:
        raise RenderError(f"--session must be >= 0, got {args.session}")
    world, env, policy, name, readout = setup(args.policy, args.checkpoint, args.session,
                                              args.split, args.data, args.allow_unfinished,
                                              args.safety)
    video = render_rollout(world, env, policy, args.out, spec, name, args.seed, readout)
    gif = f" and {video.gif} ({video.gif.stat().st_size / 1e6:.2f} MB)" if video.gif else ""
    print(f"wrote {video.out}{gif}: {video.frames} frames {spec.width}x{spec.height} @ "
          f"{spec.fps:g} fps ({backend}), {video.sim_s:.1f} s simulated in {video.wall_s:.1f} s; "
          f"saved {video.saved_s:+.2f} s over {len(video.outcomes)} finished phases")
    return 0

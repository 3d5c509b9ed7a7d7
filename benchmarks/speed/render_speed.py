"""Rollout-video speed (hrc_sim.render): frames/s through EGL, and what filming an episode costs.

Generates one synthetic session into a temporary folder and builds its closed-loop world, then

1. renders ``--frames`` frames at ``--width x --height`` (640x480) of the cell in motion (the
   oracle's first phase; physics stepped between frames, not timed) with one
   ``mujoco.Renderer``: the video settings of :mod:`hrc_sim.app.render` (512 shadow map, no MSAA),
   the scene's own settings (4096 shadow map, 4x MSAA) for comparison, and the whole per-frame
   pipeline (render + overlay + H.264 encode), also as ``python -m hrc_sim.render --no-shadows``
   films it;
   and the same video settings on a trivial scene (a plane and a box) at the same size, the
   software-GL floor the pipeline is compared with (target: within 1.5x of its rate), also with
   its plane drawn on the cell floor's coarser grid (``hrc_sim.cell.scene.FLOOR_GRID_M``). Each rate
   comes with the CPU ms per frame (llvmpipe's raster threads and, for the pipeline, the ffmpeg
   encoder included), the figure that a shared machine does not blur;
2. plays the first phase (one episode) under the oracle unrendered, then the same span filmed at
   ``--fps`` (30) and the same size, and prints both wall times and their ratio.

``python benchmarks/speed/render_speed.py [--width 640 --height 480 --fps 30 --frames 60 --seed 3]``
prints one line per number and writes them as ``render_speed.json`` into ``--out``
(``--publish``: ``benchmarks/results/``).
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

import hrc_sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from hrc_sim.app import bench_outputs as O
from hrc_sim.app import render as R
from hrc_sim.cell.scene import FLOOR_GRID_M
from hrc_sim.closed_loop import ClosedLoopWorld, TreeController
from hrc_sim.envs.data import load_sessions
from hrc_sim.envs.packaging import PackagingEnv
from hrc_sim.envs.policies import oracle
from hrc_sim.human.mocap import generate_session, write_session
from hrc_sim.util.gl import check_rendering

TARGET_TRIVIAL_RATIO = 1.5  # the pipeline within 1.5x of the trivial scene's rate


def _cpu_s() -> float:
    """CPU seconds of this process (all its threads: llvmpipe rasterizes in its own) and of its
    finished children (the ffmpeg encoder, counted once the writer has closed)."""
    own = time.process_time()
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own + kids.ru_utime + kids.ru_stime


def frames_per_second(world: ClosedLoopWorld, env, width: int, height: int, frames: int,
                      video_settings: bool, pipeline: Path | None = None,
                      shadows: bool = True) -> tuple[float, float]:
    """(frames/s by the wall clock, CPU ms per frame) of rendering (and, with ``pipeline``,
    overlay + encoding into that file, the encoder's CPU included)."""
    import imageio
    import mujoco

    hud = R.Hud(env.sessions[0].name, "oracle", len(world.phases))
    decider = R._Decider(oracle, env.episodes[0], world, np.random.default_rng(0), None, hud)
    world.begin(0, 0.0, controller=TreeController(decider, frames=env.sessions[0].frames))
    if video_settings:
        renderer = R.FrameRenderer(world.model, width, height, "overview", shadows)
        draw = renderer
    else:
        plain = mujoco.Renderer(world.model, height=height, width=width)

        def draw(data):
            plain.update_scene(data, camera="overview")
            return plain.render()
    writer = (imageio.get_writer(pipeline, format="FFMPEG", fps=30, codec="libx264",
                                 pixelformat="yuv420p", macro_block_size=1, quality=7,
                                 ffmpeg_params=R.X264)
              if pipeline is not None else None)
    draw(world.data)  # warm-up (context, shadow map, textures)
    spent = cpu = 0.0
    for _ in range(frames):
        for _ in range(3):  # 30 ms of physics between frames (not timed)
            hud.tick = world.step()
        t, c = time.perf_counter(), _cpu_s()
        img = draw(world.data)
        if writer is not None:
            writer.append_data(R.draw_overlay(img, hud.lines()))
        spent += time.perf_counter() - t
        cpu += _cpu_s() - c
    if writer is not None:
        t, c = time.perf_counter(), _cpu_s()
        writer.close()
        spent += time.perf_counter() - t
        cpu += _cpu_s() - c  # the encoder's whole CPU time, now that it has exited
    if video_settings:
        renderer.close()
    else:
        plain.close()
    world.close()
    return frames / spent, 1000.0 * cpu / frames


TRIVIAL_SCENE = """
<mujoco>
  <visual><global offwidth="1920" offheight="1080"/></visual>
  <worldbody>
    <light name="key" pos="0.5 -1 3" dir="0 0.3 -1" directional="true" castshadow="true"/>
    <geom name="floor" type="plane" size="6 6 {grid}" rgba="0.4 0.42 0.44 1"/>
    <geom name="box" type="box" size="0.2 0.2 0.2" pos="1 0 0.2" rgba="0.8 0.5 0.3 1"/>
    <camera name="overview" pos="2.7 -2.2 2.2" xyaxes="{xyaxes}"/>
  </worldbody>
</mujoco>
"""
"""The software-GL floor: a plane and a box, one shadow-casting light, the overview camera."""
TRIVIAL_GRID_M = 0.05  # the plane's rendering grid as the issue measured it (122 x 122 cells,
# which are most of its cost); ``trivial_fps(grid=FLOOR_GRID_M)`` draws it like the cell's floor


def trivial_fps(width: int, height: int, frames: int,
                grid: float = TRIVIAL_GRID_M) -> tuple[float, float]:
    """(frames/s by the wall clock, CPU ms per frame) of the trivial scene with the video
    settings (the renderer's floor here)."""
    import mujoco

    from hrc_sim.cell.scene import _look_at  # the packaging scene's overview camera, same view

    xyaxes = " ".join(f"{v:.6f}" for v in _look_at((2.7, -2.2, 2.2), (1.0, 0.0, 0.7)))
    model = mujoco.MjModel.from_xml_string(TRIVIAL_SCENE.format(xyaxes=xyaxes, grid=grid))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = R.FrameRenderer(model, width, height, "overview")
    renderer(data)  # warm-up
    t, c = time.perf_counter(), _cpu_s()
    for _ in range(frames):
        renderer(data)
    spent, cpu = time.perf_counter() - t, _cpu_s() - c
    renderer.close()
    return frames / spent, 1000.0 * cpu / frames


def episode_cost(world: ClosedLoopWorld, env, out: Path, width: int, height: int,
                 fps: float) -> dict[str, float]:
    """Wall seconds of the first phase unrendered and filmed (same simulated span)."""
    hud = R.Hud(env.sessions[0].name, "oracle", len(world.phases))
    t = time.perf_counter()
    R.play_session(world, env, oracle, hud, on_step=lambda h: h.tick.phase_index == 0
                   and not world.done)
    unrendered = time.perf_counter() - t
    span = hud.elapsed_s
    video = R.render_rollout(world, env, oracle, out, R.VideoSpec(width, height, fps,
                                                                  seconds=span), "oracle")
    return {"episode_sim_s": span, "unrendered_wall_s": unrendered,
            "rendered_wall_s": video.wall_s, "rendered_frames": video.frames,
            "render_share": video.render_s / video.wall_s,
            "ratio_rendered_to_unrendered": video.wall_s / unrendered}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--seed", type=int, default=3)
    O.add_arguments(parser, "render_speed", what="render_speed.json")
    args = parser.parse_args()
    dest = O.outputs(args)
    backend = check_rendering()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        bvh, _ = write_session(generate_session(0, args.seed), tmp, 0)
        env = PackagingEnv(session_list=load_sessions(data=str(tmp), split="all"))
        t = time.perf_counter()
        world = ClosedLoopWorld(bvh)
        print(f"world built in {time.perf_counter() - t:.1f} s (retargeting cached after the "
              f"first run); MUJOCO_GL={backend}")
        size = f"{args.width}x{args.height}"
        res = {"backend": backend, "size": size}
        for key, settings, pipe, shadows in (("video_settings", True, None, True),
                                             ("scene_settings", False, None, True),
                                             ("pipeline", True, tmp / "pipe.mp4", True),
                                             ("pipeline_no_shadows", True, tmp / "flat.mp4",
                                              False)):
            res[f"fps_{key}"], res[f"cpu_ms_{key}"] = frames_per_second(
                world, env, args.width, args.height, args.frames, settings, pipe, shadows)
        res["fps_trivial_scene"], res["cpu_ms_trivial_scene"] = trivial_fps(
            args.width, args.height, args.frames)
        res["fps_trivial_scene_floor_grid"], res["cpu_ms_trivial_scene_floor_grid"] = \
            trivial_fps(args.width, args.height, args.frames, grid=FLOOR_GRID_M)
        res["trivial_over_pipeline"] = res["fps_trivial_scene"] / res["fps_pipeline"]
        res["trivial_over_pipeline_cpu"] = res["cpu_ms_pipeline"] / res["cpu_ms_trivial_scene"]
        res["trivial_over_pipeline_no_shadows_cpu"] = (res["cpu_ms_pipeline_no_shadows"]
                                                       / res["cpu_ms_trivial_scene"])
        print(f"trivial scene (a plane and a box) {size}: {res['fps_trivial_scene']:.1f} frames/s "
              f"({res['cpu_ms_trivial_scene']:.1f} ms CPU a frame); it renders "
              f"{res['trivial_over_pipeline']:.2f}x the pipeline's rate by the wall clock, "
              f"{res['trivial_over_pipeline_cpu']:.2f}x by CPU (target <= "
              f"{TARGET_TRIVIAL_RATIO})")
        print(f"  the pipeline with --no-shadows: {res['fps_pipeline_no_shadows']:.1f} frames/s "
              f"({res['cpu_ms_pipeline_no_shadows']:.1f} ms CPU a frame): "
              f"{res['trivial_over_pipeline_no_shadows_cpu']:.2f}x by CPU (the trivial scene "
              f"keeps its shadow)")
        print(f"  the same with the plane's grid as the cell's floor ({FLOOR_GRID_M:g} m): "
              f"{res['fps_trivial_scene_floor_grid']:.1f} frames/s "
              f"({res['cpu_ms_trivial_scene_floor_grid']:.1f} ms CPU a frame)")
        print(f"render {size} through {backend}: {res['fps_video_settings']:.1f} frames/s "
              f"({res['cpu_ms_video_settings']:.1f} ms CPU) with the video settings, "
              f"{res['fps_scene_settings']:.1f} frames/s ({res['cpu_ms_scene_settings']:.1f} ms) "
              f"with the scene's; render + overlay + H.264: {res['fps_pipeline']:.1f} frames/s "
              f"({res['cpu_ms_pipeline']:.1f} ms CPU a frame, the encoder's included)")
        res.update(episode_cost(world, env, tmp / "episode.mp4", args.width, args.height,
                                args.fps))
        print(f"first phase ({res['episode_sim_s']:.1f} s simulated): unrendered "
              f"{res['unrendered_wall_s']:.2f} s, filmed at {size} {args.fps:g} fps "
              f"({res['rendered_frames']} frames) {res['rendered_wall_s']:.1f} s = "
              f"{res['ratio_rendered_to_unrendered']:.0f}x (rendering "
              f"{100 * res['render_share']:.0f}% of it)")
    dest.write_json("render_speed.json", res)
    print(dest.describe())


if __name__ == "__main__":
    main()

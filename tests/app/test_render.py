"""Rollout videos (hrc_sim.render): a real closed-loop rollout filmed through EGL, read back.

One generated session is played by the oracle for 2 s at 160x120 and 10 frames/s, once with
the overlay and once without (the physics is deterministic, so the two videos show the same
scene); the MP4 is read back with imageio-ffmpeg.
"""

from __future__ import annotations

from pathlib import Path

import imageio
import numpy as np
import pytest

from hrc_sim.app import overlay as O
from hrc_sim.app import render as R
from hrc_sim.util.gl import GLUnavailable, check_rendering
from hrc_sim.work.task import ACTION_NAMES, correct_action

W, H, FPS, SECONDS = 160, 120, 10, 2.0


@pytest.fixture(scope="module")
def rollout(tmp_path_factory):
    """(world, env, data folder, videos folder) for one generated session."""
    try:
        check_rendering()
    except GLUnavailable as exc:
        pytest.skip(str(exc))
    from hrc_sim.closed_loop import ClosedLoopWorld
    from hrc_sim.envs.data import load_sessions
    from hrc_sim.envs.packaging import PackagingEnv
    from hrc_sim.human.mocap import generate_session, write_session

    data = tmp_path_factory.mktemp("data")
    bvh, _ = write_session(generate_session(0, 3), data, 0)
    env = PackagingEnv(session_list=load_sessions(data=str(data), split="all"))
    return ClosedLoopWorld(bvh), env, data, tmp_path_factory.mktemp("videos")


@pytest.fixture(scope="module")
def videos(rollout):
    """The same 2 s filmed with and without the overlay (and a GIF with the first)."""
    from hrc_sim.envs.policies import oracle

    world, env, _, out = rollout
    spec = R.VideoSpec(W, H, FPS, seconds=SECONDS, gif=True)
    a = R.render_rollout(world, env, oracle, out / "a.mp4", spec, "oracle")
    b = R.render_rollout(world, env, oracle, out / "b.mp4",
                         R.VideoSpec(W, H, FPS, seconds=SECONDS, overlay=False), "oracle")
    return a, b


def _read(path) -> tuple[dict, np.ndarray]:
    reader = imageio.get_reader(path, format="FFMPEG")
    try:
        return reader.get_meta_data(), np.stack([f for f in reader])  # not list(): len() is inf
    finally:
        reader.close()


def test_video_has_size_fps_and_frame_count(videos):
    a, _ = videos
    meta, frames = _read(a.out)
    assert meta["size"] == (W, H) and meta["fps"] == FPS
    assert a.frames == round(SECONDS * FPS) == frames.shape[0]
    assert frames.shape[1:] == (H, W, 3)
    assert not list(a.out.parent.glob(".*tmp*"))  # temp files renamed or removed
    gif = imageio.v3.imread(a.gif, index=None)
    assert gif.shape[0] == a.frames and gif.shape[1:3] == (H // 2, W // 2)  # 10 fps: every frame


def test_frames_are_not_blank_and_change(videos):
    _, b = videos
    _, frames = _read(b.out)
    f = frames.astype(float)
    assert all(fr.std() > 20 for fr in f)  # a scene, not a flat colour
    assert np.abs(f[-1] - f[0]).mean() > 0.5  # the person walks, the robot moves
    assert np.abs(np.diff(f, axis=0)).mean(axis=(1, 2, 3)).min() > 0.02  # no frozen frames


def test_overlay_text_is_drawn(videos):
    a, b = videos
    fa, fb = _read(a.out)[1].astype(float), _read(b.out)[1].astype(float)
    size = O.font_size(H)
    panel = (slice(2, 2 + size), slice(2, W // 2))  # the first line of text
    rest = (slice(3 * H // 4, H), slice(0, W))  # below the panel (8 lines at most)
    k = len(fa) // 2
    assert np.abs(fa[k][panel] - fb[k][panel]).mean() > 15
    assert np.abs(fa[k][rest] - fb[k][rest]).mean() < 3  # same scene below the panel


def test_oracle_decides_at_first_decision_and_overlay_says_so(rollout):
    from hrc_sim.envs.policies import oracle

    world, env, _, _ = rollout
    hud = R.Hud("s", "oracle", len(world.phases))
    R.play_session(world, env, oracle, hud, on_step=lambda h: h.elapsed_s < 0.5)
    ep = next(e for e in env.episodes if e.phase_index == 0)
    first = hud.decisions[0]
    assert first.index == 0 and first.action == correct_action(ep.kind, ep.truth)
    assert abs(first.time_s - ep.decision_frames[0] / env.sessions[0].fps) < 1e-6
    text = "\n".join(t for t, _ in hud.lines())
    assert f"decision 0 @ 0.25 s: {ACTION_NAMES[first.action]}" in text
    assert "phase 1/" in text and "tree node: RUNNING" in text and "saved so far: +0.00" in text


def test_readouts_are_listed_with_the_best_action_marked():
    q = R.Readout("Q", np.array([0.1, 2.5, -1.0, 0.0, 0.3, -2.0]))
    text = [t for t, _ in O.readout_lines(q)]
    assert text[0].startswith("Q: ") and ">item1_L +2.50" in text[0] and len(text) == 2
    p = R.Readout("p", np.array([0.0, 0.1, 0.6, 0.1, 0.1, 0.1]), uncertainty=0.42)
    text = [t for t, _ in O.readout_lines(p)]
    assert ">item1_R 0.60" in text[0] and text[-1] == "uncertainty: 0.42"


def test_draw_overlay_changes_only_its_panel():
    frame = np.full((H, W, 3), 128, np.uint8)
    out = R.draw_overlay(frame, [("phase 1/4: box", (255, 255, 255))])
    assert out.shape == frame.shape and out.dtype == np.uint8
    assert np.abs(out[: O.font_size(H) + 4].astype(int) - 128).max() > 60
    assert (out[H // 2:] == 128).all()


def test_overlay_shows_the_separation_and_marks_a_contact():
    from hrc_sim.closed_loop.records import Tick

    def line(sep, sp, force):
        return O.separation_line(Tick(1.0, 0, "box", "wait", None, None, None, False, None,
                                      sep, sp, force))

    assert line(None, None, None) == ("separation > 1 m", (190, 190, 190))
    text, colour = line(0.4321, 0.25, None)
    assert text == "separation 0.43 m  S_p 0.25 m" and colour == (190, 190, 190)
    assert line(0.2, 0.25, None)[1] == (255, 170, 60)  # inside the protective distance
    text, colour = line(-0.01, 0.3, 123.4)
    assert text.startswith("CONTACT robot-person  123 N") and colour == (255, 80, 80)
    frame = np.full((H, W, 3), 128, np.uint8)
    marked = O.mark_contact(frame)
    assert (marked[0] == [255, 40, 40]).all() and (marked[:, -1] == [255, 40, 40]).all()
    assert (marked[10:-10, 10:-10] == 128).all() and (frame == 128).all()


@pytest.mark.parametrize("argv, needle", [
    (["--session", "0", "--out", "x.mp4"], "one of the arguments --policy --checkpoint"),
    (["--policy", "best", "--session", "0", "--out", "x.mp4"], "invalid choice"),
    (["--policy", "oracle", "--session", "0", "--width", "161", "--out", "x.mp4"], "even"),
    (["--policy", "oracle", "--session", "0", "--width", "4000", "--out", "x.mp4"], "16..1920"),
    (["--policy", "oracle", "--session", "0", "--fps", "0", "--out", "x.mp4"], "--fps"),
    (["--policy", "oracle", "--session", "0", "--camera", "side", "--out", "x.mp4"], "camera"),
    (["--policy", "oracle", "--session", "0", "--out", "x.avi"], ".mp4"),
    (["--policy", "oracle", "--session", "0", "--seconds", "-1", "--out", "x.mp4"], "--seconds"),
])
def test_bad_flags_give_one_line_errors(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = R.main(argv)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code != 0 and needle in err and "\n" not in err and err.startswith("error:")
    assert not list(tmp_path.iterdir())  # nothing written


def test_bad_session_and_checkpoint(rollout, capsys, tmp_path):
    _, _, data, _ = rollout
    out = tmp_path / "x.mp4"
    assert R.main(["--policy", "oracle", "--session", "3", "--split", "all", "--data", str(data),
                   "--out", str(out)]) == 1
    assert R.main(["--checkpoint", str(tmp_path), "--session", "0", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert "out of range" in err[0] and "not a training run" in err[1] and len(err) == 2
    assert not out.exists()


def test_a_run_filmed_on_other_data_says_so(tiny_run, capsys, tmp_path):
    """--data other than the checkpoint's own: a note names both before the work."""
    import json
    import shutil

    trained_on = Path(json.loads((tiny_run / "config.json").read_text())["data"])
    other = tmp_path / "other"
    shutil.copytree(trained_on, other)
    out = tmp_path / "x.mp4"
    assert R.main(["--checkpoint", str(tiny_run), "--session", "99", "--data", str(other),
                   "--out", str(out), "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("note: filming") and str(other) in err[0] and str(trained_on) in err[0]
    assert "out of range" in err[1] and not out.exists()
    assert R.main(["--checkpoint", str(tiny_run), "--session", "99", "--data", str(trained_on),
                   "--out", str(out), "--no-progress"]) == 1
    assert "note:" not in capsys.readouterr().err  # its own data: no note


def test_no_opengl_is_one_line(monkeypatch, capsys, tmp_path):
    def broken() -> str:
        raise GLUnavailable("no headless OpenGL (MUJOCO_GL=egl): test")

    monkeypatch.setattr(R, "check_rendering", broken)
    code = R.main(["--policy", "oracle", "--session", "0", "--out", str(tmp_path / "x.mp4")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and err == "error: no headless OpenGL (MUJOCO_GL=egl): test"


def test_no_shadows_reaches_the_renderer(rollout):
    """``--no-shadows`` (VideoSpec.shadows) turns the scene's shadow flag off in the video's
    renderer and removes the shadows, nothing else, once the lights' sum stays below 1: with
    the key light alone the frame only brightens where the shadows were. With all three lights
    (headlight, key, fill) MuJoCo's one-pass lighting clamps their sum on the textured floor,
    which the shadowed passes do not, so the floor comes out darker (about half of a 320x240
    overview's pixels, by more than 16 per channel on average)."""
    import mujoco

    world = rollout[0]
    args = R.build_parser().parse_args(["--policy", "oracle", "--session", "0", "--out", "x.mp4"])
    assert args.shadows is True and R.VideoSpec().shadows is R.SHADOWS is True
    assert R.build_parser().parse_args(["--policy", "oracle", "--session", "0", "--out",
                                        "x.mp4", "--no-shadows"]).shadows is False

    def draw(shadows: bool, key_only: bool) -> np.ndarray:
        renderer = R.FrameRenderer(world.model, 320, 240, "overview", shadows)
        try:
            scene = renderer.renderer.scene
            assert scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] == shadows
            renderer.renderer.update_scene(world.data, camera="overview")
            for i in range(scene.nlight if key_only else 0):
                if not scene.lights[i].castshadow:
                    scene.lights[i].diffuse[:] = 0.0
                    scene.lights[i].specular[:] = 0.0
            return renderer.renderer.render().astype(int).sum(-1)
        finally:
            renderer.close()

    lift = draw(False, True) - draw(True, True)  # summed over RGB
    assert (lift > 48).mean() > 0.02  # the shadows are gone
    assert (lift < -48).mean() < 0.001  # and nothing else changed
    full = draw(False, False) - draw(True, False)
    assert (full < -48).mean() > 0.2  # the clamped floor

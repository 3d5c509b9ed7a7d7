"""The packaging scene: compiles, is where the layout says, steps cleanly, renders YuMi."""

from __future__ import annotations

import subprocess
import sys

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from hrc_sim.cell.layout import DEFAULT_LAYOUT as LAY
from hrc_sim.cell.scene import home_qpos, load_model, render


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return load_model()


def _fresh(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model)
    data.ctrl[:] = model.key_ctrl[0]
    mujoco.mj_forward(model, data)
    return data


def test_scene_holds_the_cell_where_the_layout_says(model):
    data = _fresh(model)
    for name in ("yumi_body", "yumi_link_7_r", "gripper_l_base", "box1", "box2", "tape",
                 "bubble_sheet", "scanner", "item1_0", "item2_2"):
        assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0, name
    assert data.body("yumi_body").xpos[2] == pytest.approx(LAY.table_top + LAY.yumi_body_height)
    for k in (1, 2):
        np.testing.assert_allclose(data.body(f"bin{k}").xpos, LAY.bin_center(k), atol=1e-9)
        np.testing.assert_allclose(data.body(f"box{k}").xpos, LAY.storage_position(k), atol=1e-9)
    for p in ("L", "R"):
        np.testing.assert_allclose(data.site(f"pos_{p}").xpos[:2], LAY.box_position(p)[:2])
    assert model.nu == 16  # 14 arm joints + 2 grippers


def test_scene_steps_two_seconds_under_small_random_controls(model):
    data = _fresh(model)
    rng = np.random.default_rng(0)
    base = data.ctrl.copy()
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    items0 = {f"item{k}_{i}": data.body(f"item{k}_{i}").xpos.copy() for k in (1, 2)
              for i in range(LAY.items_per_bin)}
    for step in range(int(2.0 / model.opt.timestep)):
        if step % 50 == 0:
            data.ctrl[:] = np.clip(base + rng.normal(0, 0.05, model.nu), lo, hi)
        mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    for name, x0 in items0.items():  # items settle in their bins, nothing is knocked away
        assert np.linalg.norm(data.body(name).xpos[:2] - x0[:2]) < 0.01, name


def test_egl_render_shows_yumi(model):
    data = _fresh(model)
    rgb = render(model, data, "overview", 320, 240)
    assert rgb.shape == (240, 320, 3) and rgb.std() > 20
    with mujoco.Renderer(model, 240, 320) as r:
        r.enable_segmentation_rendering()
        r.update_scene(data, camera="overview")
        seg = r.render()
    yumi_root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "yumi_body")
    geom_ids = np.unique(seg[..., 0][seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM])
    yumi_geoms = [g for g in geom_ids if model.body_rootid[model.geom_bodyid[g]] == yumi_root]
    assert len(yumi_geoms) >= 10
    is_geom = seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM
    assert (np.isin(seg[..., 0], yumi_geoms) & is_geom).sum() > 500


def test_render_cli_from_another_directory(tmp_path):
    out = tmp_path / "x.png"
    res = subprocess.run([sys.executable, "-m", "hrc_sim.scene", "--render", str(out),
                          "--camera", "robot", "--width", "160", "--height", "120"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert iio.imread(out).shape == (120, 160, 3)
    bad = subprocess.run([sys.executable, "-m", "hrc_sim.scene", "--render", str(out),
                          "--camera", "ceiling"], cwd=tmp_path, capture_output=True, text=True)
    assert bad.returncode != 0 and "invalid choice" in bad.stderr

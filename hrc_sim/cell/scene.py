"""The packaging cell as a MuJoCo model, assembled with MjSpec from the parts in :mod:`layout`.

Floor and lights; the work table with YuMi (``yumi_body`` 0.1 m above the table top); two item
bins with their items (free bodies the grippers grasp); box positions L and R and the scanner;
the two box types; the box storage, air-bubble sheets and tape roll; an overview and a
robot-view camera; and ``human_attach``, where the kinematic humanoid is attached.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from hrc_sim.assets.yumi import YUMI_XML
from hrc_sim.cell.layout import DEFAULT_LAYOUT, Layout
from hrc_sim.util.atomic import atomic_path

CAMERAS = ("overview", "robot")
FLOOR_GRID_M = 0.5  # the floor's rendering grid, half a cell [m] (see _base_spec)
WOOD = (0.62, 0.48, 0.34, 1.0)
GREY = (0.55, 0.56, 0.58, 1.0)
SHEET = (0.80, 0.90, 0.95, 0.85)

# Collision classes: props collide with everything (contype 1, conaffinity 1).
_PROP = {"contype": 1, "conaffinity": 1}
_DIRECTIONAL = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL


def _box(body: mujoco.MjsBody, name: str | None, half: tuple[float, float, float],
         pos: tuple[float, float, float], rgba: tuple[float, ...], **kw) -> mujoco.MjsGeom:
    g = body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), pos=list(pos),
                      rgba=list(rgba), **kw)
    if name:
        g.name = name
    return g


def _open_box(body: mujoco.MjsBody, prefix: str, outer: tuple[float, float, float],
              wall: float, rgba: tuple[float, ...], mass: float | None = None) -> None:
    """Five thin walls (floor and four sides) of an open-top container; origin at the floor."""
    hx, hy, hz = outer[0] / 2, outer[1] / 2, outer[2] / 2
    w = wall / 2
    parts = {
        "floor": ((hx, hy, w), (0, 0, w)),
        "wall_px": ((w, hy, hz), (hx - w, 0, hz)),
        "wall_nx": ((w, hy, hz), (-hx + w, 0, hz)),
        "wall_py": ((hx, w, hz), (0, hy - w, hz)),
        "wall_ny": ((hx, w, hz), (0, -hy + w, hz)),
    }
    total = sum(8 * h[0] * h[1] * h[2] for h, _ in parts.values())
    for part, (half, pos) in parts.items():
        kw = dict(_PROP, friction=[0.8, 0.01, 0.001])
        if mass is not None:
            kw["mass"] = mass * (8 * half[0] * half[1] * half[2]) / total
        _box(body, f"{prefix}_{part}", half, pos, rgba, **kw)


def _table(world: mujoco.MjsBody, name: str, center: tuple[float, float],
           half: tuple[float, float], height: float, thickness: float = 0.04) -> None:
    body = world.add_body(name=name, pos=[center[0], center[1], 0.0])
    _box(body, f"{name}_top", (half[0], half[1], thickness / 2),
         (0, 0, height - thickness / 2), WOOD, **_PROP)
    leg = (0.025, 0.025, (height - thickness) / 2)
    for sx in (-1, 1):
        for sy in (-1, 1):
            _box(body, None, leg, (sx * (half[0] - 0.05), sy * (half[1] - 0.05), leg[2]), GREY,
                 contype=0, conaffinity=0)


@dataclass(frozen=True)
class SceneOptions:
    """What to put into the scene besides the fixed cell."""

    layout: Layout = DEFAULT_LAYOUT
    with_robot: bool = True
    attach_humanoid: Callable[[mujoco.MjSpec, mujoco.MjsFrame], None] | None = None


def build_spec(options: SceneOptions = SceneOptions()) -> mujoco.MjSpec:
    """The packaging cell as an (uncompiled) MjSpec (bodies added in a fixed order: their ids
    follow it)."""
    lay = options.layout
    spec = _base_spec(options)
    world = spec.worldbody
    top = lay.table_top
    _table(world, "work_table", lay.table_center, lay.table_half_size, top, lay.table_thickness)
    if options.with_robot:
        spec.body("yumi_body").pos = [0.0, 0.0, top + lay.yumi_body_height]
    _add_bins(world, lay)
    _add_positions_and_scanner(world, lay, top)
    _add_storage(world, lay)
    _add_side_table(world, lay)
    _add_cameras_and_human(spec, options, top)
    return spec


def _base_spec(options: SceneOptions) -> mujoco.MjSpec:
    """The robot's spec (or an empty one) with the cell's options, visuals, lights and floor."""
    # The robot's own spec is the base: its defaults, options, actuators and ``home`` keyframe
    # stay as written (attaching it instead would rename or drop them); props are added after it.
    spec = mujoco.MjSpec.from_file(str(YUMI_XML)) if options.with_robot else mujoco.MjSpec()
    spec.modelname = "packaging_cell"
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    spec.stat.center = [0.8, 0.0, 0.8]
    spec.stat.extent = 2.5
    spec.add_texture(name="skybox", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.3, 0.5, 0.7],
                     rgb2=[0.0, 0.0, 0.0], width=512, height=512)
    spec.add_texture(name="floor", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.42, 0.44, 0.46],
                     rgb2=[0.36, 0.38, 0.40], width=300, height=300)
    mat = spec.add_material(name="floor", texrepeat=[8, 8], reflectance=0.1)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor"
    world = spec.worldbody
    world.add_light(name="key", pos=[0.5, -1.0, 3.0], dir=[0, 0.3, -1], type=_DIRECTIONAL,
                    diffuse=[0.7, 0.7, 0.7], castshadow=True)
    world.add_light(name="fill", pos=[2.0, 2.0, 3.0], dir=[-0.4, -0.4, -1], type=_DIRECTIONAL,
                    diffuse=[0.35, 0.35, 0.35], castshadow=False)
    # size[2] is the plane's rendering grid (half a cell; physics ignores it). Lit only by
    # directional lights, the floor looks the same with 1 m cells as with 0.1 m ones (the grid
    # only samples per-vertex lighting; texture and shadows are per pixel), and 14 x 14 cells
    # instead of 122 x 122 save about a fifth of a video frame's CPU through software GL
    # (benchmarks/results/render_speed_look.png)
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[6, 6, FLOOR_GRID_M],
                   material="floor", **_PROP)

    return spec


def _add_bins(world: mujoco.MjsBody, lay: Layout) -> None:
    """Both item bins with their items (free bodies on a grid)."""
    for k in (1, 2):
        cx, cy, cz = lay.bin_center(k)
        hb = lay.bin_half_size
        b = world.add_body(name=f"bin{k}", pos=[cx, cy, cz])
        _open_box(b, f"bin{k}", (2 * hb[0], 2 * hb[1], 2 * hb[2]), lay.bin_wall,
                  lay.item_types[k - 1].rgba[:3] + (0.35,))
        item = lay.item_types[k - 1]
        for i, (ox, oy) in enumerate(_item_grid(lay, k)):
            body = world.add_body(name=f"item{k}_{i}",
                                  pos=[cx + ox, cy + oy, cz + lay.bin_wall + item.half_size[2]])
            body.add_freejoint(name=f"item{k}_{i}_free")
            _box(body, f"item{k}_{i}_geom", item.half_size, (0, 0, 0), item.rgba, mass=item.mass,
                 friction=[1.0, 0.02, 0.002], condim=4, **_PROP)


def _add_positions_and_scanner(world: mujoco.MjsBody, lay: Layout, top: float) -> None:
    """The box positions L and R (sites) and the barcode scanner."""
    for p in ("L", "R"):
        x, y, z = lay.box_position(p)
        world.add_site(name=f"pos_{p}", pos=[x, y, z + 0.0005], size=[0.06, 0.06, 0.0005],
                       type=mujoco.mjtGeom.mjGEOM_BOX, rgba=[0.9, 0.9, 0.2, 0.5])
    sx, sy, sz = lay.scanner_offset
    scanner = world.add_body(name="scanner", pos=[lay.box_positions["L"][0] + sx, 0.0, top])
    _box(scanner, "scanner_base", (0.03, 0.05, sz / 2), (0, 0, sz / 2), (0.15, 0.15, 0.15, 1),
         **_PROP)
    scanner.add_site(name="scanner", pos=[0, 0, sz + 0.01], size=[0.01, 0.01, 0.01],
                     rgba=[1, 0, 0, 1])


def _add_storage(world: mujoco.MjsBody, lay: Layout) -> None:
    """The storage table with one box of each type (free bodies, barcode sites)."""
    _table(world, "storage_table", _mid(lay.box_storage), (0.25, 0.5), lay.storage_height)
    for k in (1, 2):
        bt = lay.box_types[k - 1]
        x, y, z = lay.storage_position(k)
        body = world.add_body(name=f"box{k}", pos=[x, y, z])
        body.add_freejoint(name=f"box{k}_free")
        _open_box(body, f"box{k}", bt.size, bt.wall, bt.rgba, mass=bt.mass)
        body.add_site(name=f"barcode_box{k}", pos=[bt.size[0] / 2 + 0.001, 0, bt.size[2] / 2],
                      size=[0.001, 0.03, 0.015], type=mujoco.mjtGeom.mjGEOM_BOX,
                      rgba=[0.05, 0.05, 0.05, 1])


def _add_side_table(world: mujoco.MjsBody, lay: Layout) -> None:
    """The side table with the bubble-sheet stack, its top sheet and the tape roll."""
    side = _mid((lay.bubble_stack, lay.tape_roll))
    half_y = abs(lay.bubble_stack[1] - lay.tape_roll[1]) / 2 + 0.3
    _table(world, "side_table", side, (0.3, half_y), lay.side_table_height)
    bx, by, bz = lay.bubble_position()
    stack = world.add_body(name="bubble_stack", pos=[bx, by, bz])
    _box(stack, "bubble_stack_geom", (0.15, 0.12, 0.03), (0, 0, 0.03), SHEET, **_PROP)
    sheet = world.add_body(name="bubble_sheet", pos=[bx, by, bz + 0.062])
    sheet.add_freejoint(name="bubble_sheet_free")
    _box(sheet, "bubble_sheet_geom", (0.15, 0.12, 0.002), (0, 0, 0), SHEET, mass=0.02, **_PROP)
    tx, ty, tz = lay.tape_position()
    tape = world.add_body(name="tape", pos=[tx, ty, tz + 0.025])
    tape.add_freejoint(name="tape_free")
    tape.add_geom(name="tape_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.05, 0.025],
                  rgba=[0.85, 0.7, 0.35, 1.0], mass=0.15, **_PROP)


def _add_cameras_and_human(spec: mujoco.MjSpec, options: SceneOptions, top: float) -> None:
    """The cameras and the frame the humanoid is attached to (``options.attach_humanoid``)."""
    lay, world = options.layout, spec.worldbody
    world.add_camera(name="overview", pos=[2.7, -2.2, 2.2],
                     xyaxes=_look_at((2.7, -2.2, 2.2), (1.0, 0.0, 0.7)), fovy=55)
    world.add_camera(name="robot", pos=[-0.55, 0.0, top + 1.05],
                     xyaxes=_look_at((-0.55, 0.0, top + 1.05), (0.75, 0.0, top)), fovy=60)
    hx, hy = lay.human_start
    human = world.add_frame(name="human_attach", pos=[hx, hy, 0.0])
    if options.attach_humanoid is not None:
        options.attach_humanoid(spec, human)


def _look_at(pos: tuple[float, float, float], target: tuple[float, float, float]) -> list[float]:
    """Camera ``xyaxes`` that look from ``pos`` at ``target`` with the image's up along +z."""
    fwd = np.subtract(target, pos, dtype=float)
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    return [*right.tolist(), *up.tolist()]


def _mid(points: tuple[tuple[float, float], ...]) -> tuple[float, float]:
    xs, ys = zip(*points, strict=True)
    return (sum(xs) / len(xs), sum(ys) / len(ys))


def _item_grid(lay: Layout, k: int) -> list[tuple[float, float]]:
    """Item offsets from the bin centre, spread along the bin's y axis."""
    n = lay.items_per_bin
    span = lay.bin_half_size[1] - lay.bin_wall - 0.045  # room beside the end items for a gripper
    ys = np.linspace(-span, span, n) if n > 1 else np.zeros(1)
    return [(0.0, float(y)) for y in ys]


def load_model(options: SceneOptions = SceneOptions()) -> mujoco.MjModel:
    """The compiled packaging cell."""
    return build_spec(options).compile()


def home_qpos(model: mujoco.MjModel) -> np.ndarray:
    """The full qpos with YuMi at its ``home`` keyframe (props as built)."""
    qpos = model.qpos0.copy()
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        qpos[:] = model.key_qpos[key]
    return qpos


def render(model: mujoco.MjModel, data: mujoco.MjData, camera: str = "overview",
           width: int = 960, height: int = 720) -> np.ndarray:
    """One RGB frame (H x W x 3, uint8) from a named camera."""
    if camera not in CAMERAS:
        raise ValueError(f"unknown camera {camera!r}; expected one of {', '.join(CAMERAS)}")
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, camera=camera)
        return renderer.render()


def save_png(path: Path, image: np.ndarray) -> None:
    """Write a PNG atomically."""
    import imageio.v3 as iio

    with atomic_path(path, suffix=".png") as tmp:
        iio.imwrite(tmp, image)

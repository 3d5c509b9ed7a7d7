"""Retarget any motion clip onto the CMU humanoid with mink (per-frame differential IK).

One job: turn source keypoints (T, K, 3) into humanoid ``qpos`` (T, nq) whose keypoint sites follow
them. The method:

1. **Keypoints.** A source skeleton's joints are mapped to canonical keypoints
   (:data:`hrc_sim.humanoid.KEYPOINTS`) by a mapping dict (data, below: :data:`SOURCE_MAPPINGS`).
   A mapping value is a joint name or a tuple of joint names (their mean): ``pelvis`` is always
   the midpoint of the two hip joints, the one pelvis point every skeleton agrees on.
2. **Body shape.** The humanoid is reshaped to the source (:meth:`BodyShape.fit`): every segment
   (thigh, shin, foot, upper arm, forearm, hip and shoulder width, the three spine pieces and
   the neck) gets the source's median length. ``scale=<float>`` instead scales the whole body
   uniformly. Either way the humanoid moves in the source's world coordinates (metres, z up), so
   its hands meet the objects the source's hands meet; the scene plays ``qpos`` on
   ``humanoid_model(result.shape)``.
3. **IK.** One mink ``FrameTask`` per keypoint (position only: keypoints carry no orientation)
   on the ``kp_*`` sites, a low-cost ``PostureTask`` towards a relaxed standing pose (it settles
   the joints no keypoint sees: hands, fingers, toes, the split of a bend over the spine
   joints), a ``ConfigurationLimit`` on the humanoid's joint ranges, and the free root joint.
   The first frame starts from a root pose aligned to the source's hips and trunk and iterates
   to convergence; every later frame warm-starts from the previous solution and runs a few
   iterations (more while the error is still falling).

Our keypoint mappings and ``hrc_sim.mocap``'s (the ST-GCN's 17) come from one rig table,
:data:`hrc_sim.mocap.rigs.RIGS`; ours also track ``chest`` and ``neck`` and take the hip-joint
midpoint as ``pelvis`` (a BVH root joint sits 2 to 10 cm from it, depending on the rig).

Known limits: keypoints carry no orientation, so the hands' roll and the wrists, fingers and toes
follow the posture target; the rigid pelvis and torso of the humanoid cannot bend where a source
spine has more or fewer joints, which is where most of the remaining error sits (1 to 2 cm).

Run ``python -m hrc_sim.retarget CLIP.bvh --out OUT.npz``; it writes ``qpos`` (T, nq), ``fps``,
``errors`` (T, K, metres), ``keypoints`` (names), ``targets`` and the body shape, and prints
``mean_err_cm=... max_err_cm=...``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mink
import mujoco
import numpy as np

from hrc_sim.atomic import atomic_path
from hrc_sim.cli import run_cli
from hrc_sim.humanoid import (
    KEYPOINTS,
    BodyShape,
    humanoid_model,
    keypoint_sites,
)
from hrc_sim.mocap.rigs import RIGS, RigError, match_rig, retarget_keypoints


class RetargetError(ValueError):
    """Bad input to the retargeter (shapes, NaN, unknown names, missing files)."""


# Keys are canonical keypoints; values a source joint (centre), or a tuple whose mean is used.
SOURCE_MAPPINGS: dict[str, dict[str, str | tuple[str, ...]]] = {
    rig.key: retarget_keypoints(rig) for rig in RIGS}
"""Every known skeleton (:data:`hrc_sim.mocap.rigs.RIGS`); :func:`detect_mapping` picks the one
whose joints a clip has."""
ROKOKO21_KEYPOINTS, CMU_MOTIONBUILDER_KEYPOINTS, CMU_3DSMAX_KEYPOINTS, CC_KEYPOINTS = (
    list(SOURCE_MAPPINGS.values())[:4])
"""Our suit (``hrc_sim.mocap.ROKOKO21``), the CMU skeleton under cgspeed's MotionBuilder- and
3dsMax-friendly names, and the iClone Character Creator rig."""


@dataclasses.dataclass(frozen=True)
class IKConfig:
    """Solver settings. Costs are relative to a keypoint's position cost of 1 (per metre).

    Attributes:
        posture_cost: PostureTask cost per joint (small: keypoints dominate).
        damping: Levenberg-Marquardt damping of every step (keeps steps short and smooth).
        first_iterations: iterations on the first frame (from the aligned rest pose).
        iterations: minimum iterations per later frame.
        max_iterations: per-frame cap while the error keeps falling.
        tol: stop once an iteration lowers the summed squared error by less than this (m^2).
        rescue_err: a limb whose keypoint error exceeds this after a frame's iterations is
            re-solved from the seeds of :data:`TWIST_SEEDS` (m).
        rescue_iterations: iterations per seed.
        rescue_margin: after a rescue that leaves a limb above ``rescue_err``, the next one waits
            until its error has grown by this much (a pose the limits make unreachable would
            otherwise be re-tried every frame) (m).
    """

    posture_cost: float = 1e-2
    damping: float = 1e-4
    first_iterations: int = 60
    iterations: int = 2
    max_iterations: int = 8
    tol: float = 1e-6
    rescue_err: float = 0.03
    rescue_iterations: int = 20
    rescue_margin: float = 0.01


TWIST_SEEDS: dict[str, tuple[str, tuple[str, ...], tuple[float, ...]]] = {
    "l_arm": ("lhumerusry", ("l_elbow", "l_wrist"), (-1.2, -0.4, 0.0, 0.4, 1.2)),
    "r_arm": ("rhumerusry", ("r_elbow", "r_wrist"), (-1.2, -0.4, 0.0, 0.4, 1.2)),
    "l_leg": ("lfemurry", ("l_knee", "l_ankle", "l_toe"), (-0.8, 0.0, 0.8)),
    "r_leg": ("rfemurry", ("r_knee", "r_ankle", "r_toe"), (-0.8, 0.0, 0.8)),
}
"""Limb -> (twist joint, its keypoints, twist values to restart from). Warm-started IK can stick
with the upper arm or thigh twisted against a joint limit while another twist reaches the target
(the elbow and knee are hinges, so the twist decides where they can point); when a limb's error
stays above ``IKConfig.rescue_err`` the frame is re-solved from these twists and the best kept."""


@dataclasses.dataclass
class RetargetResult:
    """Humanoid motion and how well it follows the source.

    Attributes:
        qpos: (T, nq) configurations of ``humanoid_model(shape)``; root quaternion (w, x, y, z).
        errors: (T, K) distance of each keypoint site from its target, metres.
        fps: frames per second of the clip.
        names: the K keypoint names of ``errors`` and ``targets``.
        targets: (T, K, 3) the source keypoints, metres, z up.
        shape: the humanoid's body shape the motion was solved on.
    """

    qpos: np.ndarray
    errors: np.ndarray
    fps: float
    names: tuple[str, ...]
    targets: np.ndarray
    shape: BodyShape

    @property
    def mean_err(self) -> float:
        """Mean keypoint error over all frames and keypoints, metres."""
        return float(self.errors.mean())

    @property
    def max_err(self) -> float:
        """Largest keypoint error in the clip, metres."""
        return float(self.errors.max())

    def summary(self) -> str:
        """The one-line report the CLI prints."""
        return f"mean_err_cm={100 * self.mean_err:.2f} max_err_cm={100 * self.max_err:.2f}"

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write an ``.npz`` atomically (temp file in the same folder, then ``os.replace``)."""
        path = Path(path)
        seg_names = [n for n, _ in self.shape.segments]
        seg_values = [v for _, v in self.shape.segments]
        with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as f:
            np.savez(
                f, qpos=self.qpos, fps=np.float64(self.fps), errors=self.errors,
                keypoints=np.array(self.names), targets=self.targets,
                shape_scale=np.float64(self.shape.scale),
                shape_segments=np.array(seg_names, dtype=str),
                shape_factors=np.array(seg_values, dtype=float),
            )


def load_result(path: str | os.PathLike[str]) -> RetargetResult:
    """Read what :meth:`RetargetResult.save` wrote."""
    try:
        with np.load(path, allow_pickle=False) as z:
            shape = BodyShape(
                scale=float(z["shape_scale"]),
                segments=tuple(zip(z["shape_segments"].tolist(),
                                   z["shape_factors"].tolist(), strict=True)),
            )
            return RetargetResult(
                qpos=z["qpos"], errors=z["errors"], fps=float(z["fps"]),
                names=tuple(z["keypoints"].tolist()), targets=z["targets"], shape=shape)
    except (OSError, KeyError, ValueError) as e:
        raise RetargetError(f"{path}: not a retarget result ({e})") from e


# --- Keypoints from a source skeleton ---


def detect_mapping(joint_names: Sequence[str]) -> dict[str, str | tuple[str, ...]]:
    """The mapping of :data:`SOURCE_MAPPINGS` of the rig that fits ``joint_names``
    (:func:`hrc_sim.mocap.rigs.match_rig`), in the skeleton's own joint names."""
    try:
        rig, names = match_rig(tuple(joint_names))
    except RigError as exc:
        raise RetargetError(f"no known keypoint mapping fits this skeleton: {exc}") from None
    return {k: names[v] if isinstance(v, str) else tuple(names[j] for j in v)
            for k, v in SOURCE_MAPPINGS[rig.key].items()}


def keypoints_from_joints(
    positions: np.ndarray,
    joint_names: Sequence[str],
    mapping: Mapping[str, str | Sequence[str]],
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Canonical keypoints from world joint positions.

    Args:
        positions: (T, J, 3) joint positions, metres.
        joint_names: the J joint names.
        mapping: canonical keypoint -> joint name or tuple of joint names (mean).

    Returns:
        ``(keypoints (T, K, 3), names)`` in :data:`KEYPOINTS` order.
    """
    index = {n: i for i, n in enumerate(joint_names)}
    names, columns = [], []
    for kp in KEYPOINTS:
        if kp not in mapping:
            continue
        src = (mapping[kp],) if isinstance(mapping[kp], str) else tuple(mapping[kp])
        missing = [j for j in src if j not in index]
        if missing:
            raise RetargetError(f"keypoint {kp!r}: joint(s) {missing} not in the skeleton")
        columns.append(positions[:, [index[j] for j in src]].mean(axis=1))
        names.append(kp)
    unknown = set(mapping) - set(KEYPOINTS)
    if unknown:
        raise RetargetError(f"unknown keypoint name(s) in mapping: {sorted(unknown)}")
    return np.stack(columns, axis=1), tuple(names)


# --- The solver ---


def _frame(left: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Rotation whose columns are forward, left, up, from a left vector and a rough up vector."""
    y = left / np.linalg.norm(left)
    z = up - y * (up @ y)
    z /= np.linalg.norm(z)
    return np.stack([np.cross(y, z), y, z], axis=1)


def _initial_root(
    model: mujoco.MjModel, pose: np.ndarray, target: Mapping[str, np.ndarray]
) -> np.ndarray:
    """``pose`` with the root turned and moved so its pelvis and trunk meet the targets."""
    data = mujoco.MjData(model)
    data.qpos[:] = pose
    mujoco.mj_kinematics(model, data)
    sites = keypoint_sites()
    rest = {k: data.site(s).xpos.copy() for k, s in sites.items()}
    q = pose.copy()
    if {"l_hip", "r_hip"} <= target.keys():
        up_kp = next((k for k in ("neck", "chest", "spine", "head") if k in target), None)
        up_src = target[up_kp] - target["pelvis"] if up_kp and "pelvis" in target else (
            np.array([0.0, 0.0, 1.0]))
        up_rest = rest[up_kp] - rest["pelvis"] if up_kp else np.array([0.0, 0.0, 1.0])
        rot = _frame(target["l_hip"] - target["r_hip"], up_src) @ _frame(
            rest["l_hip"] - rest["r_hip"], up_rest).T
    else:
        rot = np.eye(3)
    quat_rot = np.empty(4)
    mujoco.mju_mat2Quat(quat_rot, rot.ravel())
    mujoco.mju_mulQuat(q[3:7], quat_rot, pose[3:7].copy())
    anchor = "pelvis" if "pelvis" in target else next(iter(target))
    q[:3] = target[anchor] - rot @ (rest[anchor] - pose[:3])
    return q


def _posture(model: mujoco.MjModel) -> np.ndarray:
    """A relaxed standing pose: legs straight under the hips, arms down, knees and elbows bent a
    little (the PostureTask's target; joint limits respected)."""
    q = model.qpos0.copy()
    # (the femur bodies are turned 20 degrees out in the XML: rz -/+0.35 brings the legs under
    # the hips; the humerus frames are mirrored, so the right arm comes down with rz < 0)
    bends = {"lfemurrz": -0.35, "rfemurrz": 0.35, "ltibiarx": 0.1, "rtibiarx": 0.1,
             "lhumerusrz": 1.3, "rhumerusrz": -1.3, "lradiusrx": 0.3, "rradiusrx": 0.3}
    for joint, value in bends.items():
        jnt = model.joint(joint)
        lo, hi = jnt.range
        q[jnt.qposadr[0]] = np.clip(value, lo, hi)
    for j in range(model.njnt):  # every hinge inside its range (qpos0 is 0, not always legal)
        if model.jnt_limited[j] and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
            adr = model.jnt_qposadr[j]
            lo, hi = model.jnt_range[j]
            q[adr] = np.clip(q[adr], lo + 1e-3, hi - 1e-3)
    return q


def _check_input(keypoints: np.ndarray, names: Sequence[str], fps: float) -> np.ndarray:
    kp = np.asarray(keypoints, dtype=float)
    if kp.ndim != 3 or kp.shape[2] != 3 or kp.shape[0] == 0:
        raise RetargetError(f"keypoints must have shape (T>0, K, 3), got {kp.shape}")
    if len(names) != kp.shape[1]:
        raise RetargetError(f"{len(names)} names for {kp.shape[1]} keypoints")
    unknown = [n for n in names if n not in KEYPOINTS]
    if unknown:
        raise RetargetError(f"unknown keypoint name(s) {unknown}; known: {', '.join(KEYPOINTS)}")
    if len(set(names)) != len(names):
        raise RetargetError(f"duplicate keypoint names in {list(names)}")
    if not np.all(np.isfinite(kp)):
        t, k = np.argwhere(~np.isfinite(kp))[0][:2]
        raise RetargetError(f"keypoints contain NaN/inf (first at frame {t}, {names[k]!r})")
    if not (np.isfinite(fps) and fps > 0):
        raise RetargetError(f"fps must be positive, got {fps}")
    return kp


def retarget(
    keypoints: np.ndarray,
    names: Sequence[str],
    fps: float,
    scale: float | None = None,
    config: IKConfig | None = None,
) -> RetargetResult:
    """Solve humanoid configurations whose keypoint sites follow the given keypoints.

    Args:
        keypoints: (T, K, 3) world positions in metres, z up.
        names: the K canonical keypoint names (:data:`hrc_sim.humanoid.KEYPOINTS`).
        fps: frames per second of the source.
        scale: ``None`` fits every segment of the humanoid to the source
            (:meth:`BodyShape.fit`); a number scales dm_control's humanoid uniformly by it
            (``1.0``: the humanoid as dm_control ships it).
        config: solver settings.

    Returns:
        The motion (``qpos`` for ``humanoid_model(result.shape)``) and per-frame errors.

    Raises:
        RetargetError: on wrong shapes, NaN, unknown or duplicate names, or a bad fps/scale.
    """
    kp = _check_input(keypoints, names, fps)
    names = tuple(names)
    config = config or IKConfig()
    if scale is None:
        shape = BodyShape.fit(kp, names)
    elif np.isfinite(scale) and scale > 0:
        shape = BodyShape.uniform(scale)
    else:
        raise RetargetError(f"scale must be positive, got {scale}")
    model = humanoid_model(shape)
    solver = _ClipSolver(model, names, kp[0], fps, config)
    n_frames = kp.shape[0]
    qpos = np.empty((n_frames, model.nq))
    errors = np.empty((n_frames, len(names)))
    for t in range(n_frames):
        qpos[t], errors[t] = solver.frame(t, kp[t])
    return RetargetResult(qpos=qpos, errors=errors, fps=float(fps), names=names,
                          targets=kp, shape=shape)


class _ClipSolver:
    """The IK of one clip, frame after frame: mink tasks on the keypoint sites, the posture
    task, the joint limits, and the limb rescues of :data:`TWIST_SEEDS`."""

    def __init__(self, model: mujoco.MjModel, names: tuple[str, ...], kp0: np.ndarray,
                 fps: float, config: IKConfig) -> None:
        sites = keypoint_sites()
        self.config = config
        self.site_ids = np.array([model.site(sites[n]).id for n in names])
        self.tasks = [mink.FrameTask(sites[n], "site", position_cost=1.0, orientation_cost=0.0)
                      for n in names]
        posture = mink.PostureTask(model, cost=config.posture_cost)
        relaxed = _posture(model)
        posture.set_target(relaxed)
        self.limits = [mink.ConfigurationLimit(model)]
        self.all_tasks = [*self.tasks, posture]
        start = _initial_root(model, relaxed, dict(zip(names, kp0, strict=True)))
        self.configuration = mink.Configuration(model, start)
        self.dt = 1.0 / fps
        index = {n: i for i, n in enumerate(names)}
        self.rescues = [(model.joint(joint).qposadr[0], [index[k] for k in kps if k in index],
                         seeds) for joint, kps, seeds in TWIST_SEEDS.values()]
        self.stuck = [0.0] * len(self.rescues)  # per limb: its error after a failed rescue

    def solve(self, target: np.ndarray, min_it: int, max_it: int) -> float:
        """Iterate the IK on one frame; returns the summed squared keypoint error."""
        configuration, config = self.configuration, self.config
        prev = np.inf
        for it in range(max_it):
            vel = mink.solve_ik(configuration, self.all_tasks, self.dt, solver="daqp",
                                damping=config.damping, limits=self.limits)
            configuration.integrate_inplace(vel, self.dt)
            sq = float(np.sum((configuration.data.site_xpos[self.site_ids] - target) ** 2))
            if it + 1 >= min_it and prev - sq < config.tol:
                break
            prev = sq
        return sq

    def error(self, target: np.ndarray) -> np.ndarray:
        """Per-keypoint distance (m) of the current solution from ``target``."""
        return np.linalg.norm(self.configuration.data.site_xpos[self.site_ids] - target, axis=1)

    def frame(self, t: int, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Solve frame ``t`` from the previous solution: (qpos, per-keypoint error)."""
        config = self.config
        for task, p in zip(self.tasks, target, strict=True):
            task.set_target(mink.SE3.from_translation(p))
        if t == 0:
            sq = self.solve(target, config.first_iterations, config.first_iterations)
        else:
            sq = self.solve(target, config.iterations, config.max_iterations)
        err = self.error(target)
        for i in range(len(self.rescues)):
            sq, err = self._rescue(i, t, target, sq, err)
        q = self.configuration.q
        q[3:7] /= np.linalg.norm(q[3:7])
        return q, err

    def _rescue(self, i: int, t: int, target: np.ndarray, sq: float,
                err: np.ndarray) -> tuple[float, np.ndarray]:
        """Retry limb ``i`` from its twist seeds when its error is large; keep the best."""
        config, configuration = self.config, self.configuration
        adr, kp_ids, seeds = self.rescues[i]
        limb_err = err[kp_ids].max() if kp_ids else 0.0
        if limb_err <= config.rescue_err:
            self.stuck[i] = 0.0
            return sq, err
        if limb_err <= self.stuck[i] + config.rescue_margin:
            return sq, err  # the last rescue of this limb found nothing better; the pose is hard
        best_q, best_sq = configuration.q.copy(), sq
        for seed in seeds:
            q_try = best_q.copy()
            q_try[adr] = seed
            configuration.update(q_try)
            n_it = config.first_iterations if t == 0 else config.rescue_iterations
            sq_try = self.solve(target, n_it, n_it)
            if sq_try < best_sq:
                best_q, best_sq = configuration.q.copy(), sq_try
        configuration.update(best_q)
        err = self.error(target)
        limb_err = err[kp_ids].max()
        self.stuck[i] = limb_err if limb_err > config.rescue_err else 0.0
        return best_sq, err


def retarget_clip(
    clip: Any,
    mapping: Mapping[str, str | Sequence[str]] | None = None,
    scale: float | None = None,
    config: IKConfig | None = None,
) -> RetargetResult:
    """Retarget an ``hrc_sim.mocap.Clip`` (any skeleton :data:`SOURCE_MAPPINGS` knows).

    Args:
        clip: a clip with ``positions() -> (T, J, 3)`` in metres (z up), ``fps`` and
            ``skeleton.names``.
        mapping: canonical keypoint -> joint(s); detected from the joint names when omitted.
        scale: see :func:`retarget`.
        config: solver settings.
    """
    joint_names = list(clip.skeleton.names)
    mapping = mapping if mapping is not None else detect_mapping(joint_names)
    kp, names = keypoints_from_joints(np.asarray(clip.positions()), joint_names, mapping)
    return retarget(kp, names, clip.fps, scale=scale, config=config)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: ``python -m hrc_sim.retarget CLIP.bvh --out OUT.npz``."""
    parser = argparse.ArgumentParser(prog="python -m hrc_sim.retarget", description=__doc__
                                     .split("\n\n")[0])
    parser.add_argument("clip", type=Path, help="a BVH file (any skeleton SOURCE_MAPPINGS knows)")
    parser.add_argument("--out", type=Path, required=True, help="the .npz to write")
    parser.add_argument("--scale", type=float, default=None,
                        help="uniform body scale instead of fitting every segment")
    parser.add_argument("--unit-scale", type=float, default=None,
                        help="metres per BVH unit (default: detected by the BVH reader)")
    parser.add_argument("--start", type=int, default=0, help="first frame to retarget")
    parser.add_argument("--stop", type=int, default=None, help="frame to stop before")
    args = parser.parse_args(argv)

    # RetargetError and the BVH reader's errors are ValueErrors: one line, exit 2
    return run_cli(lambda: _retarget_file(args), code=2)


def _retarget_file(args: argparse.Namespace) -> int:
    from hrc_sim.mocap import read_bvh  # the project's BVH reader (hrc_sim.mocap)

    if not args.clip.is_file():
        raise RetargetError(f"{args.clip}: no such file")
    if not args.out.parent.is_dir():
        raise RetargetError(f"{args.out}: folder {args.out.parent} does not exist")
    clip = read_bvh(args.clip, scale=args.unit_scale)
    joint_names = list(clip.skeleton.names)
    kp, names = keypoints_from_joints(np.asarray(clip.positions()), joint_names,
                                      detect_mapping(joint_names))
    kp = kp[args.start:args.stop]
    if len(kp) == 0:
        raise RetargetError(f"{args.clip}: --start {args.start} --stop {args.stop} selects no "
                            f"frame of its {clip.n_frames}")
    result = retarget(kp, names, clip.fps, scale=args.scale)
    result.save(args.out)
    print(result.summary())
    return 0


if __name__ == "__main__":
    sys.exit(main())

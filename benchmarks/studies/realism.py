"""Motion realism: the synthetic sessions measured against real mocap, the same way on both.

    python benchmarks/studies/realism.py [--sessions 40] [--motion v1 v2] [--real DIR ...]
                                 [--run RUN_DIR] [--out DIR] [--publish]

Real clips: ``../shared/mocap/cmu`` (when present) plus every ``--real DIR`` (its ``*.bvh``; a
folder without one is an error), on any rig of :data:`hrc_sim.human.mocap.rigs.RIGS` (the rigs the
retargeter reads). A measure a clip cannot give (no walking bout, no step, no foot contact) is
left out of that measure's real range and reported as absent, with the reason.

Synthetic: for each motion style of ``--motion`` (:mod:`hrc_sim.human.mocap.styles`; default both v1
and v2), the first ``--sessions`` sessions of the default data set in that style
(``hrc_sim.human.mocap.default_dataset``: 200 sessions, seed 0, the generator's defaults; generated
once and cached; where a style's 200-session set is not cached, only the first ``--sessions``
are generated), which take the eight partners in turn. Both
are mapped onto the 17 keypoints of ``hrc_sim.human.mocap.KEYPOINTS`` with the rig table
(``mapping_for``) and measured by :mod:`hrc_sim.human.mocap.realism` (definitions and thresholds
there and in the section). A leading T-pose frame (both wrists at shoulder height, far apart)
is dropped.

The Fréchet distance is taken in the latent space of the ST-GCN VAE of ``--run DIR``
(``DIR/vae.pt``) between 25-frame windows of walking (mean pelvis speed above 0.5 m/s, a window
every 5 frames at 100 Hz), on the 21 suit joints. Real clips are brought into the VAE's input
frame: resampled to 100 Hz, the floor (1st percentile of the lowest foot point) moved to the
synthetic floor, and each window turned and moved so that its first-frame pelvis and heading
are those of a randomly drawn synthetic walking window (the VAE reads world coordinates, and
the real clips walk anywhere). One real clip is one person on one rig, so it is compared with one
synthetic partner: the real range is, for each real clip, its distance to the other real clips'
windows; the synthetic value is, for each real clip, the median over partners of the distance
of as many windows of one partner (mean of 5 draws) to the same other real clips' windows, so
both use the same reference and the same sample sizes. Beside it: all synthetic against all
real windows, and the synthetic train partners against the test partners (the scale of a
difference between people the learner has to bridge anyway).

Writes ``realism.json`` (every per-clip and per-session figure), ``realism.png`` and the
``realism`` block of its page into ``--out``; ``--publish`` writes the published ones
(``benchmarks/results/realism.{json,png}`` and the block of ``docs/results/realism.md``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.human.mocap import (
    KEYPOINTS,
    ROKOKO21,
    GeneratorConfig,
    MocapError,
    default_dataset,
    keypoints,
    load_session,
    mapping_for,
    read_bvh,
    session_files,
)
from hrc_sim.human.mocap import realism as R
from hrc_sim.human.mocap.dataset import cache_root, dataset_key
from hrc_sim.human.mocap.rigs import RigError, match_rig
from hrc_sim.human.mocap.skeleton import rig_keypoints
from hrc_sim.human.mocap.styles import DEFAULT_MOTION, MOTION_STYLES

HERE = Path(__file__).resolve().parent

CMU = HERE.parents[2] / "shared" / "mocap" / "cmu"
WINDOW, WINDOW_STRIDE, FD_DRAWS = 25, 5, 5

PLAIN_WALKS = ("006_01", "007_04", "02_01", "131_01")
"""The CMU clips that are plain walks (``006_02`` walks while dribbling a ball: its arms are
busy, so it is left out of the arm ranges)."""

LITERATURE = {
    "reach_peak_over_mean": (1.7, 2.0),
    "reach_time_to_peak": (0.4, 0.6),
    "reach_bell_r2": (0.9, 1.0),
}
"""Bands for point-to-point reaches, from the motor-control literature: bell-shaped hand speed
(Morasso 1981; Flash and Hogan 1985), peak about 1.8x the mean (the minimum-jerk model's 1.875),
the peak near the middle of the movement. The band edges are our reading, not a measurement:
there is no real reaching clip here."""

SUIT_FROM_RIG = {"chest": "chest", "neck": "neck", "l_shoulder": "neck", "r_shoulder": "neck"}
"""For the VAE only: the four suit joints the 17 keypoints lack, from the rig table's trunk
joints (:data:`hrc_sim.human.mocap.rigs.RIGS`). The CMU rigs have no clavicle joint with an offset,
so
the clavicle roots take the base of the neck on every rig (ours sit 4 cm below it and 3 cm to
the side)."""


# --- loading ------------------------------------------------------------------------------------

def drop_tpose(kp: np.ndarray) -> int:
    """Number of leading T-pose frames: both wrists within 12 cm of their shoulder's height and
    over 1.2 m apart horizontally."""
    k = {n: i for i, n in enumerate(KEYPOINTS)}
    n = 0
    while n < len(kp) - 2:
        f = kp[n]
        level = all(abs(f[k[f"{s}_hand"], 2] - f[k[f"{s}_upper_arm"], 2]) < 0.12 for s in "lr")
        apart = np.linalg.norm(f[k["l_hand"], :2] - f[k["r_hand"], :2]) > 1.2
        if not (level and apart):
            break
        n += 1
    return n


def suit_frames(clip) -> np.ndarray:
    """(T, 21, 3) positions of the suit's joints (ROKOKO21 order) for any rig of the table,
    matched as :func:`~hrc_sim.human.mocap.rigs.match_rig` matches (namespace prefixes and case
    ignored), as the keypoints and the retargeter are."""
    names = clip.skeleton.names
    if names == ROKOKO21.names:
        return clip.positions()
    try:
        rig, theirs = match_rig(names, str(clip.source))
    except RigError as exc:
        raise MocapError(str(exc)) from None
    full = {**rig_keypoints(rig), **{j: getattr(rig, part) for j, part in SUIT_FROM_RIG.items()}}
    return clip.positions()[:, [names.index(theirs[full[j]]) for j in ROKOKO21.names]]


def load_real(folders: list[Path]) -> list[dict]:
    """Every real clip of the folders: name, fps, keypoints, suit frames, T-pose frames dropped."""
    out = []
    for folder in folders:
        files = sorted(folder.glob("*.bvh")) if folder.is_dir() else []
        if not files:
            raise ValueError(f"{folder}: no .bvh file in this folder"
                             if folder.is_dir() else f"{folder}: not a folder")
        for f in files:
            clip = read_bvh(f)
            try:
                kp = keypoints(clip, mapping_for(clip.skeleton))
                suit = suit_frames(clip)
            except MocapError as exc:  # the rig table's message does not name the file
                msg = str(exc)
                raise MocapError(msg if msg.startswith(str(f)) else f"{f}: {msg}") from None
            skip = drop_tpose(kp)
            out.append({"name": f.stem, "path": str(f), "fps": float(clip.fps),
                        "kp": kp[skip:], "suit": suit[skip:], "tpose": skip})
    names = [c["name"] for c in out]
    if len(set(names)) != len(names):
        raise ValueError(f"real clips with the same name in two folders: {sorted(names)}")
    return out


def load_synthetic(n: int, motion: str = "v1") -> tuple[Path, list[dict]]:
    """The first ``n`` sessions of the default data set in motion style ``motion``: from the
    cached 200-session set when there is one, else from an ``n``-session set of the same seed
    (session i depends only on the seed and i, so these are the same sessions, and the rest
    of the 200 are not generated for nothing)."""
    cfg = GeneratorConfig(motion=motion)
    full = cache_root() / "sessions" / dataset_key(200, 0, cfg)
    folder = full if (full / "manifest.json").is_file() else default_dataset(
        sessions=max(n, 1), config=cfg, workers=1)
    files = session_files(folder)[:n]
    out = []
    for f in files:
        clip, ann = load_session(f)
        out.append({"name": f.stem, "partner": ann["partner"], "fps": float(clip.fps),
                    "kp": keypoints(clip, mapping_for(clip.skeleton)),
                    "suit": clip.positions()})
    return folder, out


# --- the table ----------------------------------------------------------------------------------

def _nanmedian(values) -> float:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=np.float64)
    return float(np.median(v)) if v.size else float("nan")


def per_clip_values(m: dict) -> dict[str, float]:
    """The scalar figures of one measured clip (:func:`hrc_sim.human.mocap.realism.measure`); NaN
    where the clip cannot give one (:func:`absent` says why)."""
    st, nan = m["steps"], float("nan")
    walks = m["walking_s"] > 0
    out = {
        "walk_speed_median": m["walking_speed"]["median"],
        "walk_speed_p95": m["walking_speed"]["p95"],
        "cadence": _nanmedian(s["cadence"] for s in st),
        "step_length": _nanmedian(s["step_length"] for s in st),
        "walk_ratio_mm": 1000 * _nanmedian(s["walk_ratio"] for s in st),
        "foot_sliding_cm_s": 100 * m["foot_sliding_walking"]["median"],
        "foot_contact_share": m["foot_sliding_walking"]["contact_share"] if walks else nan,
        "trunk_pitch_deg": m["trunk_pitch_walking"],
        "trunk_pitch_swing_deg": m["trunk_pitch_swing_walking"],
    }
    for part in R.BODY_PARTS:  # every part, whether or not the clip walks
        row = m["derivatives_walking"].get(part, {})
        out[f"{part}_speed_p99"] = row.get("speed_p99", nan)
        out[f"{part}_acc_p95"] = row.get("acc_p95", nan)
        out[f"{part}_jerk_p95"] = row.get("jerk_p95", nan)
    return out


STEP_KEYS = ("cadence", "step_length", "walk_ratio_mm")


def absent(m: dict) -> dict[str, str]:
    """Why each figure of :func:`per_clip_values` that a measured clip cannot give is missing
    (``{key: reason}``; the figures it gives are not listed)."""
    out = {}
    for key, value in per_clip_values(m).items():
        if np.isfinite(value):
            continue
        if key.startswith("walk_speed"):
            out[key] = f"the pelvis never moves faster than {R.MOVING_V:g} m/s"
        elif m["walking_s"] == 0:
            out[key] = (f"no walking bout (the pelvis faster than {R.WALK_V:g} m/s for "
                        f"{R.BOUT_MIN_S:g} s or more)")
        elif key in STEP_KEYS and not m["steps"]:
            out[key] = "no step (two landings of opposite feet while walking)"
        elif key == "foot_sliding_cm_s":
            out[key] = "no foot contact while walking"
        else:
            out[key] = "no valid value on this clip"
    return out


ROWS = [  # key, label, unit, real clips: "walks" all, "plain" the plain walks and every --real
    # clip, "lit" the literature bands
    ("walk_speed_median", "walking speed, median (>0.2 m/s)", "m/s", "walks"),
    ("walk_speed_p95", "walking speed, p95 (>0.2 m/s)", "m/s", "walks"),
    ("cadence", "cadence, median step", "steps/min", "walks"),
    ("step_length", "step length, median step", "m", "walks"),
    ("walk_ratio_mm", "walk ratio (step length / cadence)", "mm/(step/min)", "walks"),
    ("foot_sliding_cm_s", "foot sliding (lowest point, within 2 cm)", "cm/s", "walks"),
    ("foot_contact_share", "share of foot-frames in contact", "", "walks"),
    ("trunk_speed_p99", "trunk joint speed p99", "m/s", "walks"),
    ("trunk_acc_p95", "trunk joint acceleration p95", "m/s^2", "walks"),
    ("trunk_jerk_p95", "trunk joint jerk p95", "m/s^3", "walks"),
    ("arms_speed_p99", "elbow/wrist speed p99", "m/s", "plain"),
    ("arms_acc_p95", "elbow/wrist acceleration p95", "m/s^2", "plain"),
    ("arms_jerk_p95", "elbow/wrist jerk p95", "m/s^3", "plain"),
    ("legs_speed_p99", "knee/ankle/toe speed p99", "m/s", "walks"),
    ("legs_acc_p95", "knee/ankle/toe acceleration p95", "m/s^2", "walks"),
    ("legs_jerk_p95", "knee/ankle/toe jerk p95", "m/s^3", "walks"),
    ("trunk_pitch_deg", "trunk pitch, median (forward +)", "deg", "walks"),
    ("trunk_pitch_swing_deg", "trunk pitch swing (p95 - p5)", "deg", "walks"),
    ("reach_peak_over_mean", "reach hand speed, peak / mean", "", "lit"),
    ("reach_time_to_peak", "reach time to peak / duration", "", "lit"),
    ("reach_bell_r2", "reach bell shape, R^2 vs minimum jerk", "", "lit"),
]


def is_cmu(clip: dict) -> bool:
    """One of the five CMU clips (from ``../shared/mocap/cmu`` or a copy under its name, such as
    ``tests/data/cmu``), whose content the ranges' clip choice knows."""
    return Path(clip["path"]).parent == CMU or clip["name"] in (*PLAIN_WALKS, "006_02")


def table(real: list[dict], syn: list[dict], fd: dict | None) -> list[dict]:
    """One row per measure: real range and its clips, the clips it is absent from and why,
    synthetic median and p10-p90, inside (None where either side has no value)."""
    rv = {c["name"]: per_clip_values(c["measures"]) for c in real}
    why = {c["name"]: absent(c["measures"]) for c in real}
    sv = [per_clip_values(s["measures"]) for s in syn]
    reaches = [r for s in syn for r in s["measures"]["reaches"]]
    rows = []
    for key, label, unit, source in ROWS:
        if source == "lit":
            lo, hi = LITERATURE[key]
            vals = np.array([r[key.removeprefix("reach_")] for r in reaches])
            clips = "literature (no real reach clip)"
            per_session = [_nanmedian(r[key.removeprefix("reach_")] for r in s["measures"]
                                      ["reaches"]) for s in syn]
            value = float(np.median(vals)) if vals.size else float("nan")
            gone: dict[str, str] = {}
        else:
            names = [c["name"] for c in real if source == "walks" or not is_cmu(c)
                     or c["name"] in PLAIN_WALKS]
            reals = [rv[n][key] for n in names if np.isfinite(rv[n][key])]
            lo, hi = (min(reals), max(reals)) if reals else (float("nan"), float("nan"))
            clips = ", ".join(n for n in names if np.isfinite(rv[n][key]))
            gone = {n: why[n][key] for n in names if key in why[n]}
            per_session = [s[key] for s in sv]
            value = _nanmedian(per_session)
        fin = [x for x in per_session if np.isfinite(x)]
        spread = (float(np.percentile(fin, 10)), float(np.percentile(fin, 90))) if fin else \
            (float("nan"), float("nan"))
        known = np.isfinite(value) and np.isfinite(lo)
        rows.append({"key": key, "label": label, "unit": unit, "real": (lo, hi), "clips": clips,
                     "absent": gone, "synthetic": value, "synthetic_p10_p90": spread,
                     "inside": bool(lo <= value <= hi) if known else None})
    if fd is not None and "skipped" not in fd:
        rows.append({"key": "frechet_latent", "label": "Fréchet distance, VAE latents of "
                     "25-frame walking windows", "unit": "", "real": tuple(fd["real_range"]),
                     "clips": ", ".join(fd["per_clip"]),
                     "absent": {c["name"]: "fewer than two 25-frame walking windows" for c in real
                                if c["name"] not in fd["per_clip"]},
                     "synthetic": fd["synthetic_median"],
                     "synthetic_p10_p90": tuple(fd["synthetic_range"]),
                     "inside": bool(fd["synthetic_median"] <= fd["real_range"][1])})
    return rows


# --- the VAE ------------------------------------------------------------------------------------

_J = {n: i for i, n in enumerate(ROKOKO21.names)}
_FOOT = [_J[n] for n in ("l_foot", "l_toe", "r_foot", "r_toe")]


def _pelvis(frames: np.ndarray) -> np.ndarray:
    return 0.5 * (frames[:, _J["l_thigh"]] + frames[:, _J["r_thigh"]])


def _heading(frame: np.ndarray) -> float:
    left = frame[_J["l_thigh"]] - frame[_J["r_thigh"]]
    return float(np.arctan2(-left[0], left[1]))  # facing = left x up


def _floor(frames: np.ndarray) -> float:
    return float(np.percentile(frames[:, _FOOT, 2].min(axis=1), 1))


def walking_windows(frames: np.ndarray, fps: float) -> np.ndarray:
    """(M, 25, 21, 3) walking windows at 100 Hz, one every 5 frames."""
    x = R.resample(frames, fps) if abs(fps - R.RATE) > 1e-3 else frames
    p = _pelvis(x)[:, :2]
    h = int(round(0.5 * R.SPEED_STEP_S * R.RATE))
    v = np.zeros(len(x))
    v[h:-h] = np.linalg.norm(p[2 * h:] - p[:-2 * h], axis=1) / R.SPEED_STEP_S
    starts = [s for s in range(0, len(x) - WINDOW + 1, WINDOW_STRIDE)
              if v[s:s + WINDOW].mean() > R.WALK_V]
    if not starts:
        return np.zeros((0, WINDOW, x.shape[1], 3))
    return np.stack([x[s:s + WINDOW] for s in starts])


def place_like(win: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``win`` turned about z and moved so its first-frame pelvis and heading are ``ref``'s."""
    d = _heading(ref[0]) - _heading(win[0])
    c, s = np.cos(d), np.sin(d)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    p0, q0 = _pelvis(win[:1])[0], _pelvis(ref[:1])[0]
    out = (win - [p0[0], p0[1], 0.0]) @ rot.T
    out[..., :2] += q0[:2]
    return out


def vae_motion(run: Path | None) -> str:
    """The motion style of the windows ``run``'s VAE was trained on (a run folder from before
    motion styles has no ``motion`` key: v1)."""
    if run is None:
        return DEFAULT_MOTION
    return json.loads((run / "config.json").read_text()).get("motion", "v1")


def frechet_rows(run: Path | None, real: list[dict], syn: list[dict], seed: int = 0) -> dict:
    """Fréchet distances in the VAE's latent space (see the module docstring)."""
    if run is None:
        return {"skipped": "no --run given (a training run folder with vae.pt)"}
    vae_path = run / "vae.pt"
    if not vae_path.is_file():
        raise ValueError(f"{run}: no vae.pt in this run folder")
    import torch

    from hrc_sim.agents import encode_windows, load_vae

    torch.set_num_threads(1)
    vae = load_vae(str(vae_path))
    rng = np.random.default_rng(seed)
    syn_floor = float(np.median([_floor(s["suit"]) for s in syn]))
    sw = np.concatenate([walking_windows(s["suit"], s["fps"]) for s in syn])
    if len(sw) < 2:
        return {"skipped": "the synthetic sessions have no walking windows"}

    def encode(w: np.ndarray) -> np.ndarray:
        return encode_windows(vae, np.ascontiguousarray(w.transpose(0, 3, 1, 2), np.float32))

    z_syn = encode(sw)
    partner_of = np.concatenate([[s["partner"]] * len(walking_windows(s["suit"], s["fps"]))
                                 for s in syn])
    by_partner = {p: z_syn[partner_of == p] for p in sorted(set(partner_of))}
    z_real = {}
    for c in real:
        frames = c["suit"].copy()
        frames[..., 2] += syn_floor - _floor(frames)
        w = walking_windows(frames, c["fps"])
        if len(w) >= 2:
            refs = sw[rng.integers(0, len(sw), len(w))]
            z_real[c["name"]] = encode(np.stack([place_like(a, b) for a, b in zip(w, refs,
                                                                                   strict=True)]))
    if len(z_real) < 2:
        return {"skipped": "fewer than two real clips with walking windows"}
    per_clip = {}
    for name, z in z_real.items():
        others = np.concatenate([v for k, v in z_real.items() if k != name])
        fd_syn = []
        for zp in by_partner.values():
            if len(zp) >= len(z):
                fd_syn.append(np.mean([R.frechet_distance(
                    zp[rng.choice(len(zp), len(z), replace=False)], others)
                    for _ in range(FD_DRAWS)]))
        per_clip[name] = {"windows": len(z), "real": R.frechet_distance(z, others),
                          "synthetic_partners": [float(x) for x in fd_syn],
                          "synthetic": float(np.median(fd_syn)) if fd_syn else float("nan")}
    real_fd = [v["real"] for v in per_clip.values()]
    syn_fd = [v["synthetic"] for v in per_clip.values() if np.isfinite(v["synthetic"])]
    if not syn_fd:
        return {"skipped": "no synthetic partner has as many walking windows as a real clip"}
    train = np.isin(partner_of, [p for p in by_partner if p not in ("p6", "p7")])
    return {"vae": str(vae_path), "latent_dim": int(z_syn.shape[1]),
            "synthetic_windows": len(z_syn),
            "real_windows": int(sum(len(z) for z in z_real.values())), "per_clip": per_clip,
            "real_range": [min(real_fd), max(real_fd)],
            "synthetic_range": [min(syn_fd), max(syn_fd)],
            "synthetic_median": float(np.median(syn_fd)),
            "all_synthetic_vs_all_real": R.frechet_distance(
                z_syn, np.concatenate(list(z_real.values()))),
            "train_vs_test_partners": R.frechet_distance(z_syn[train], z_syn[~train])
            if train.any() and (~train).any() else float("nan")}


# --- output -------------------------------------------------------------------------------------

def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _fmt(x: float) -> str:
    if not np.isfinite(x):
        return "n/a"
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:.2f}" if abs(x) < 10 else f"{x:.1f}"


def reach_count(syn: list[dict]) -> str:
    """How many reaches the synthetic sessions gave, for the section."""
    n = sum(len(s["measures"]["reaches"]) for s in syn)
    return f"{n} reaches in {len(syn)} sessions"


def clip_floor_range(real: list[dict]) -> str:
    """Real foot sliding with a floor fixed over each clip, min-max (cm/s), for the section."""
    v = [100 * c["measures"]["foot_sliding_walking_clip_floor"]["median"] for c in real]
    v = [x for x in v if np.isfinite(x)]
    return f"{min(v):.1f}-{max(v):.1f}" if v else "n/a"


NOT_HELD = {
    "walk_speed_median": "every walk of the cell is 1-2 m from rest to rest (median 1.2 m) and "
    "spends most of its time speeding up and slowing down, while four of the five real clips "
    "are cut from long walks (cruise); the like-for-like real figure is `131_01`, a "
    "start-walk-stop (0.87). A style keeps each walk's duration (no event may move), so the "
    "median speed of a walk is fixed by the task.",
    "step_length": "a step's pelvis path in a 1-2 m walk of 2-3 steps from rest to rest cannot "
    "reach a cruise step: the first and last steps are short. The v2 partners' cruise steps "
    "are 0.64-0.84 m (walk ratio 6.9 mm), the real ones 0.65-0.80.",
    "walk_ratio_mm": "as the step length: the short first and last steps of the cell's walks.",
    "reach_bell_r2": "the band is our reading of the literature, not a measurement; a reach "
    "first heads for the middle of the two alternatives and turns to the chosen one (the "
    "box-type cue, which a style must keep), and the trunk's bend and squat add to the hand's "
    "speed. Letting the trunk follow the hand's blend (`reach_sync`) lowered R^2 (0.87 -> "
    "0.85), so v2 keeps v1's reaches.",
}
"""Why a measure of v2 stays outside the real range (for the section)."""


def absent_note(real: list[dict], unmeasured: dict[str, str]) -> list[str]:
    """The section's lines on the measures some real clips cannot give and on the clips that
    give none (none of either: no lines)."""
    labels = {key: label for key, label, _, _ in ROWS}
    items = [f"- `{name}`: every measure: {why}." for name, why in unmeasured.items()]
    for c in real:
        by_reason: dict[str, list[str]] = {}
        for key, why in absent(c["measures"]).items():
            by_reason.setdefault(why, []).append(labels.get(key, key))
        items += [f"- `{c['name']}`: {'; '.join(keys)}: {why}." for why, keys in by_reason.items()]
    if not items:
        return []
    return ["", "Absent from the real ranges (measures a clip cannot give):", "", *items]


def markdown(versions: dict[str, dict], args: argparse.Namespace, real: list[dict],
             seconds: float, figure: str = "results/realism.png",
             unmeasured: dict[str, str] | None = None) -> str:
    """The page's block (``figure``: the link to the figure; ``unmeasured``: the real
    clips left out, and why)."""
    names = list(versions)
    first = versions[names[0]]
    syn, fd = first["syn"], first["fd"]
    n = len(syn)
    cols = " | ".join(f"{m} (p10-p90 over sessions) | in" for m in names)
    lines = [
        "## Motion realism: synthetic sessions against real mocap "
        "(`benchmarks/studies/realism.py`)",
        "",
        f"`python benchmarks/studies/realism.py --sessions {n} --motion {' '.join(names)}"
        + (f" --run {args.run}" if args.run else "") + "`"
        + f" ({seconds:.0f} s on the shared machine). Synthetic: the first {n} sessions of the "
        "default data set in each motion style (`hrc_sim.human.mocap.styles`; seed 0, generator "
        f"defaults, all eight partners; the default data set's motion is {DEFAULT_MOTION}; v2 "
        "is the style held to these figures, v1 the first one, with the same plans and phase "
        "events). Real: "
        + ", ".join(f"`{c['name']}`" for c in real)
        + " (CMU; gait measures from all of them, arm measures from the plain walks only, "
        "since `006_02` dribbles a ball). Both mapped onto the 17 keypoints, resampled to "
        "100 Hz and low-passed alike (gaussian, 20 ms); gait, sliding, derivative and trunk "
        "measures over walking frames only (pelvis faster than 0.5 m/s for 1 s or more). "
        "Definitions: `hrc_sim/human/mocap/realism.py`.",
        "",
        "- **Foot sliding**: per foot, the lowest of its ankle and toe joints in each frame; "
        "contact = within 2 cm of that foot's lowest height within 2 s around the frame (the "
        "CMU floors are not level: the lowest foot point rises 3-8 cm over a walk); the figure "
        "is the median horizontal speed of the lowest point over contact frames. Real feet "
        "roll (heel to toe) and carry suit jitter, so real sliding is not zero. With one floor "
        "per clip (1st percentile) instead: real " + clip_floor_range(real) + " cm/s.",
        "- **Steps**: a landing ends a stretch of 0.15 s or more with the toe joint faster "
        "than 0.3 m/s; a step is two landings of opposite feet 0.25-1.2 s apart; step length = the "
        "pelvis path over it. Walk ratio = step length / cadence, nearly constant over speed.",
        "- **Reaches**: hand-speed stretches above 0.15 m/s, split where the speed dips below "
        "half the smaller neighbouring peak, peaking above 0.4 m/s with the pelvis below "
        "0.25 m/s, extended to rest (both ends below a fifth of the peak), 0.3-2.5 s long and "
        "nearly straight; held to the motor-control literature (no real packaging clip): "
        "bell-shaped, peak about 1.8x the mean (minimum jerk: 1.875). The band edges are our "
        "reading. Synthetic: " + "; ".join(f"{m}: {reach_count(v['syn'])}"
                                           for m, v in versions.items()) + ".",
        "",
        f"| measure | unit | real range | from | {cols} |",
        "| --- | --- | --- | --- | " + " | ".join("--- | ---" for _ in names) + " |",
    ]
    by_key = {m: {r["key"]: r for r in v["rows"]} for m, v in versions.items()}
    for r in first["rows"]:
        lo, hi = r["real"]
        cells = []
        for m in names:
            q = by_key[m].get(r["key"])
            if q is None:
                cells.append("n/a | n/a")
                continue
            s_lo, s_hi = q["synthetic_p10_p90"]
            mark = {True: "yes", False: "**no**", None: "n/a"}[q["inside"]]
            cells.append(f"{_fmt(q['synthetic'])} ({_fmt(s_lo)}-{_fmt(s_hi)}) | {mark}")
        lines.append(f"| {r['label']} | {r['unit']} | {_fmt(lo)}-{_fmt(hi)} | {r['clips']} | "
                     + " | ".join(cells) + " |")
    lines.append("")
    counts = ", ".join(f"{m}: {sum(1 for r in v['rows'] if r['inside'])} of {len(v['rows'])}"
                       for m, v in versions.items())
    lines.append(f"Inside the real (or literature) range: {counts}.")
    lines += absent_note(real, unmeasured or {})
    if "v2" in versions:
        out = [r for r in versions["v2"]["rows"] if r["inside"] is False]
        if out:
            lines.append("")
            lines.append("Where v2 stays outside, and why:")
            lines.append("")
            for r in out:
                why = NOT_HELD.get(r["key"], "not explained yet (a regression of v2?).")
                lines.append(f"- **{r['label']}**: {why}")
    lines.append("")
    if "skipped" in fd:
        lines.append(f"Fréchet distance in the VAE's latent space: skipped, {fd['skipped']}.")
    else:
        lines.append(
            f"Fréchet distance of {names[0]} (VAE `{fd['vae']}`, latent {fd['latent_dim']}, "
            f"{fd['synthetic_windows']} synthetic and {fd['real_windows']} real walking "
            "windows): the real range is each "
            "real clip's distance to the other real clips' windows; the synthetic value, per real "
            "clip, the median over the eight partners of as many of one partner's windows' "
            "distance to the same clips (mean of 5 draws); the table gives its median and its "
            "range over the clips. "
            f"All synthetic against all real: {fd['all_synthetic_vs_all_real']:.1f}; train "
            f"against test partners (synthetic only): {fd['train_vs_test_partners']:.1f}. Real "
            "windows are placed where synthetic walks are (pelvis and heading of a drawn "
            "synthetic window) and their floor moved to the synthetic floor; differences of "
            "rig (where a rig puts its spine and clavicle joints) count into the real range.")
    for m in names[1:]:
        fdm = versions[m]["fd"]
        if "skipped" not in fdm:
            lines.append("")
            lines.append(
                f"Fréchet distance of {m}: per real clip {fdm['synthetic_median']:.1f} "
                f"({fdm['synthetic_range'][0]:.1f}-{fdm['synthetic_range'][1]:.1f}); all "
                f"synthetic against all real: {fdm['all_synthetic_vs_all_real']:.1f}; train "
                f"against test partners: {fdm['train_vs_test_partners']:.1f} (the VAE was "
                f"trained on {vae_motion(args.run)} windows).")
    lines += [
        "",
        "Reading the ranges: each real clip gives 3-7 steps and 3-4 s of walking, five clips "
        "of four people on three rigs, so a range is narrow where people are few. Where a rig "
        "puts its shoulder and hip joints moves the trunk pitch median by degrees (its swing "
        "does not); the contact share depends on how level a clip's floor is (hence the 2 s "
        "floor). The VAE was trained on synthetic windows only, and the real-to-real Fréchet "
        "distances include the differences between rigs.",
        "", f"![realism]({figure})"]
    return "\n".join(wrap_paragraphs(lines))


def wrap_paragraphs(lines: list[str], width: int = 100) -> list[str]:
    """Lines of prose wrapped at ``width`` (list items indented); tables and headings kept."""
    import textwrap

    out = []
    for line in lines:
        if not line or line.startswith(("|", "#", "!")):
            out.append(line)
        elif line.startswith("- "):
            out += textwrap.wrap(line, width, subsequent_indent="  ", break_on_hyphens=False)
        else:
            out += textwrap.wrap(line, width, break_on_hyphens=False)
    return out


COLORS = {"v1": "tab:orange", "v2": "tab:green"}


def plot(real: list[dict], versions: dict[str, dict], dest: O.Outputs) -> Path:
    """The figure (``realism.png`` in ``dest``): gait against speed, speed and sliding
    histograms, a contact trace, reach profiles and every measure within its real range, one
    colour per motion style."""
    plt = pyplot()
    fig = plt.figure(figsize=(18, 8.5), layout="constrained")
    grid = fig.add_gridspec(2, 4, width_ratios=[1, 1, 1, 1.1])
    ax = np.array([[fig.add_subplot(grid[r, c]) for c in range(3)] for r in range(2)])
    rs = [s for c in real for s in c["measures"]["steps"]]
    groups = [(real, "tab:blue", "real")] + [(v["syn"], COLORS.get(m, "tab:gray"), m)
                                             for m, v in versions.items()]
    for a, key, ylabel in ((ax[0, 0], "cadence", "cadence [steps/min]"),
                           (ax[0, 1], "step_length", "step length [m]")):
        for m, v in versions.items():
            ss = [s for c in v["syn"] for s in c["measures"]["steps"]]
            a.scatter([s["speed"] for s in ss], [s[key] for s in ss], s=4, alpha=0.25,
                      color=COLORS.get(m, "tab:gray"), label=f"{m} ({len(ss)} steps)")
        a.scatter([s["speed"] for s in rs], [s[key] for s in rs], s=18, color="tab:blue",
                  label=f"real CMU walks ({len(rs)} steps)")
        vv = np.linspace(0.5, 2.0, 50)
        wr = float(np.median([r["walk_ratio"] for r in rs])) if rs else 0.0065
        curve = np.sqrt(60 * vv / wr) if key == "cadence" else np.sqrt(60 * vv * wr)
        a.plot(vv, curve, "k--", lw=0.8, label=f"real median walk ratio {wr * 1e3:.1f} mm")
        a.set_xlabel("walking speed over the step [m/s]")
        a.set_ylabel(ylabel)
        if key == "cadence":
            a.set_ylim(60, 210)
        a.legend(fontsize=7, loc="upper right" if key == "cadence" else "upper left")
    a = ax[0, 2]
    for group, color, label in groups:
        v = np.concatenate([R.pelvis_speed(c["motion"]) for c in group])
        if (v > R.MOVING_V).any():
            a.hist(v[v > R.MOVING_V], bins=np.linspace(0.2, 2.2, 41), density=True, alpha=0.4,
                   color=color, label=label)
    a.set_xlabel("pelvis speed on 0.1 s steps, above 0.2 m/s [m/s]")
    a.set_ylabel("density")
    a.legend(fontsize=7)
    a = ax[1, 0]
    bins = np.linspace(0, 40, 41)
    for group, color, label in groups:
        v = np.concatenate([contact_speeds(c["motion"]) for c in group]) * 100
        if v.size:
            a.hist(np.clip(v, 0, 40), bins=bins, density=True, alpha=0.4, color=color,
                   label=f"{label} (median {np.median(v):.1f} cm/s)")
    a.set_xlabel("lowest foot point in contact: speed [cm/s], clipped at 40")
    a.set_ylabel("density")
    a.legend(fontsize=7)
    a = ax[1, 1]
    for group, color, label in groups:
        bout = longest_bout(group)
        if bout is None:
            continue
        c, (f0, f1) = bout
        h, _ = R.lowest_foot_point(c["motion"], "l")
        t = np.arange(f1 - f0) / c["motion"].fps
        a.plot(t, 100 * h[f0:f1], color=color, label=f"{label} {c['name']}")
    a.axhline(100 * R.CONTACT_M, color="k", ls="--", lw=0.8, label="contact threshold 2 cm")
    a.set_xlim(0, 3)
    a.set_ylim(-1, 15)
    a.set_xlabel("time in the longest walk [s]")
    a.set_ylabel("left foot lowest point above its floor [cm]")
    a.legend(fontsize=7)
    a = ax[1, 2]
    tau = np.linspace(0, 1, 101)
    for m, v in versions.items():
        profiles = [r["profile"] for c in v["syn"] for r in c["measures"]["reaches"]]
        if profiles:
            p = np.array(profiles)
            color = COLORS.get(m, "tab:gray")
            a.fill_between(tau, *np.percentile(p, [10, 90], axis=0), color=color, alpha=0.2,
                           label=f"{m} reaches p10-p90 ({len(p)})")
            a.plot(tau, np.median(p, axis=0), color=color, label=f"{m} median")
    a.plot(tau, R.min_jerk_speed(tau) / R.MIN_JERK_PEAK_OVER_MEAN, "k--",
           label="minimum jerk (peak/mean 1.875)")
    a.set_xlabel("time / reach duration")
    a.set_ylabel("hand speed / peak")
    a.legend(fontsize=7)
    a = fig.add_subplot(grid[:, 3])
    rows0 = next(iter(versions.values()))["rows"]
    for i in range(len(rows0)):
        a.plot([0, 1], [i, i], color="tab:blue", lw=4, alpha=0.5)
    for k, (m, v) in enumerate(versions.items()):
        for i, r in enumerate(v["rows"]):
            lo, hi = r["real"]
            span = hi - lo if np.isfinite(hi - lo) and hi > lo else 1.0
            x = (r["synthetic"] - lo) / span
            a.plot([np.clip(x, -2, 3)], [i + 0.18 * k], "o" if k == 0 else "D",
                   color=COLORS.get(m, "tab:gray"), mec="k" if r["inside"] else "r", ms=5,
                   label=m if i == 0 else None)
    a.set_yticks(range(len(rows0)))
    a.set_yticklabels([r["label"] for r in rows0], fontsize=7)
    a.invert_yaxis()
    a.set_xlim(-2.1, 3.1)
    a.axvline(0, color="k", lw=0.5)
    a.axvline(1, color="k", lw=0.5)
    a.legend(fontsize=7, loc="lower right")
    a.set_xlabel("synthetic, in real ranges (0 = real min, 1 = max; red edge = outside)")
    fig.suptitle("Motion realism: synthetic sessions (" + ", ".join(
        f"{m} {COLORS.get(m, 'tab:gray')[4:]}" for m in versions)
        + ") against real CMU walks (blue)", fontsize=10)
    path = dest.save_fig(fig, "realism.png")
    plt.close(fig)
    return path


def longest_bout(group: list[dict]) -> tuple[dict, tuple[int, int]] | None:
    """The clip of ``group`` with the longest walking bout, and that bout's frames (None: no
    clip of the group walks)."""
    return max(((c, b) for c in group for b in R.walking_bouts(c["motion"])),
               key=lambda cb: cb[1][1] - cb[1][0], default=None)


def contact_speeds(m: R.Motion) -> np.ndarray:
    """Horizontal speeds of the lowest foot point over contact frames while walking (plot)."""
    walk = R.walking_mask(m)
    out = []
    for side in R.FEET:
        height, speed = R.lowest_foot_point(m, side)
        out.append(speed[(height < R.CONTACT_M) & walk])
    return np.concatenate(out)


def main() -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/studies/realism.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sessions", type=int, default=40,
                    help="synthetic sessions from the default data set (default 40)")
    ap.add_argument("--motion", nargs="+", choices=tuple(MOTION_STYLES), default=["v1", "v2"],
                    help="motion styles of the synthetic sessions (default: v1 v2)")
    ap.add_argument("--real", type=Path, action="append", default=[],
                    help="another folder of real BVH clips (repeatable)")
    ap.add_argument("--run", type=Path, default=None,
                    help="training run folder whose vae.pt gives the latent space")
    ap.add_argument("--no-cmu", action="store_true", help="leave ../shared/mocap/cmu out")
    O.add_arguments(ap, "realism", what="realism.json, realism.png and the page's block")
    args = ap.parse_args()
    dest = O.outputs(args)
    if args.sessions < 1:
        ap.error("--sessions must be at least 1")
    t0 = time.perf_counter()
    folders = ([CMU] if CMU.is_dir() and not args.no_cmu else []) + list(args.real)
    if not folders:
        raise ValueError(f"no real clips: {CMU} is absent and no --real DIR was given")
    real, unmeasured = measurable(load_real(folders))
    versions: dict[str, dict] = {}
    for m in dict.fromkeys(args.motion):
        data, syn = load_synthetic(args.sessions, m)
        measure_all(syn)
        fd = frechet_rows(args.run, real, syn)
        versions[m] = {"data": data, "syn": syn, "fd": fd, "rows": table(real, syn, fd)}
    seconds = time.perf_counter() - t0
    plot(real, versions, dest)
    for c in real + [s for v in versions.values() for s in v["syn"]]:
        for r in c["measures"]["reaches"]:
            r.pop("profile", None)
    doc = {"command": " ".join(sys.argv), "seconds": seconds,
           "versions": {m: {
               "synthetic_data": str(v["data"]),
               "synthetic_sessions": [s["name"] for s in v["syn"]],
               "rows": v["rows"], "frechet": v["fd"],
               "per_session": {s["name"]: per_clip_values(s["measures"]) for s in v["syn"]},
               "synthetic_counts": {s["name"]: {"steps": len(s["measures"]["steps"]),
                                                "reaches": len(s["measures"]["reaches"]),
                                                "walking_s": s["measures"]["walking_s"]}
                                    for s in v["syn"]}} for m, v in versions.items()},
           "real_clips": {c["name"]: {"path": c["path"], "fps": c["fps"],
                                      "tpose_frames_dropped": c["tpose"]} for c in real},
           "thresholds": {k: getattr(R, k) for k in (
               "RATE", "SMOOTH_S", "SPEED_STEP_S", "MOVING_V", "WALK_V", "BOUT_MIN_S",
               "SWING_V", "SWING_MIN_S", "STEP_S", "CONTACT_M", "FLOOR_PERCENTILE",
               "FLOOR_WINDOW_S", "REACH_START_V", "REACH_PEAK_V", "REACH_S", "REACH_PELVIS_V",
               "REACH_STRAIGHT")},
           "literature": LITERATURE,
           "per_clip": {c["name"]: per_clip_values(c["measures"]) for c in real},
           "absent": {c["name"]: absent(c["measures"]) for c in real},
           "unmeasured": unmeasured,
           "real_measures": {c["name"]: c["measures"] for c in real}}
    dest.write_json("realism.json", doc)
    md = markdown(versions, args, real, seconds, dest.link("realism.png"), unmeasured)
    print(md)
    dest.write_section("realism", md)
    print(f"\nrealism.json, realism.png and the realism section {dest.describe()}")
    return 0


def measurable(clips: list[dict]) -> tuple[list[dict], dict[str, str]]:
    """The clips that can be measured (each measured in place, :func:`measure_all`) and why
    each other one cannot (under 3 frames); an error when none can."""
    kept, left = [], {}
    for c in clips:
        try:
            measure_all([c])
        except ValueError as exc:
            left[c["name"]] = str(exc).removeprefix(f"{c['name']}: ")
        else:
            kept.append(c)
    if not kept:
        raise ValueError(f"no real clip can be measured: {left}")
    return kept, left


def measure_all(clips: list[dict]) -> None:
    """Prepare and measure every clip in place (with each reach's resampled profile)."""
    for c in clips:
        c["motion"] = R.prepare(c["kp"], c["fps"], c["name"])
        c["measures"] = R.measure(c["motion"])
        for r in c["measures"]["reaches"]:
            r["profile"] = resampled_profile(c["motion"], r)


def resampled_profile(m: R.Motion, r: dict, n: int = 101) -> np.ndarray:
    """A reach's hand speed over normalised time, divided by its peak (for the plot)."""
    s, e = r["frames"]
    kp = m.kp if m.raw is None else m.raw
    v = np.linalg.norm(R.derivative(kp[:, KEYPOINTS.index(f"{r['side']}_hand")], m.fps),
                       axis=1)[s + 1:e]
    return np.interp(np.linspace(0, 1, n), np.linspace(0, 1, len(v)), v) / v.max()


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (ValueError, OSError) as exc:  # MocapError is a ValueError: one line, the file named
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)

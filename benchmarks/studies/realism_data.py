"""Motion realism's clips and measures: the real and synthetic clips loaded onto the 17
keypoints, measured by :mod:`hrc_sim.human.mocap.realism`, and the table of synthetic values
against the real clips' ranges (``realism.py`` runs it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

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

HERE = Path(__file__).resolve().parent


CMU = HERE.parents[2] / "shared" / "mocap" / "cmu"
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

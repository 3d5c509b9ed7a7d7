"""Motion realism's Fréchet distance: walking windows of real and synthetic clips in the
latent space of a run's ST-GCN VAE (``realism.py`` runs it; the method is its docstring's)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hrc_sim.human.mocap import (
    ROKOKO21,
)
from hrc_sim.human.mocap import realism as R
from hrc_sim.human.mocap.partners import TEST_PARTNERS
from hrc_sim.human.mocap.styles import DEFAULT_MOTION

WINDOW, WINDOW_STRIDE, FD_DRAWS = 25, 5, 5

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
    train = np.isin(partner_of, [p for p in by_partner if p not in TEST_PARTNERS])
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

"""Is the box type as readable in one motion style as in another? A cheap check before a flip.

    python benchmarks/studies/style_probe.py --vae RUN/vae.pt [--sessions 100] [--motion v1 v2]

For each motion style (:mod:`hrc_sim.human.mocap.styles`), sessions 0..N-1 of seed 0 are generated
in
memory (the same plans and events in every style), cut into the env's box episodes, and at the
decision nearest ``t_b`` seconds before the box event two linear probes of the box type (1 or 2)
are fitted on the training partners and scored on the test partners (p6, p7):

- on the latent of a frozen ST-GCN VAE (``--vae``; trained on v1 windows, so v2 is read by a
  model that never saw it: a conservative check);
- on the raw 25-frame window of joint positions (no model at all: is the information in the
  motion).

A ridge fit (as ``phase_diagnosis.py``'s probe). Not a learning result: whether the
DRQN learns the box phase on a style needs training runs on it. Prints a table and writes
``style_probe.json`` into ``--out`` (``--publish``: ``benchmarks/results/``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.envs.episodes import DECISION_FRAMES, Session, build_episodes
from hrc_sim.human.mocap import GeneratorConfig, generate_session
from hrc_sim.human.mocap.partners import TEST_PARTNERS
from hrc_sim.human.mocap.styles import MOTION_STYLES
from hrc_sim.work.timing import make_reward_model

T_B = (6.0, 4.0, 3.0, 2.0, 1.0)


def sessions_of(n: int, motion: str) -> list[Session]:
    """Sessions 0..n-1 of seed 0 in style ``motion``, as the env holds them (suit frames)."""
    out = []
    for i in range(n):
        s = generate_session(i, 0, GeneratorConfig(motion=motion))
        out.append(Session(f"session_{i:04d}", s.annotation["partner"], s.clip.fps,
                           s.clip.positions().astype(np.float32), s.annotation["phases"]))
    return out


def ridge_accuracy(x: np.ndarray, y: np.ndarray, xt: np.ndarray, yt: np.ndarray,
                   lam: float) -> float:
    """Held-out accuracy of a standardised ridge regression of y in {0, 1}, threshold 0.5."""
    mu, sd = x.mean(0), x.std(0) + 1e-6
    a = np.c_[(x - mu) / sd, np.ones(len(x))]
    at = np.c_[(xt - mu) / sd, np.ones(len(xt))]
    w = np.linalg.solve(a.T @ a + lam * np.eye(a.shape[1]), a.T @ y)
    return float(np.mean((at @ w > 0.5) == (yt > 0.5)))


def probe(sessions: list[Session], vae, t_bs: tuple[float, ...]) -> dict:
    """Box-type probe accuracies on the test partners at each t_b (latent and raw window)."""
    from hrc_sim.agents import encode_windows

    nominal = make_reward_model("nominal-timing")
    eps = [e for e in build_episodes(sessions, nominal) if e.kind == "box"]
    test = np.array([sessions[e.session].partner in TEST_PARTNERS for e in eps])
    y = np.array([e.truth.box_type == 1 for e in eps], dtype=float)
    out = {"box_episodes_train": int((~test).sum()), "box_episodes_test": int(test.sum())}
    for t_b in t_bs:
        wins = []
        for e in eps:
            end = int(e.decision_frames[np.argmin(np.abs(e.t_b - t_b))])
            frames = sessions[e.session].frames
            idx = np.clip(np.arange(end - DECISION_FRAMES, end), 0, len(frames) - 1)
            wins.append(frames[idx])
        w = np.stack(wins)  # (E, N, J, 3)
        lat = encode_windows(vae, np.ascontiguousarray(w.transpose(0, 3, 1, 2)))
        raw = w.reshape(len(w), -1)
        out[f"{t_b:g}"] = {
            "latent": ridge_accuracy(lat[~test], y[~test], lat[test], y[test], 1e-2),
            "raw": ridge_accuracy(raw[~test], y[~test], raw[test], y[test], 1e2)}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/studies/style_probe.py",
                                 description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vae", type=Path, required=True, help="a run's vae.pt")
    ap.add_argument("--sessions", type=int, default=100)
    ap.add_argument("--motion", nargs="+", choices=tuple(MOTION_STYLES), default=["v1", "v2"])
    O.add_arguments(ap, "style_probe", what="style_probe.json")
    args = ap.parse_args()
    dest = O.outputs(args)
    if args.sessions < 8:
        ap.error("--sessions must be at least 8 (one per partner, test partners included)")
    if not args.vae.is_file():
        raise ValueError(f"{args.vae}: no such VAE file")
    import torch

    from hrc_sim.agents import load_vae

    torch.set_num_threads(1)
    vae = load_vae(str(args.vae))
    t0 = time.perf_counter()
    res = {m: probe(sessions_of(args.sessions, m), vae, T_B) for m in dict.fromkeys(args.motion)}
    print(f"box-type probe accuracy on the test partners ({args.sessions} sessions, "
          f"VAE {args.vae}); latent / raw window")
    print("t_b [s] | " + " | ".join(res))
    for t_b in T_B:
        k = f"{t_b:g}"
        print(f"{k:>7} | " + " | ".join(f"{r[k]['latent']:.0%} / {r[k]['raw']:.0%}"
                                        for r in res.values()))
    for m, r in res.items():
        print(f"{m}: {r['box_episodes_train']} training and {r['box_episodes_test']} test box "
              "episodes")
    dest.write_json("style_probe.json", {"command": " ".join(sys.argv), "vae": str(args.vae),
                                         "sessions": args.sessions,
                                         "seconds": time.perf_counter() - t0, "styles": res})
    print(dest.describe())
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)

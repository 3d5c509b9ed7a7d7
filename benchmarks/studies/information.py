"""Information curve: how well the motion tells the right action, against time before the event.

A simple classifier (a small MLP on the last window's joint positions and mean joint velocities,
the joint positions 1, 2 and 4 s earlier in the phase -- a crude memory -- and the tree's state)
is trained on the training partners' decisions and scored on the test partners' decisions,
binned by ``t_b`` (seconds before the event). Where accuracy is high the robot could act that
early without risk; the curve shows how early the motion tells the answer.

    python benchmarks/studies/information.py [--sessions 200] [--out DIR] [--publish]

Writes ``information.png`` and ``information.json`` (the curve) into ``--out``; ``--publish``
writes the published ones, ``benchmarks/results/information.{png,json}``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from hrc_sim.app import bench_outputs as O
from hrc_sim.envs.episodes import windows
from hrc_sim.envs.packaging import PackagingEnv
from hrc_sim.work.task import correct_action

BINS = np.arange(0.0, 8.01, 0.5)
HISTORY_S = (1.0, 2.0, 4.0)


def features(env: PackagingEnv) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(X, label, t_b, kind index) for every decision of every episode."""
    xs, ys, tbs, kinds = [], [], [], []
    for ep in env.episodes:
        w = windows(env.sessions[ep.session], ep)  # (D, N, J, 3)
        frames = env.sessions[ep.session].frames
        fps = env.sessions[ep.session].fps
        last = w[:, -1].reshape(len(w), -1)
        vel = (w[:, -1] - w[:, 0]).reshape(len(w), -1) * (fps / 24)
        start = int(round(ep.start_s * fps))
        past = [frames[np.maximum(ep.decision_frames - 1 - int(lag * fps), start)]
                .reshape(len(w), -1) for lag in HISTORY_S]
        xs.append(np.concatenate([last, vel, *past, ep.bt], axis=1))
        ys.append(np.full(len(w), correct_action(ep.kind, ep.truth)))
        tbs.append(ep.t_b)
        kinds.append(np.full(len(w), ("box", "bubble", "wrap").index(ep.kind)))
    return (np.concatenate(xs).astype(np.float32), np.concatenate(ys), np.concatenate(tbs),
            np.concatenate(kinds))


def fit(x: np.ndarray, y: np.ndarray, seed: int, epochs: int = 30) -> torch.nn.Module:
    """A 2-layer MLP classifier (Adam, cross-entropy), inputs standardised."""
    torch.manual_seed(seed)
    mean, std = x.mean(0), x.std(0) + 1e-6
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 128), torch.nn.ReLU(),
                              torch.nn.Linear(128, int(y.max()) + 1))
    xt = torch.from_numpy((x - mean) / std)
    yt = torch.from_numpy(y).long()
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    gen = torch.Generator().manual_seed(seed)
    for _ in range(epochs):
        for idx in torch.randperm(len(xt), generator=gen).split(256):
            loss = torch.nn.functional.cross_entropy(net(xt[idx]), yt[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    net.mean, net.std = mean, std  # type: ignore[attr-defined]
    return net


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sessions", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    O.add_arguments(parser, "information", what="information.png and information.json")
    args = parser.parse_args()
    dest = O.outputs(args)
    torch.set_num_threads(2)
    train_env = PackagingEnv(reward="fixed", split="train", sessions=args.sessions)
    test_env = PackagingEnv(reward="fixed", split="test", sessions=args.sessions)
    xtr, ytr, _, _ = features(train_env)
    xte, yte, tbte, kte = features(test_env)
    net = fit(xtr, ytr, args.seed)
    with torch.no_grad():
        pred = net(torch.from_numpy((xte - net.mean) / net.std)).argmax(1).numpy()
    correct = pred == yte
    centers = (BINS[:-1] + BINS[1:]) / 2
    curve: dict[str, list] = {"t_b_s": centers.tolist()}
    for k, kind in enumerate(("box", "bubble", "wrap")):
        acc = []
        for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
            m = (tbte >= lo) & (tbte < hi) & (kte == k)
            acc.append(float(correct[m].mean()) if m.sum() >= 5 else None)
        curve[kind] = acc
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    for kind in ("box", "bubble", "wrap"):
        pts = [(c, a) for c, a in zip(centers, curve[kind], strict=True) if a is not None]
        ax.plot(*zip(*pts, strict=True), marker="o", label=f"{kind} phase")
    ax.set_xlabel("time before the event, t_b [s]")
    ax.set_ylabel("held-out accuracy of the right action")
    ax.invert_xaxis()
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("How early the motion tells the answer (test partners)")
    fig.tight_layout()
    dest.save_fig(fig, "information.png")
    dest.write_json("information.json", curve)
    print(json.dumps(curve))
    print(dest.describe())


if __name__ == "__main__":
    main()

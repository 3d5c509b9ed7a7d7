"""Where does a trained learner lose time, and is it the information or the learning?

    python benchmarks/studies/phase_diagnosis.py runs/paper/seed-0 runs/paper/seed-1 ...
    python benchmarks/studies/phase_diagnosis.py runs/paper/seed-* --fit-updates 2500

For each run folder (a finished ``python -m hrc_sim.train``): the held-out time saved per phase
kind, and for the box phase (whose right action depends on the box type) two checks on the run's
own frozen VAE latents:

- a ridge-regularised linear probe of the box type from the latent of the decision nearest to
  ``t_b`` (fitted on the training partners, scored on the test partners): can the information
  be read off the latents at all, and how early;
- the run's own Q-network: the box type of the item its best proactive action fetches at the
  decision nearest ``t_b`` (training and test partners), against the probe's accuracy;
- a *full-information* fit: the run's recurrent Q-network architecture, freshly initialised,
  regressed on the complete reward table of every training box episode (every action at every
  decision), scored by the same box-type accuracy. Its greedy reward is reported too, but it
  is not a test of the learner: the table's ``wait`` column is 0 (the value of waiting for
  ever, not of waiting and acting later), and at a box phase's first decision item 2 earns
  +0.3 s on average, so a net that fits the table exactly acts there, at chance.

Writes ``phase_diagnosis.json`` and the ``phase_diagnosis`` block of its page into
``--out`` (``--publish``: the published ones).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P

NAME = "phase_diagnosis"
PROBE_T_B = (8.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0)


def probe_accuracy(lat_tr, eps_tr, lat_te, eps_te, t_b: float) -> float:
    """Held-out accuracy of a linear probe of box type 1 vs 2 at the decision nearest ``t_b``."""
    def pick(lat, eps):
        return np.stack([la[np.argmin(np.abs(e.t_b - t_b))] for la, e in zip(lat, eps,
                                                                             strict=True)])
    x, xt = pick(lat_tr, eps_tr), pick(lat_te, eps_te)
    y = np.array([e.truth.box_type == 1 for e in eps_tr], dtype=float)
    yt = np.array([e.truth.box_type == 1 for e in eps_te])
    mu, sd = x.mean(0), x.std(0) + 1e-6
    a = np.c_[(x - mu) / sd, np.ones(len(x))]
    at = np.c_[(xt - mu) / sd, np.ones(len(xt))]
    w = np.linalg.solve(a.T @ a + 1e-2 * np.eye(a.shape[1]), a.T @ y)
    return float(np.mean((at @ w > 0.5) == yt))


def qnet_type_accuracy(net, lat, eps, t_b: float) -> float:
    """How often the item of the net's best proactive item action at the decision nearest
    ``t_b`` is the episode's box type (actions 1-2 fetch item 1, 3-4 item 2)."""
    from hrc_sim.app.pipeline import episode_q_values

    qs = episode_q_values(net, lat, [e.bt for e in eps])
    return float(np.mean([(int(q[np.argmin(np.abs(e.t_b - t_b)), 1:5].argmax()) // 2 + 1)
                          == e.truth.box_type for e, q in zip(eps, qs, strict=True)]))


def full_information_fit(agent_cfg, lat_tr, eps_tr, lat_te, eps_te, updates: int,
                         seed: int = 0) -> dict[str, float]:
    """Regress a fresh recurrent Q-net on every action's reward at every decision; greedy
    held-out and training box-phase reward afterwards."""
    import torch

    from hrc_sim.agents.drqn import RecurrentQNet
    from hrc_sim.agents.sequences import pad_sequences
    from hrc_sim.app.pipeline import episode_q_values, greedy_choice

    torch.manual_seed(seed)
    net = RecurrentQNet(agent_cfg.latent_dim, agent_cfg.bt_dim, agent_cfg.n_actions,
                        agent_cfg.hidden, agent_cfg.dense)
    opt = torch.optim.Adam(net.parameters(), lr=agent_cfg.lr)
    obs = [np.concatenate([la, e.bt], 1).astype(np.float32) for la, e in zip(lat_tr, eps_tr,
                                                                              strict=True)]
    rng = np.random.default_rng(seed)
    for _ in range(updates):
        idx = rng.choice(len(obs), size=min(8, len(obs)), replace=False)
        x, m = pad_sequences([obs[i] for i in idx])
        y, _ = pad_sequences([eps_tr[i].rewards for i in idx])
        q, _ = net(torch.from_numpy(x))
        err = (q - torch.from_numpy(y)).pow(2).mean(-1)
        loss = (err * torch.from_numpy(m)).sum() / torch.from_numpy(m).sum()
        opt.zero_grad()
        loss.backward()
        opt.step()

    def greedy(lat, eps) -> float:
        qs = episode_q_values(net, lat, [e.bt for e in eps])
        return float(np.mean([e.rewards[i, a] for e, q in zip(eps, qs, strict=True)
                              for i, a in [greedy_choice(q)]]))

    return {"train_box_reward_s": greedy(lat_tr, eps_tr),
            "heldout_box_reward_s": greedy(lat_te, eps_te), "updates": updates,
            "heldout_type_accuracy": {f"{t:g}": qnet_type_accuracy(net, lat_te, eps_te, t)
                                      for t in (6.0, 4.0)}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/studies/phase_diagnosis.py",
                                 description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path, nargs="+", help="finished training run folders")
    ap.add_argument("--fit-updates", type=int, default=2500,
                    help="Adam steps of the full-information fit (0 = skip it)")
    ap.add_argument("--label", default="the default configuration",
                    help="what the runs are, for the page's block")
    O.add_arguments(ap, NAME)
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    if args.fit_updates < 0:
        raise ValueError("--fit-updates must be >= 0")
    import torch

    from hrc_sim.agents import DRQNAgent
    from hrc_sim.app.pipeline import encode_episodes, episode_windows
    from hrc_sim.app.run import (
        CHECKPOINT,
        METRICS,
        load_run_checkpoint,
        load_run_config,
        load_run_vae,
        run_envs,
    )

    torch.set_num_threads(1)
    rows, envs = [], {}
    for run in args.runs:
        metrics_path = run / METRICS
        if not metrics_path.is_file():
            raise ValueError(f"{metrics_path}: missing (not a finished training run)")
        metrics = json.loads(metrics_path.read_text())
        rc = load_run_config(run)
        key = (rc["reward"], rc.get("data"), rc["sessions"], rc["data_seed"], rc.get("durations"))
        if key not in envs:
            envs[key] = run_envs(rc)
        train_env, test_env = envs[key]
        box_tr = [e for e in train_env.episodes if e.kind == "box"]
        box_te = [e for e in test_env.episodes if e.kind == "box"]
        vae = load_run_vae(run)
        lat_tr = encode_episodes(vae, episode_windows(train_env, box_tr))
        lat_te = encode_episodes(vae, episode_windows(test_env, box_te))
        row = {"run": str(run),
               "heldout_by_phase_s": {k: v["mean_reward_s"]
                                      for k, v in metrics["heldout_by_phase"].items()},
               "box_type_probe_accuracy": {f"{t:g}": probe_accuracy(lat_tr, box_tr, lat_te,
                                                                     box_te, t)
                                           for t in PROBE_T_B}}
        agent = DRQNAgent.from_state_dict(load_run_checkpoint(run / CHECKPOINT)["agent"])
        row["qnet_type_accuracy"] = {
            split: {f"{t:g}": qnet_type_accuracy(agent.online, la, ep, t) for t in (6.0, 4.0)}
            for split, la, ep in (("train", lat_tr, box_tr), ("test", lat_te, box_te))}
        if args.fit_updates:
            cfg = agent.cfg
            row["full_information_fit"] = full_information_fit(cfg, lat_tr, box_tr, lat_te,
                                                               box_te, args.fit_updates)
        rows.append(row)
        probe = " ".join(f"{t}:{a:.2f}" for t, a in row["box_type_probe_accuracy"].items())
        fit = row.get("full_information_fit", {})
        print(f"{run}: by phase {row['heldout_by_phase_s']}; probe by t_b {probe}; "
              f"Q-net type accuracy {row['qnet_type_accuracy']}; full-information box fit "
              f"{fit.get('heldout_box_reward_s', float('nan')):+.2f} s, type accuracy "
              f"{fit.get('heldout_type_accuracy')}")
    kinds = rows[0]["heldout_by_phase_s"]
    by_phase = {k: [r["heldout_by_phase_s"][k] for r in rows] for k in kinds}
    P.save_json(dest, NAME, {"runs": rows,
                             "heldout_by_phase_mean_s": {k: float(np.mean(v))
                                                         for k, v in by_phase.items()},
                             "heldout_by_phase_std_s": {k: float(np.std(v))
                                                        for k, v in by_phase.items()}})
    _section(dest, rows, args.label)
    print(f"{NAME}: {dest.describe()}")
    return 0


def _section(dest: O.Outputs, rows: list[dict], label: str) -> None:
    """The page's block: per run, time saved by phase and the box-type readings."""
    def acc(d: dict | None, key: str = "4") -> str:
        return "-" if not d else f"{100 * d[key]:.0f}%"

    lines = []
    for r in rows:
        ph, fit = r["heldout_by_phase_s"], r.get("full_information_fit")
        lines.append(f"| {Path(r['run']).name} | {ph.get('box', 0):+.2f} | "
                     f"{ph.get('bubble', 0):+.2f} | {ph.get('wrap', 0):+.2f} | "
                     f"{acc(r['box_type_probe_accuracy'])} | "
                     f"{acc(r['qnet_type_accuracy']['train'])} | "
                     f"{acc(r['qnet_type_accuracy']['test'])} | "
                     f"{acc(fit['heldout_type_accuracy'] if fit else None)} |")
    box = np.array([r["heldout_by_phase_s"].get("box", 0.0) for r in rows])
    table = "\n".join(lines)
    dest.write_section(NAME, f"""
## Where the learner loses time (`benchmarks/studies/phase_diagnosis.py`)

Runs: {label}. Held-out time saved per phase kind [s]; box-type accuracy at the decision
nearest t_b = 4 s: the linear probe of the frozen latent (test partners), the run's Q-network
(the item of its best proactive action; training and test partners) and a fresh recurrent
net of the same architecture regressed on the whole reward table of the training box
episodes (test partners).

| run | box | bubble | wrap | probe | Q-net (train) | Q-net (test) | full-information fit |
| --- | --- | --- | --- | --- | --- | --- | --- |
{table}

Box phase: {box.mean():+.2f} ± {box.std():.2f} s over {len(rows)} runs, min {box.min():+.2f}
(target: >= 2.4 in every seed).
""")


if __name__ == "__main__":
    P.exit_with(main)

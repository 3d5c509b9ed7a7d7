"""Fast mode vs the physics referee: |fast - physics| over random actions at random decisions.

    python benchmarks/studies/physics_vs_fast.py [--episodes 30] [--seed 0] [--sessions 200]
        [--reward timing|nominal-timing] [--safety pfl|off] [--out DIR] [--publish]
        [--timestep S] [--iterations N] [--solver newton|cg|pgs]
        [--executor process|ray] [--workers N] [--address HOST:PORT]

Each trial: a random test episode (distinct), a random decision in it and a random proactive
action (``wait`` is left out: it is 0 in both modes by construction). The fast reward is the
env's precomputed ``--reward`` (``SafeTimingReward``, the safety layer's holds predicted per
session, the one to compare with the referee's layer on; or ``TimingReward``, nobody near, the
one to compare with ``--safety off``); the physics reward is
:meth:`envs.physics.PhysicsReferee.play`'s ``saved_s``. Targets: mean |fast - physics| <= 0.3 s;
real-time factor (simulated / wall seconds, world builds and reactive runs included) >= 10.
On a shared machine the wall clock counts other people's work too: ``real_time_factor_cpu``
(simulated / this process's CPU seconds) is the figure an idle core would give, and
``real_time_factor_runs_only_cpu`` the referee's runs alone by CPU time (world builds and
retargeting left out: the warm referee; the target is >= 40). The first run
also retargets each session once (cached on disk); run twice to time the referee alone.
Writes ``physics_vs_fast.json`` (``physics_vs_fast_nominal-timing.json`` for that reward, with
``_seed{N}`` before ``.json`` for another ``--seed`` than 0: summary,
trials, failures) into ``--out`` (``--publish``:
``benchmarks/results/``).

``--timestep``, ``--iterations`` and ``--solver`` (see ``hrc_sim/app/physics_options.py``) run
the referee on a scene with other MuJoCo options, to ask what a cheaper physics step would
change; the defaults leave the shipped scene as it is. The summary's ``physics_options`` says
which were overridden.

``--workers N`` plays the trials on N local processes (``--executor process``) or Ray tasks
(``--executor ray``, ``--address`` a cluster's), a session's trials on one worker
(:mod:`hrc_sim.app.trial_pool`); the trials are the serial run's bit for bit, and the wall
clock then counts the workers' start and world builds. The summary says which ran them.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app.physics_options import add_arguments, apply
from hrc_sim.app.trial_pool import PhysicsTrials, play_physics
from hrc_sim.app.trial_pool import add_arguments as add_pool_arguments
from hrc_sim.app.trial_pool import check_arguments as check_pool_arguments
from hrc_sim.envs.packaging import REWARDS, PackagingEnv
from hrc_sim.envs.physics import PhysicsError
from hrc_sim.work.task import ACTION_NAMES, outcome

TARGET_MEAN_ERR_S = 0.3
TARGET_RTF = 10.0
TARGET_CONTACT_AGREEMENT = 0.95  # the same verdict (contact or none) as the referee
TARGET_WARM_RTF = 40.0  # the referee warm, on one core (CPU-time factor)


def pick_trials(env: PackagingEnv, seed: int) -> list[tuple[int, int, int]]:
    """Every test episode in a seeded order, each with its random decision and proactive action
    ``(episode, decision, action)``: the first ``--episodes`` played ones are the trials."""
    rng = np.random.default_rng(seed)
    out = []
    for idx in rng.permutation(len(env.episodes)):
        ep = env.episodes[int(idx)]
        i = int(rng.integers(ep.n_decisions))
        a = int(rng.integers(1, len(ACTION_NAMES)))
        out.append((int(idx), i, a))
    return out


def trial_row(env: PackagingEnv, idx: int, i: int, a: int, play: dict[str, Any],
              ) -> dict[str, Any]:
    """One trial's row from its physics play (:meth:`PhysicsReferee.play`'s dict) of action
    ``a`` at decision ``i``: the contact verdict (the played run has a contact, moving or with
    the person into a still robot) beside the fast model's (None where it predicts none)."""
    ep = env.episodes[idx]
    row = outcome(ep.kind, ep.truth, a)
    return {"episode": idx, "session": env.sessions[ep.session].name,
            "phase": ep.kind, "row": row.robot, "action": ACTION_NAMES[a],
            "t_b": play["t_b"], "fast_s": play["fast_s"], "physics_s": play["saved_s"],
            "abs_err_s": abs(play["fast_s"] - play["saved_s"]),
            "contacts": play["runs"][0].safety.contacts,
            "still_contacts": play["runs"][0].safety.still_contacts,
            "contact": play["runs"][0].safety.contacts > 0,
            "predicted_contact": None if ep.contacts is None else bool(ep.contacts[i, a]),
            "holds": play["holds"]}


def contact_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """How often the fast model's contact verdict is the referee's (where it gives one)."""
    known = [r for r in rows if r["predicted_contact"] is not None]
    if not known:
        return {}
    return {"contact_agreement": float(np.mean([r["predicted_contact"] == r["contact"]
                                                for r in known])),
            "episodes_with_predicted_contact": int(sum(r["predicted_contact"] for r in known)),
            "contact_missed": int(sum(r["contact"] and not r["predicted_contact"] for r in known)),
            "contact_false": int(sum(r["predicted_contact"] and not r["contact"] for r in known)),
            "target_contact_agreement": TARGET_CONTACT_AGREEMENT}


def _print_verdicts(summary: dict[str, Any]) -> None:
    """The summary and its verdicts against the targets, on stdout."""
    print(json.dumps(summary, indent=1))
    rtf = summary["real_time_factor"]
    ok = summary["abs_err_mean_s"] <= TARGET_MEAN_ERR_S and rtf >= TARGET_RTF
    print(f"referee warm (runs only, world builds left out): "
          f"{summary['real_time_factor_runs_only']:.1f}x real time by the wall clock, "
          f"{summary['real_time_factor_runs_only_cpu']:.1f}x by CPU time (target >= "
          f"{TARGET_WARM_RTF:.0f} on one core)")
    print(f"mean |fast - physics| {summary['abs_err_mean_s']:.3f} s (target <= "
          f"{TARGET_MEAN_ERR_S}); real-time factor {rtf:.1f}x (target >= {TARGET_RTF:.0f}): "
          f"{'PASS' if ok else 'FAIL'}")
    if "contact_agreement" in summary:
        print(f"contact verdict as the referee's in {summary['contact_agreement']:.1%} of the "
              f"trials (target >= {TARGET_CONTACT_AGREEMENT:.0%}): "
              f"{summary['contact_missed']} missed, {summary['contact_false']} false")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sessions", type=int, default=200,
                        help="sessions of the default synthetic data set (its test split is "
                             "played; default: the 200 every figure uses)")
    parser.add_argument("--reward", choices=REWARDS, default="timing",
                        help="the fast model compared: timing (the safety layer's holds "
                             "predicted per session, default; compare it with --safety pfl) or "
                             "nominal-timing (nobody near; compare it with --safety off)")
    O.add_arguments(parser, "physics_vs_fast", what="physics_vs_fast.json")
    add_arguments(parser)
    add_pool_arguments(parser)
    args = parser.parse_args()
    check_pool_arguments(parser, args)
    dest = O.outputs(args)
    options = apply(args)
    env_kwargs = {"sessions": args.sessions, "reward": args.reward}
    env = PackagingEnv(split="test", **env_kwargs)
    spec = PhysicsTrials(env_kwargs, options)
    picks = pick_trials(env, args.seed)
    rows, failures, report = [], [], {}
    t0 = time.perf_counter()
    start = 0
    while len(rows) < args.episodes and start < len(picks):  # a failed trial: play the next
        batch = picks[start:start + args.episodes - len(rows)]
        start += len(batch)

        def record(k: int, play: dict | PhysicsError, batch: list = batch) -> None:
            idx, i, a = batch[k]
            if isinstance(play, PhysicsError):
                failures.append({"episode": idx, "action": ACTION_NAMES[a], "error": str(play)})
                print(f"FAILED episode {idx}: {play}")
                return
            rows.append(trial_row(env, idx, i, a, play))
            r = rows[-1]
            print(f"{len(rows):3d} ep {idx:4d} {r['phase']:6s} {r['action']:8s} t_b "
                  f"{r['t_b']:5.2f}  fast {r['fast_s']:+6.2f}  physics {r['physics_s']:+6.2f}  "
                  f"|err| {r['abs_err_s']:.3f}  ({r['row']})", flush=True)

        run = play_physics(env, [(args.safety, *t) for t in batch], spec, args.workers,
                           args.executor, args.address, on_result=record)
        for k, v in run.report.items():
            report[k] = report.get(k, 0.0) + v
    wall, cpu = time.perf_counter() - t0, report["play_cpu_s"]
    sim_s = report["sim_s"]
    err = np.array([r["abs_err_s"] for r in rows])
    rtf = sim_s / wall
    summary = {"episodes": len(rows), "failures": len(failures),
               "abs_err_mean_s": float(err.mean()), "abs_err_median_s": float(np.median(err)),
               "abs_err_p90_s": float(np.percentile(err, 90)), "abs_err_max_s": float(err.max()),
               "signed_err_mean_s": float(np.mean([r["physics_s"] - r["fast_s"] for r in rows])),
               "sim_s": sim_s, "wall_s": wall, "real_time_factor": rtf,
               "real_time_factor_runs_only": sim_s / report["wall_s"],
               "real_time_factor_runs_only_cpu": sim_s / max(report["cpu_s"], 1e-9),
               "cpu_s": cpu, "real_time_factor_cpu": sim_s / cpu,
               "sessions": args.sessions, "safety": args.safety, "reward": args.reward,
               "seed": args.seed,
               "episodes_with_contact": int(sum(r["contacts"] > 0 for r in rows)),
               **contact_summary(rows),
               "target_mean_err_s": TARGET_MEAN_ERR_S,
               "target_rtf": TARGET_RTF,
               "physics_options": options,
               "executor": args.executor, "workers": args.workers}
    _print_verdicts(summary)
    name = "physics_vs_fast" + ("" if args.reward == "timing" else f"_{args.reward}") + (
        "" if args.seed == 0 else f"_seed{args.seed}")
    dest.write_json(f"{name}.json", {"summary": summary, "trials": rows, "failures": failures})
    print(dest.describe())


if __name__ == "__main__":
    main()

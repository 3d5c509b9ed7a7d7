"""Robot-person separation and contact in physics, per policy, with the safety layer on and off:
does acting early bring the robot closer to the person, and what does the layer change?

    python benchmarks/studies/safety.py [--episodes 20] [--seed 0] [--run runs/NAME]
        [--safety pfl,off] [--sessions 200] [--out DIR] [--publish] [--section-only]
        [--executor process|ray] [--workers N] [--address HOST:PORT]

Each ``--safety`` mode (default both: ``pfl``, the layer of :mod:`hrc_sim.robot.guard`,
and ``off``) plays every policy on the same episodes with its own referee. Per policy and mode:
the contacts while the robot moves and those of the person into a still robot, the contacts over
the force or speed limit of their region, the peak force over the region's limit, the layer's
holds (count, seconds), the time saved and Hoffman's H-IDLE (the person's idle share).

The same ``--episodes`` test episodes (a seeded sample) are judged in physics
(:func:`envs.evaluation.evaluate_physics`, one shared referee, so every reactive run is played
once) under the reactive, oracle and random policies and, with ``--run``, a trained learner. For
each policy the safety figures (:mod:`hrc_sim.robot.safety`) of its runs are summarized,
and paired with the reactive plan's runs of the same episodes: the mean change of the minimum
separation and of the time below 0.5 m, contacts, and moments below the ISO/TS 15066 protective
distance. The monitor's cost is measured too: the CPU seconds spent in
:meth:`SafetyMonitor.update` (and in the layer's :meth:`SafetyLayer.rate`) against the referee's
CPU seconds.

``--workers N`` (``--executor process|ray``, ``--address``: :mod:`hrc_sim.app.trial_pool`)
plays every distinct physics play of every mode and policy on N workers, a session's on one,
and scores them here: the same tables; the monitor's and the layer's costs are the workers'.

Writes ``safety.json`` and the ``safety`` block of its page into ``--out``
(``--publish``: ``benchmarks/results/safety.json`` and ``docs/results/safety.md``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app.trial_pool import PhysicsTrials, PlayedReferee, play_physics
from hrc_sim.app.trial_pool import add_arguments as add_pool_arguments
from hrc_sim.app.trial_pool import check_arguments as check_pool_arguments
from hrc_sim.envs.evaluation import evaluate_physics, pick_episodes
from hrc_sim.envs.packaging import PackagingEnv
from hrc_sim.envs.physics import PhysicsReferee
from hrc_sim.envs.policies import POLICIES, run_episode
from hrc_sim.robot import guard as G
from hrc_sim.robot import safety as S


class _Timed:
    """Wraps a method (:meth:`SafetyMonitor.update`, :meth:`SafetyLayer.rate`) to sum the CPU
    time spent in it."""

    def __init__(self, owner: type, name: str) -> None:
        self.cpu_s = 0.0
        self.calls = 0
        self._owner, self._name = owner, name

    def install(self) -> None:
        timed, inner = self, getattr(self._owner, self._name)

        def wrapped(*args: Any) -> Any:
            c = time.process_time()
            out = inner(*args)
            timed.cpu_s += time.process_time() - c
            timed.calls += 1
            return out

        setattr(self._owner, self._name, wrapped)


def paired(episodes: list[dict[str, Any]]) -> dict[str, float]:
    """Policy run minus reactive run of the same episodes (means, and counts)."""
    def diff(key: str) -> float:
        return float(np.mean([e["policy"][key] - e["reactive"][key] for e in episodes]))
    acted = [e for e in episodes if e["action"] != "wait"]
    return {"episodes_acted": len(acted),
            "min_separation_change_m": diff("min_separation_m"),
            "below_0_5_change_s": diff("below_0_5_s"),
            "below_0_2_change_s": diff("below_0_2_s"),
            "closer_than_reactive": int(sum(e["policy"]["min_separation_m"]
                                            < e["reactive"]["min_separation_m"] - 1e-3
                                            for e in episodes)),
            "contacts_policy": int(sum(e["policy"]["contacts"] for e in episodes)),
            "contacts_reactive": int(sum(e["reactive"]["contacts"] for e in episodes))}


HEADER = ("| policy | layer | reward [s] | min sep [m] | mean min sep [m] | < 0.5 m [s] | "
          "< 0.2 m [s] | eps below S_p | below S_p [s] | max TCP [m/s] |")
LAYER_HEADER = ("| policy | layer | time saved [s] | H-IDLE | contacts moving (eps) | person into "
                "still robot | over force limit | over speed limit | peak F / limit | "
                "still peak [N] | holds | hold [s] |")


def _rows(result: dict[str, Any]) -> tuple[list[str], list[str]]:
    """The two tables' rows: separation per policy and layer, and what the layer changes."""
    sep, layer = [], []
    for mode, doc in result["layers"].items():
        for name, r in doc["policies"].items():
            s, p = r["safety"], r["vs_reactive"]
            sep.append(f"| {name} | {mode} | {r['mean_reward_s']:+.2f} | "
                       f"{s['min_separation_m']:+.3f} | {s['mean_min_separation_m']:.3f} "
                       f"({p['min_separation_change_m']:+.3f}) | {s['mean_below_0_5_s']:.2f} "
                       f"({p['below_0_5_change_s']:+.2f}) | {s['mean_below_0_2_s']:.2f} "
                       f"({p['below_0_2_change_s']:+.2f}) | {s['episodes_below_protective']} | "
                       f"{s['mean_ssm_violation_s']:.2f} | {s['max_tcp_speed_m_s']:.2f} |")
            layer.append(f"| {name} | {mode} | {r['mean_reward_s']:+.2f} | {r['h_idle']:.3f} | "
                         f"{s['contacts']} ({r['episodes_moving_contact']}) | "
                         f"{s['person_into_still_robot']} | {s['contacts_over_force_limit']} | "
                         f"{s['contacts_over_speed_limit']} | {s['peak_force_ratio']:.2f} | "
                         f"{s['still_peak_force_n']:.0f} | {s['holds']} | {s['hold_s']:.1f} |")
    return sep, layer


def section(result: dict[str, Any], command: str) -> str:
    """The page's block of a run (its JSON)."""
    sep, layer = _rows(result)
    o = result["overhead"]
    n = len(result["episodes"])
    return f"""## Robot-person contact, the safety layer on and off (`benchmarks/studies/safety.py`)

`{command}`: the same {n} test episodes judged in physics under each policy, with the safety
layer (`pfl`: `hrc_sim.robot.guard`, ISO/TS 15066 power and force limiting and yielding,
docs/facts.md section 13) and without (`off`). Contacts while the robot moves and those of the
person walking into a still robot (the robot geom under 0.02 m/s as they touch) are counted
apart; a contact is over the force limit when its Annex A transient force passes its region's
Table A.2 transient limit, over the speed limit when the robot geom is faster than the region's
permissible speed; "peak F / limit" is the largest ratio of a moving contact. Holds: the layer
holding the robot for the person while it moves (waiting for the event is not one). H-IDLE:
Hoffman's person-idle share of the task time, mean over the sessions played.

{LAYER_HEADER}
| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(layer)}

Separation (in brackets: the change against the reactive plan's runs of the same episodes), the
episodes below the ISO/TS 15066 protective distance S_p (v_h 1.6 m/s, T_r 0.1 s, braking at
11 m/s^2, C 0, Z_d 0.06 m, Z_r 0.003 m), the mean time below S_p and the fastest TCP speed near
the person. A policy run starts at its decision, the reactive run 0.3 s before the event; both
end when the robot's program ends.

{HEADER}
| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(sep)}

Cost: the monitor {o['us_per_step']:.1f} us of CPU per physics step, {100 * o['share']:.0f}% of
the referee's CPU time; the layer {o['layer_us_per_step']:.1f} us per step it governs,
{100 * o['layer_share']:.0f}% ({o['monitor_cpu_s']:.1f} and {o['layer_cpu_s']:.1f} of
{o['referee_cpu_s']:.1f} s, world builds included), on the shared 2-core machine.
"""


def _data_of(args: argparse.Namespace) -> dict[str, Any]:
    """The env's data: ``--sessions`` of the synthetic set, or ``--run``'s own data and reward
    (a finished run's, unless ``--allow-unfinished``)."""
    if args.run is None:
        return {"sessions": args.sessions}
    from hrc_sim.app.run import env_kwargs, load_run_config, require_finished

    try:
        return env_kwargs(load_run_config(require_finished(args.run, args.allow_unfinished)))
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None


def _play(env: PackagingEnv, policy: Any, indices: np.ndarray, seed: int) -> dict[str, Any]:
    """One policy on the episodes with the env's referee: its scores and safety figures."""
    out = evaluate_physics(env, policy, indices, seed=seed)
    sm = out["safety"]
    return {"mean_reward_s": out["mean_reward_s"], "ci95_s": out["ci95_s"],
            "h_idle": float(np.mean([f["policy"]["H-IDLE"] for f in out["fluency"].values()])),
            "episodes_moving_contact": int(sum(e["policy"]["contacts"]
                                               > e["policy"]["still_contacts"]
                                               for e in sm["episodes"])),
            "safety": sm["summary"]["policy"], "reactive_same_episodes": sm["summary"]["reactive"],
            "vs_reactive": paired(sm["episodes"]), "episodes": sm["episodes"]}


def _print(label: str, r: dict[str, Any]) -> None:
    s, p = r["safety"], r["vs_reactive"]
    print(f"{label:26s} reward {r['mean_reward_s']:+.2f} s | H-IDLE {r['h_idle']:.3f} | contacts "
          f"{s['contacts']} moving ({r['episodes_moving_contact']} eps), "
          f"{s['person_into_still_robot']} into a still robot | over F "
          f"{s['contacts_over_force_limit']}, over v {s['contacts_over_speed_limit']} | peak "
          f"F/limit {s['peak_force_ratio']:.2f} | holds {s['holds']} ({s['hold_s']:.1f} s) | "
          f"min sep {s['min_separation_m']:+.3f} m ({p['min_separation_change_m']:+.3f})",
          flush=True)


class _Timers:
    """The monitor's and the layer's CPU counters, installed where the trials are played."""

    def __init__(self) -> None:
        self.monitor = _Timed(S.SafetyMonitor, "update")
        self.layer = _Timed(G.SafetyLayer, "rate")

    def start(self) -> None:
        self.monitor.install()
        self.layer.install()

    def report(self) -> dict[str, float]:
        return {"monitor_cpu_s": self.monitor.cpu_s, "updates": self.monitor.calls,
                "layer_cpu_s": self.layer.cpu_s, "layer_calls": self.layer.calls}


def _overhead(counts: dict[str, float], cpu: float, sim: float) -> dict[str, float]:
    """The monitor's and the layer's share of the referee's CPU seconds ``cpu``."""
    return {"monitor_cpu_s": counts["monitor_cpu_s"], "layer_cpu_s": counts["layer_cpu_s"],
            "referee_cpu_s": cpu, "updates": int(counts["updates"]),
            "layer_calls": int(counts["layer_calls"]),
            "share": counts["monitor_cpu_s"] / cpu, "layer_share": counts["layer_cpu_s"] / cpu,
            "us_per_step": 1e6 * counts["monitor_cpu_s"] / max(counts["updates"], 1),
            "layer_us_per_step": 1e6 * counts["layer_cpu_s"] / max(counts["layer_calls"], 1),
            "sim_s": sim}


def _serial(args: argparse.Namespace, env: PackagingEnv, env_kwargs: dict[str, Any],
            policies: dict[str, Any], indices: np.ndarray) -> tuple[dict, dict]:
    """Every mode and policy played in this process, one referee per mode."""
    timers = _Timers()
    timers.start()
    layers: dict[str, Any] = {}
    c0, sim = time.process_time(), 0.0
    for mode in args.safety.split(","):
        env.referee = PhysicsReferee(safety=mode)
        results: dict[str, Any] = {}
        for name, policy in policies.items():
            results[name] = _play(env, policy, indices, args.seed)
            _print(f"{name} [{mode}]", results[name])
        env.referee.close()
        sim += env.referee.sim_s
        layers[mode] = {"policies": results}
    return layers, _overhead(timers.report(), time.process_time() - c0, sim)


def _pooled(args: argparse.Namespace, env: PackagingEnv, env_kwargs: dict[str, Any],
            policies: dict[str, Any], indices: np.ndarray) -> tuple[dict, dict]:
    """The plays of every mode and policy made by ``--workers`` (hrc_sim.app.trial_pool), then
    scored here as :func:`_serial` scores them (each policy's choices are those of its seeded
    generator, whatever the physics gives)."""
    modes = args.safety.split(",")
    trials: list[tuple[str, int, int, int]] = []
    for policy in policies.values():
        rng = np.random.default_rng(args.seed)  # as evaluate_physics draws them
        for idx in indices:
            _, i, a = run_episode(env.episodes[int(idx)], policy, rng)
            trials += [(m, int(idx), int(i), int(a)) for m in modes]
    trials = list(dict.fromkeys(trials))
    print(f"{len(trials)} physics plays on {args.workers} {args.executor} workers", flush=True)
    run = play_physics(env, trials, PhysicsTrials(env_kwargs, hooks=_Timers()), args.workers,
                       args.executor, args.address)
    layers: dict[str, Any] = {}
    for mode in modes:
        env.referee = PlayedReferee(env, mode, trials, run.results, run.report[f"sim_s:{mode}"])
        results: dict[str, Any] = {}
        for name, policy in policies.items():
            results[name] = _play(env, policy, indices, args.seed)
            _print(f"{name} [{mode}]", results[name])
        layers[mode] = {"policies": results}
    return layers, _overhead(run.report, run.report["play_cpu_s"], run.report["sim_s"])


def play_policies(args: argparse.Namespace, env: PackagingEnv, env_kwargs: dict[str, Any],
                  policies: dict[str, Any], indices: np.ndarray) -> tuple[dict, dict]:
    """Every ``args.safety`` mode and policy played on the episodes ``indices``: per mode, each
    policy's :func:`_play`; and the monitor's and the layer's cost. In this process
    (``--workers 1``) or on the trial pool."""
    play = _serial if args.workers == 1 and args.executor == "process" else _pooled
    return play(args, env, env_kwargs, policies, indices)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--safety", default="pfl,off",
                        help="the safety layer's modes to play side by side (comma-separated: "
                        "pfl, off; default both)")
    parser.add_argument("--run", type=Path, default=None, help="a trained run folder")
    parser.add_argument("--sessions", type=int, default=200,
                        help="sessions of the default synthetic data set (its test split is "
                             "played; default: the 200 every figure uses); with --run, the "
                             "run's own data are played")
    parser.add_argument("--allow-unfinished", action="store_true",
                        help="accept a --run whose training did not finish (no metrics.json)")
    parser.add_argument("--section-only", action="store_true",
                        help="only rewrite the page's block from the safety.json there")
    O.add_arguments(parser, "safety", what="safety.json and the page's block")
    add_pool_arguments(parser)
    args = parser.parse_args()
    check_pool_arguments(parser, args)
    dest = O.outputs(args)
    command = (f"python benchmarks/studies/safety.py --episodes {args.episodes} --seed {args.seed}"
               + (f" --sessions {args.sessions}" if args.sessions != 200 else "")
               + (f" --run {args.run}" if args.run else "")
               + (f" --safety {args.safety}" if args.safety != "pfl,off" else ""))
    if not args.safety or any(m not in ("pfl", "off") for m in args.safety.split(",")):
        parser.error(f"--safety {args.safety!r}: expected pfl, off or pfl,off")
    if args.section_only:
        doc = json.loads((dest.folder / "safety.json").read_text())
        dest.write_section("safety", section(doc, command))
        return
    env_kwargs = _data_of(args)
    env = PackagingEnv(split="test", **env_kwargs)
    policies: dict[str, Any] = {name: POLICIES[name] for name in ("reactive", "oracle", "random")}
    if args.run is not None:
        from hrc_sim.app.pipeline import LearnerPolicy

        policies[f"learner:{args.run.name}"] = LearnerPolicy(args.run, env)
    indices = pick_episodes(len(env.episodes), args.episodes, args.seed)
    layers, overhead = play_policies(args, env, env_kwargs, policies, indices)
    print(f"monitor: {overhead['monitor_cpu_s']:.1f} s CPU of {overhead['referee_cpu_s']:.1f} s "
          f"({100 * overhead['share']:.0f}%), {overhead['us_per_step']:.1f} us per physics step; "
          f"layer {overhead['layer_cpu_s']:.1f} s ({100 * overhead['layer_share']:.0f}%)")
    result = {"episodes": [int(i) for i in indices], "layers": layers, "overhead": overhead,
              "executor": args.executor, "workers": args.workers,
              "constants": {"human_speed_m_s": S.HUMAN_SPEED,
                            "reaction_time_s": S.REACTION_TIME_S,
                            "stop_decel_m_s2": S.STOP_DECEL, "intrusion_c_m": S.INTRUSION_C,
                            "z_d_m": S.SENSOR_UNCERTAINTY, "z_r_m": S.ROBOT_UNCERTAINTY}}
    dest.write_json("safety.json", result)
    dest.write_section("safety", section(result, command))
    print(json.dumps(overhead))
    print(dest.describe())


if __name__ == "__main__":
    main()

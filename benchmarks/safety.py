"""Robot-person separation and contact in physics, per policy: does acting early bring the robot
closer to the person?

    python benchmarks/safety.py [--episodes 20] [--seed 0] [--run runs/NAME]
                                [--sessions 200] [--out DIR] [--publish] [--section-only]

The same ``--episodes`` test episodes (a seeded sample) are judged in physics
(:func:`envs.evaluation.evaluate_physics`, one shared referee, so every reactive run is played
once) under the reactive, oracle and random policies and, with ``--run``, a trained learner. For
each policy the safety figures (:mod:`hrc_sim.closed_loop.safety`) of its runs are summarized,
and paired with the reactive plan's runs of the same episodes: the mean change of the minimum
separation and of the time below 0.5 m, contacts, and moments below the ISO/TS 15066 protective
distance. The monitor's cost is measured too: the CPU seconds spent in
:meth:`SafetyMonitor.update` against the referee's CPU seconds.

Writes ``safety.json`` and the ``safety`` section of a RESULTS.md into ``--out``
(``--publish``: ``benchmarks/results/safety.json`` and benchmarks/RESULTS.md).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from envs.evaluation import evaluate_physics, pick_episodes
from envs.packaging import PackagingEnv
from envs.physics import PhysicsReferee
from envs.policies import POLICIES
from hrc_sim.closed_loop import safety as S

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _outputs as O  # noqa: E402


class _Timed:
    """Wraps :meth:`SafetyMonitor.update` to sum the CPU time spent in it."""

    def __init__(self) -> None:
        self.cpu_s = 0.0
        self.calls = 0
        self._update = S.SafetyMonitor.update

    def install(self) -> None:
        timed, inner = self, self._update

        def update(monitor: S.SafetyMonitor) -> None:
            c = time.process_time()
            inner(monitor)
            timed.cpu_s += time.process_time() - c
            timed.calls += 1

        S.SafetyMonitor.update = update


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


HEADER = ("| policy | reward [s] | min sep [m] | mean min sep [m] | < 0.5 m [s] | < 0.2 m [s] | "
          "contacts / eps | peak force [N] | eps below S_p | below S_p [s] | max TCP [m/s] |")


def section(result: dict[str, Any], command: str) -> str:
    """The RESULTS.md section of a run (its JSON)."""
    rows = []
    for name, r in result["policies"].items():
        s, p = r["safety"], r["vs_reactive"]
        rows.append(f"| {name} | {r['mean_reward_s']:+.2f} | {s['min_separation_m']:+.3f} | "
                    f"{s['mean_min_separation_m']:.3f} ({p['min_separation_change_m']:+.3f}) | "
                    f"{s['mean_below_0_5_s']:.2f} ({p['below_0_5_change_s']:+.2f}) | "
                    f"{s['mean_below_0_2_s']:.2f} ({p['below_0_2_change_s']:+.2f}) | "
                    f"{s['contacts']} / {s['episodes_with_contact']} | "
                    f"{s['peak_contact_force_n']:.0f} | {s['episodes_below_protective']} | "
                    f"{s['mean_ssm_violation_s']:.2f} | {s['max_tcp_speed_m_s']:.2f} |")
    o = result["overhead"]
    n = len(result["episodes"])
    return f"""## Robot-person separation and contact, per policy (`benchmarks/safety.py`)

`{command}`: the same {n} test episodes judged in physics under each policy
(`hrc_sim.closed_loop.safety`, checked every physics step). Per policy: the smallest separation
over all episodes, the mean per-episode minimum and the mean time below 0.5 m and 0.2 m (in
brackets: the change against the reactive plan's runs of the same episodes), contacts / episodes
with one, the peak ISO/TS 15066 Annex A transient force, the episodes whose separation fell below
the ISO/TS 15066 protective distance S_p (v_h 1.6 m/s, T_r 0.1 s, braking at 11 m/s^2, C 0,
Z_d 0.06 m, Z_r 0.003 m), the mean time below S_p, and the fastest TCP speed near the person.
A policy run starts at its decision, the reactive run 0.3 s before the event; both end when the
robot's program ends.

{HEADER}
| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

Monitor cost: {o['us_per_step']:.1f} us of CPU per physics step, {100 * o['share']:.0f}% of the
referee's CPU time ({o['monitor_cpu_s']:.1f} of {o['referee_cpu_s']:.1f} s, world builds
included), on the shared 2-core machine.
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--run", type=Path, default=None, help="a trained run folder")
    parser.add_argument("--sessions", type=int, default=200,
                        help="sessions of the default synthetic data set (its test split is "
                             "played; default: the 200 every figure uses); with --run, the "
                             "run's own data are played")
    parser.add_argument("--allow-unfinished", action="store_true",
                        help="accept a --run whose training did not finish (no metrics.json)")
    parser.add_argument("--section-only", action="store_true",
                        help="only rewrite the RESULTS.md section from the safety.json there")
    O.add_arguments(parser, "safety", what="safety.json and the RESULTS.md section")
    args = parser.parse_args()
    dest = O.outputs(args)
    command = (f"python benchmarks/safety.py --episodes {args.episodes} --seed {args.seed}"
               + (f" --sessions {args.sessions}" if args.sessions != 200 else "")
               + (f" --run {args.run}" if args.run else ""))
    if args.section_only:
        doc = json.loads((dest.folder / "safety.json").read_text())
        dest.write_section("safety", section(doc, command))
        return
    timer = _Timed()
    timer.install()
    env = PackagingEnv(split="test", **_data_of(args))
    env.referee = PhysicsReferee()
    policies: dict[str, Any] = {name: POLICIES[name] for name in ("reactive", "oracle", "random")}
    if args.run is not None:
        from hrc_sim.app.pipeline import LearnerPolicy

        policies[f"learner:{args.run.name}"] = LearnerPolicy(args.run, env)
    indices = pick_episodes(len(env.episodes), args.episodes, args.seed)
    results: dict[str, Any] = {}
    c0 = time.process_time()
    for name, policy in policies.items():
        out = evaluate_physics(env, policy, indices, seed=args.seed)
        sm = out["safety"]
        results[name] = {"mean_reward_s": out["mean_reward_s"], "ci95_s": out["ci95_s"],
                         "safety": sm["summary"]["policy"],
                         "reactive_same_episodes": sm["summary"]["reactive"],
                         "vs_reactive": paired(sm["episodes"]), "episodes": sm["episodes"]}
        s, p = sm["summary"]["policy"], results[name]["vs_reactive"]
        print(f"{name:22s} reward {out['mean_reward_s']:+.2f} s | min sep "
              f"{s['min_separation_m']:+.3f} m (mean {s['mean_min_separation_m']:.3f}, "
              f"{p['min_separation_change_m']:+.3f} vs reactive) | <0.5 m "
              f"{s['mean_below_0_5_s']:.2f} s ({p['below_0_5_change_s']:+.2f}) | contacts "
              f"{s['contacts']} in {s['episodes_with_contact']} eps, peak "
              f"{s['peak_contact_force_n']:.0f} N | below S_p in "
              f"{s['episodes_below_protective']} eps", flush=True)
    cpu = time.process_time() - c0
    env.referee.close()
    overhead = {"monitor_cpu_s": timer.cpu_s, "referee_cpu_s": cpu, "updates": timer.calls,
                "share": timer.cpu_s / cpu, "us_per_step": 1e6 * timer.cpu_s / max(timer.calls, 1),
                "sim_s": env.referee.sim_s}
    print(f"monitor: {timer.cpu_s:.1f} s CPU of {cpu:.1f} s ({100 * overhead['share']:.0f}%), "
          f"{overhead['us_per_step']:.1f} us per physics step")
    result = {"episodes": [int(i) for i in indices], "policies": results, "overhead": overhead,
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

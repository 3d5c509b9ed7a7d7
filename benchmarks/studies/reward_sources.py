"""Does the paper's fixed reward table mislead the learner? Train the default learner with it
and with the timing rewards (durations measured in physics less the safety layer's holds for
the recorded person), evaluate both policies under both.

    python benchmarks/studies/reward_sources.py                 # 5 seeds each, the default learner
    python benchmarks/studies/reward_sources.py --seeds 2 --iterations 5 --sessions 24 \\
        --set vae_windows=1000                            # a reduced check

Grid: ``benchmarks/sweeps/reward_sources.json`` (reward fixed | timing x seeds; the timing runs
are the default runs shared with ``learning.py`` and Figs. 5-6 in ``runs/paper``). Each trained
policy (greedy over its Q-values) is scored on the test partners' episodes under both reward
models: time saved per phase, action timing (mean ``t_b`` when acting), acting, wrong-action and
wrong-position rates; the physics referee (robot and humanoid in closed loop, the safety layer
on) plays the first :data:`PHYSICS_EPISODES` test episodes of each policy. Writes
``reward_sources.{png,json}`` and the ``reward_sources`` block of its page into ``--out``
(``--publish``: the published ones).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hrc_sim.app import bench_outputs as O
from hrc_sim.app import bench_sweep as P
from hrc_sim.app.run import CONFIG, env_kwargs, load_run_agent, load_run_vae
from hrc_sim.envs.evaluation import score_choices
from hrc_sim.work.task import PHASES

NAME = "reward_sources"
PHYSICS_EPISODES = 20
"""Test episodes per policy that the closed-loop physics referee plays."""


def _greedy_choices(run: Path, env) -> list[tuple[int, int]]:
    """The trained run's greedy (decision, action) on every episode of ``env``."""
    from hrc_sim.app.pipeline import (
        encode_episodes,
        episode_q_values,
        episode_windows,
        greedy_choice,
    )

    vae, agent = load_run_vae(run), load_run_agent(run)
    lat = encode_episodes(vae, episode_windows(env))
    return [greedy_choice(q) for q in
            episode_q_values(agent.online, lat, [e.bt for e in env.episodes])]


def _by_phase(episodes, choices: list[tuple[int, int]]) -> dict[str, dict[str, float]]:
    """Per phase: time saved and mean ``t_b`` when acting (how early the policy acts)."""
    from hrc_sim.work.task import WAIT

    out = {}
    for phase in PHASES:
        picked = [(e, i, a) for e, (i, a) in zip(episodes, choices, strict=True) if e.kind == phase]
        acted = [float(e.t_b[i]) for e, i, a in picked if a != WAIT]
        out[phase] = {"mean_reward_s": float(np.mean([e.rewards[i, a] for e, i, a in picked])),
                      "mean_t_b_when_acting_s": float(np.mean(acted)) if acted else 0.0}
    return out


def _strip(d: dict) -> dict:
    return {k: v for k, v in d.items() if k != "rewards"}


KEYS = ("mean_reward_s", "mean_t_b_when_acting_s", "acting_rate", "wrong_action_rate",
        "wrong_position_rate")


def main(argv: list[str] | None = None) -> int:
    ap = P.parser(NAME, __doc__)
    ap.add_argument("--durations", type=Path, default=None,
                    help="durations.json of the timing rewards (default: the shipped one)")
    args = ap.parse_args(argv)
    dest = O.outputs(args)
    if args.reward is not None:
        raise ValueError("--reward makes no sense here: this benchmark trains with both")
    if args.durations is not None:
        args.set.append(f"durations={json.dumps(str(args.durations))}")
    sweep = P.build_sweep(NAME, args)
    results = P.run(sweep, args)
    _, note = P.reduced_note(sweep)
    evals, n_phys, oracle = _evaluate(sweep, results)
    summary = _summary(evals)
    gap = summary["timing"]["under_timing.mean_reward_s"][0] - \
        summary["fixed"]["under_timing.mean_reward_s"][0]
    _plot(dest, summary, note)
    out = {"protocol": note, "timing_oracle_s": oracle, "runs": evals, "summary": summary,
           "timing_minus_fixed_s": gap, "physics_mode": "evaluated",
           "cost": P.cost_line([m for _, m in results])}
    P.save_json(dest, NAME, out)
    _section(dest, summary, note, oracle, gap, n_phys, out["cost"])
    print(f"{NAME}: timing - fixed = {gap:+.3f} s; {dest.describe()}")
    return 0


def _evaluate(sweep, results) -> tuple[dict[str, list[dict]], int, float]:
    """Every run's greedy choices scored under both reward models and in physics."""
    from hrc_sim.app.pipeline import LearnerPolicy
    from hrc_sim.envs.evaluation import evaluate_physics
    from hrc_sim.envs.packaging import PackagingEnv

    rc = json.loads((sweep.out / results[0][0].name / CONFIG).read_text())
    kw = {**env_kwargs(rc), "reward": "timing"}
    timing_env = PackagingEnv(split="test", **kw)
    fixed_env = PackagingEnv(reward="fixed", session_list=timing_env.sessions)
    penv = PackagingEnv(split="test", mode="physics", **kw)
    n_phys = min(PHYSICS_EPISODES, len(penv.episodes))
    evals: dict[str, list[dict]] = {"fixed": [], "timing": []}
    for job, _metrics in results:
        run = sweep.out / job.name
        choices = _greedy_choices(run, timing_env)
        row = {"job": job.name, "seed": job.overrides["seed"],
               "under_timing": _strip(score_choices(timing_env.episodes, choices)),
               "by_phase_under_timing": _by_phase(timing_env.episodes, choices),
               "under_fixed": _strip(score_choices(fixed_env.episodes, choices)),
               "physics": evaluate_physics(penv, LearnerPolicy(run, penv), np.arange(n_phys))}
        evals["fixed" if job.overrides["reward"] == "fixed" else "timing"].append(row)
    oracle = float(np.mean([e.rewards[0].max() for e in timing_env.episodes]))
    return evals, n_phys, oracle


def _summary(evals: dict[str, list[dict]]) -> dict[str, dict[str, tuple[float, float]]]:
    """(mean, std) over seeds of every score, per reward source."""

    def agg(rows: list[dict], where: str, key: str) -> tuple[float, float]:
        x = np.array([r[where][key] for r in rows], dtype=float)
        return float(x.mean()), float(x.std())

    summary = {src: {f"{where}.{k}": agg(rows, where, k) for where in ("under_timing",
                                                                        "under_fixed")
                     for k in KEYS} for src, rows in evals.items()}
    for src, rows in evals.items():
        for key in ("mean_reward_s", "fast_mean_reward_s"):
            x = np.array([r["physics"][key] for r in rows], dtype=float)
            summary[src][f"physics.{key}"] = (float(x.mean()), float(x.std()))
        for phase in rows[0]["by_phase_under_timing"]:
            for key in ("mean_reward_s", "mean_t_b_when_acting_s"):
                x = np.array([r["by_phase_under_timing"][phase][key] for r in rows])
                summary[src][f"{phase}.{key}"] = (float(x.mean()), float(x.std()))
        plays = [r["physics"]["safety"]["summary"]["policy"] for r in rows]
        summary[src]["physics.plays"] = int(sum(p["episodes"] for p in plays))
        for key in ("contacts", "contacts_over_force_limit"):  # summed over the seeds' plays
            summary[src][f"physics.{key}"] = int(sum(p[key] for p in plays))
    return summary


def _plot(dest: O.Outputs, summary: dict, note: str) -> None:
    plt = P.pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.4))
    labels = ["trained: fixed table", "trained: timing"]
    for ax, key, title in zip(axes, KEYS[:2] + KEYS[3:4], ("time saved under timing [s]",
                                                          "mean t_b when acting [s]",
                                                          "wrong-action rate"), strict=True):
        means = [summary[s][f"under_timing.{key}"][0] for s in ("fixed", "timing")]
        stds = [summary[s][f"under_timing.{key}"][1] for s in ("fixed", "timing")]
        ax.bar(labels, means, yerr=stds, color=["tab:orange", "tab:blue"], capsize=4)
        ax.set_title(title, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        ax.tick_params(axis="x", labelsize=8)
    fig.suptitle(P.wrap(f"Reward sources, evaluated under the timing rewards: {note}", 160),
                 fontsize=7)
    fig.tight_layout()
    P.save_fig(dest, fig, NAME)


def _section(dest: O.Outputs, summary: dict, note: str, oracle: float, gap: float,
             n_phys: int, cost: str) -> None:
    """The page's block."""

    def cell(src: str, where: str, k: str, fmt: str = "+.2f") -> str:
        m, s = summary[src][f"{where}.{k}"]
        return f"{m:{fmt}} ± {s:.2f}"

    table = "\n".join(
        f"| {src} | {cell(src, 'under_timing', 'mean_reward_s')} | "
        f"{cell(src, 'under_fixed', 'mean_reward_s')} | "
        f"{cell(src, 'under_timing', 'mean_t_b_when_acting_s', '.2f')} | "
        f"{cell(src, 'under_timing', 'acting_rate', '.2f')} | "
        f"{cell(src, 'under_timing', 'wrong_action_rate', '.2f')} | "
        f"{cell(src, 'under_timing', 'wrong_position_rate', '.2f')} |"
        for src in ("fixed", "timing"))
    phases = "\n".join(
        f"| {src} | " + " | ".join(cell(src, ph, "mean_reward_s") for ph in PHASES) + " | "
        + " | ".join(cell(src, ph, "mean_t_b_when_acting_s", ".2f") for ph in PHASES) + " |"
        for src in ("fixed", "timing"))
    phys = "\n".join([
        f"the closed-loop referee (YuMi and the humanoid in one MuJoCo scene, the safety layer "
        f"on) played the first "
        f"{n_phys} test episodes of each policy; time saved per phase, mean ± std over seeds:",
        "", "| trained with | measured in physics [s] | predicted by the timing model, same "
        "episodes [s] | contacts while moving (over the force limit) |",
        "| --- | --- | --- | --- |",
        *(f"| {src} | {cell(src, 'physics', 'mean_reward_s')} | "
          f"{cell(src, 'physics', 'fast_mean_reward_s')} | "
          f"{summary[src]['physics.contacts']} of {summary[src]['physics.plays']} plays "
          f"({summary[src]['physics.contacts_over_force_limit']}) |"
          for src in ("fixed", "timing")),
        ""])
    dest.write_section(NAME, f"""
## Reward sources: fixed table vs timing rewards (`benchmarks/studies/reward_sources.py`)

Run: {note}. Both policies are greedy over their Q-values and scored on the same test-partner
episodes; mean ± std over seeds. Oracle under the timing rewards: {oracle:.2f} s.

| trained with | saved under timing [s] | saved under fixed [s] | t_b when acting [s] | \
acting rate | wrong-action rate | right item, wrong position |
| --- | --- | --- | --- | --- | --- | --- |
{table}

Rates are per episode. A wrong action is one the robot must undo (the wrong item; a lift in the
bubble phase; an item in the wrap phase); the right item at the wrong position still saves
time, less the reroute, and is counted apart.

By phase, under the timing rewards: time saved, and how early the policy acts (mean t_b when
acting), mean ± std over seeds:

| trained with | box [s] | bubble [s] | wrap [s] | t_b box [s] | t_b bubble [s] | t_b wrap [s] |
| --- | --- | --- | --- | --- | --- | --- |
{phases}

Timing-trained minus fixed-trained, both under the timing rewards: {gap:+.2f} s per phase.
Physics mode: {phys}

{cost}. ![reward sources]({dest.link(NAME + '.png')})
""")


if __name__ == "__main__":
    P.exit_with(main)

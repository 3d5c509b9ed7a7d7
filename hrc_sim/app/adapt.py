"""Adapt a trained run to a new partner online, session by session, and measure how fast.

Writes DIR/adaptation.json and DIR/adaptation.png (atomically, once everything is measured):
the partner's score (mean time saved per phase on its held-out sessions, 95% interval) after
0, 1, 2, 4, 8 and 16 sessions, the training partners' score at the same points (forgetting),
the paired gain and drop, the settings and the wall time. --method supervised fine-tunes the
run's saved MC-dropout baseline (python -m hrc_sim.baselines RUN) the same way. The update
scheme: docs/design.md §14, "Adaptation".
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

from hrc_sim.app.adaptation import AdaptSettings
from hrc_sim.util.atomic import check_writable, save_figure_atomic, write_json_atomic
from hrc_sim.util.cli import HelpParser, field_help, run_cli

JSON_NAME = "adaptation.json"
PNG_NAME = "adaptation.png"
SUPERVISED_METHOD = "dropout"
"""The baseline that adapts: MC dropout, the best one in Fig. 6 (docs/results/paper_fig6.md)."""


def checked_run(path: Path, allow_unfinished: bool = False) -> Path:
    """The run folder of ``--checkpoint``: a folder with a trained run, or a file of kind
    ``TrainRun`` in one; a checkpoint of another kind, or a run whose training did not finish
    (unless ``allow_unfinished``), is refused in one line."""
    from hrc_sim.app.run import load_run_checkpoint, require_finished, run_folder

    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such run folder or checkpoint")
    if path.is_file():
        load_run_checkpoint(path)  # CheckpointError: "... is a 'X', expected 'TrainRun'"
    run = require_finished(run_folder(path), allow_unfinished)
    load_run_checkpoint(run / "checkpoint.pt")
    return run


def adapt(run: Path, partner: str, method: str, st: AdaptSettings,
          allow_unfinished: bool = False, out: Path | None = None) -> dict[str, Any]:
    """Adapt ``run`` to ``partner`` with ``method`` ("rl" or "supervised"); the JSON result.
    ``out``: the folder the result will be written to, checked before the work."""
    import torch

    from hrc_sim.app.adapt_data import prepare_partner
    from hrc_sim.app.adaptation import adapt_rl, adapt_supervised
    from hrc_sim.app.run import load_run_agent
    from hrc_sim.app.supervised_run import load_supervised
    from hrc_sim.human.mocap.partners import NOVEL_DESCRIPTIONS

    st.validate()
    if out is not None:
        check_writable(out, folder=True)
    t0, cpu0 = time.perf_counter(), time.process_time()
    run = checked_run(run, allow_unfinished)
    saved = load_supervised(run, SUPERVISED_METHOD) if method == "supervised" else None
    torch.set_num_threads(1)  # tiny batches: one thread is fastest (see hrc_sim.app.train)
    data = prepare_partner(run, partner, st)
    if saved is None:
        agent = load_run_agent(run)
        result = adapt_rl(agent, data, st)
        weights_moved = _moved(load_run_agent(run).online, agent.online)
    else:
        before = {k: v.clone() for k, v in saved.net.state_dict().items()}
        result = adapt_supervised(saved, data, st)
        weights_moved = _moved_state(before, saved.net.state_dict())
    return {
        "run": str(run), "partner": partner, "split": data.split,
        "description": NOVEL_DESCRIPTIONS.get(partner, "a test partner of the run's split"),
        "method": method if saved is None else f"supervised:{SUPERVISED_METHOD}",
        "threshold": None if saved is None else saved.threshold,
        "settings": asdict(st), "points": st.points(),
        "partner_sessions": data.n_sessions,
        "scored_on": {"partner_episodes": len(data.eval), "training_episodes": len(data.old_eval),
                      "replayed_training_episodes": len(data.old_replay)},
        **result, "weights_moved": weights_moved,
        "wall_s": {"total": time.perf_counter() - t0, "prepare": data.prepare_s,
                   "updates_and_scoring": result.pop("update_s"),
                   "cpu": time.process_time() - cpu0},
    }


def _moved(a: Any, b: Any) -> float:
    return _moved_state(a.state_dict(), b.state_dict())


def _moved_state(a: dict, b: dict) -> float:
    """Relative L2 change of the parameters, ||b - a|| / ||a||."""
    num = sum(float((b[k].float() - a[k].float()).pow(2).sum()) for k in a)
    den = sum(float(a[k].float().pow(2).sum()) for k in a)
    return (num / max(den, 1e-12)) ** 0.5


def plot_adaptation(res: dict[str, Any], path: Path) -> None:
    """The partner's and the training partners' score against sessions seen, with intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    x = [r["sessions"] for r in res["curve"]]
    for key, label in (("partner", f"partner {res['partner']} (held-out sessions)"),
                       ("training_partners", "training partners (forgetting)")):
        m = [r[key]["mean_reward_s"] for r in res["curve"]]
        c = [r[key]["ci95_s"] for r in res["curve"]]
        ax.errorbar(x, m, yerr=c, marker="o", capsize=3, label=label)
    ax.set_xscale("symlog", base=2, linthresh=1)
    ax.set_xticks(x, [str(v) for v in x])
    ax.axhline(0.0, ls=":", c="grey", lw=1, label="reactive")
    ax.set_xlabel("sessions of the partner seen")
    ax.set_ylabel("mean time saved per phase [s]")
    ax.set_title(f"{res['method']} adapting to {res['partner']}", fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure_atomic(fig, path)


def build_parser() -> argparse.ArgumentParser:
    """The command line: the required flags, then one flag per :class:`AdaptSettings` field."""
    p = HelpParser(prog="python -m hrc_sim.adapt", description=__doc__,
                   formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, required=True, help="a run folder runs/<name>")
    p.add_argument("--partner", required=True, help="p6, p7 (test) or p8..p11 (novel)")
    p.add_argument("--method", choices=("rl", "supervised"), default="rl",
                   help="rl: the run's DRQN learner; supervised: its saved MC-dropout baseline "
                   "(python -m hrc_sim.baselines RUN)")
    p.add_argument("--out", type=Path, required=True,
                   help="folder for adaptation.json/.png (checked before the work)")
    p.add_argument("--allow-unfinished", action="store_true",
                   help="accept a run whose training did not finish (no metrics.json)")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    defaults = AdaptSettings()
    docs = field_help(AdaptSettings)
    for f in fields(AdaptSettings):
        p.add_argument(f"--{f.name.replace('_', '-')}", type=type(getattr(defaults, f.name)),
                       default=getattr(defaults, f.name),
                       help=f"{docs[f.name]} (default: %(default)s)")
    return p


def main(argv: list[str] | None = None) -> int:
    """Adapt a run to a partner and write the curve."""
    args = build_parser().parse_args(argv)
    st = AdaptSettings(**{f.name: getattr(args, f.name) for f in fields(AdaptSettings)})
    return run_cli(lambda: _write(args, adapt(args.checkpoint, args.partner, args.method, st,
                                              args.allow_unfinished, args.out)),
                   progress=not args.no_progress)


def _write(args: argparse.Namespace, res: dict[str, Any]) -> int:
    args.out.mkdir(parents=True, exist_ok=True)
    plot_adaptation(res, args.out / PNG_NAME)
    write_json_atomic(args.out / JSON_NAME, res)
    c0, ck = res["curve"][0], res["curve"][-1]
    print(f"{res['method']} -> {res['partner']}: {c0['partner']['mean_reward_s']:+.2f} s after 0 "
          f"sessions, {ck['partner']['mean_reward_s']:+.2f} ± {ck['partner']['ci95_s']:.2f} s "
          f"after {ck['sessions']}; training partners "
          f"{res['forgetting_s']['mean_s']:+.2f} s lower; {res['wall_s']['total']:.0f} s "
          f"-> {args.out / JSON_NAME}")
    return 0

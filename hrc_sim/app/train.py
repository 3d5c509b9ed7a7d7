"""Train the paper's learner: ST-GCN beta-VAE, then recurrent Q-learning (DRQN) on its latents.

With no flags: the default synthetic data set, the physics-measured durations less the safety
layer's holds for the recorded person (--reward timing), 150 iterations of 50 minibatch updates
of 128 experiences (paper §4.2: 100 iterations), scored on the test partners against reactive,
random, oracle and best. The run folder --out (docs/design.md §14) gets
config.json, vae.pt, checkpoint.pt (every iteration; --resume --out RUN continues it, --iterations
raised to train longer), learning_curve.png, TensorBoard events and, last, metrics.json.
--end-to-end also fine-tunes the VAE's encoder by the Q-loss (the --encoder-* flags).
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hrc_sim.app.config import RESUME_IGNORED, TrainConfig, config_from_json, config_json
from hrc_sim.app.learner import Latents, Learner, new_learner
from hrc_sim.app.run import (
    CHECKPOINT,
    CONFIG,
    CURVE,
    METRICS,
    TENSORBOARD,
    VAE,
    config_envs,
    load_run_checkpoint,
    load_run_config,
    resume_state,
)
from hrc_sim.util.atomic import check_writable, save_figure_atomic, write_json_atomic
from hrc_sim.util.cli import parse_tyro, progress_bar, progress_shown, run_cli
from hrc_sim.work.task import DECISION_FRAMES

if TYPE_CHECKING:
    import torch

    from hrc_sim.agents import BetaVAE
    from hrc_sim.app.end_to_end import EndToEndTuner
    from hrc_sim.envs.episodes import Episode
    from hrc_sim.envs.packaging import PackagingEnv

ACTIVITIES = ("box1_L", "box1_R", "box2_L", "box2_R", "bubble", "wrap")
"""Activity classes of the auxiliary loss: the annotated phase, and in the box phase the box type
and where it goes (what the person is doing; the Q-learner itself never sees these labels)."""


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Run (or resume) training as configured; returns the metrics written to metrics.json."""
    with progress_shown(cfg.progress):
        return _train(cfg)


def _train(cfg: TrainConfig) -> dict[str, Any]:
    # Bad settings, a bad run folder, bad data or durations fail first, before torch is even
    # imported and before anything is written into the run folder.
    cfg.validate()
    check_writable(cfg.out, folder=True)
    t_start = time.perf_counter()
    from_checkpoint = resume_state(cfg)
    _announce_first_use(cfg)
    train_env, test_env = config_envs(cfg, test_forecast=False)  # beside the training

    import torch

    torch.set_num_threads(cfg.threads)
    cfg.out.mkdir(parents=True, exist_ok=True)
    (cfg.out / METRICS).unlink(missing_ok=True)  # unfinished until metrics.json is written again
    write_json_atomic(cfg.out / CONFIG, config_json(cfg))
    lat = encode_splits(cfg, train_env, test_env)
    # The Q-function's batches are tiny: one thread is fastest, and several threads on a busy
    # 2-core machine were measured 30x slower (thread oversubscription).
    torch.set_num_threads(1)
    ckpt_path = cfg.out / CHECKPOINT
    ckpt = load_run_checkpoint(ckpt_path) if from_checkpoint else None
    learner = new_learner(cfg, ckpt, str(ckpt_path))
    tuner = None
    if cfg.end_to_end:
        from hrc_sim.app.end_to_end import EndToEndTuner

        tuner = EndToEndTuner(cfg, learner, lat, ckpt, str(ckpt_path))
    state = learner.state
    wall_before = state.wall_s + (time.perf_counter() - t_start)
    from hrc_sim.app.heldout_forecast import HeldoutForecast

    with HeldoutForecast(test_env) as forecast:
        t_loop = q_learning(cfg, learner, lat, train_env.episodes, test_env.episodes,
                            wall_before, tuner)
        contacts = forecast.contacts()
    wall_total = (state.wall_s if state.iteration >= cfg.iterations else
                  wall_before + (time.perf_counter() - t_loop))
    metrics = heldout_metrics(cfg, learner, lat, train_env, test_env, wall_total, tuner,
                              contacts)
    write_json_atomic(cfg.out / METRICS, metrics)
    plot_learning_curve(state.curve, cfg.out / CURVE, metrics)
    return metrics


def encode_splits(cfg: TrainConfig, train_env: PackagingEnv, test_env: PackagingEnv) -> Latents:
    """The VAE of the run and both splits' latents (one pass per split)."""
    from hrc_sim.app.pipeline import encode_episodes, episode_windows

    train_win = episode_windows(train_env)
    test_win = episode_windows(test_env)
    t_vae = time.perf_counter()
    vae, vae_source = pretrained_vae(cfg, train_env.episodes, train_win)
    vae_s = time.perf_counter() - t_vae
    keep = cfg.end_to_end
    return Latents(encode_episodes(vae, train_win), encode_episodes(vae, test_win), vae_source,
                   vae_s, vae, train_win if keep else None, test_win if keep else None)


def pretrained_vae(cfg: TrainConfig, train_episodes: list[Episode],
                   train_win: list[np.ndarray]) -> tuple[BetaVAE, str]:
    """The run's VAE (resumed from its folder, from the cache, or pretrained) and its source;
    a new one is saved as ``vae.pt``."""
    from hrc_sim.agents import VAEConfig, VAETrainConfig, load_vae
    from hrc_sim.app.vae_cache import cached_or_pretrained_vae
    from hrc_sim.human.mocap import ROKOKO21

    vae_path = cfg.out / VAE
    if cfg.resume and vae_path.is_file():  # written atomically, after config.json: complete
        return load_vae(str(vae_path)), "resumed"
    vae_cfg = VAEConfig(parents=tuple(ROKOKO21.parents), center=0, window=DECISION_FRAMES,
                        latent_dim=cfg.latent_dim, beta=cfg.beta)
    vae_train = VAETrainConfig(epochs=cfg.vae_epochs, max_windows=cfg.vae_windows,
                               aux_weight=cfg.aux_weight)
    x_vae = np.concatenate(train_win)
    labels = None
    if cfg.aux_weight > 0:
        labels = np.concatenate([
            np.full(len(w), activity_label(e.kind, e.truth.box_type, e.truth.position))
            for e, w in zip(train_episodes, train_win, strict=True)])
    vae, vae_source = cached_or_pretrained_vae(x_vae, labels, vae_cfg, vae_train, cfg)
    del x_vae
    vae.save(str(vae_path))
    return vae, vae_source


def activity_label(kind: str, box_type: int, position: str) -> int:
    """Index in :data:`ACTIVITIES` of a phase's annotated activity."""
    return ACTIVITIES.index(f"box{box_type}_{position}" if kind == "box" else kind)


def q_learning(cfg: TrainConfig, learner: Learner, lat: Latents, train_episodes: list[Episode],
               test_episodes: list[Episode], wall_before: float,
               tuner: EndToEndTuner | None = None) -> float:
    """The DRQN iterations still to do (a checkpoint after each); returns the loop's start.

    Each iteration: epsilon and the learning rate of the iteration, the tuner's latent refresh
    when due, one collection of epsilon-greedy episodes into the replay, the minibatch updates;
    then, beside the next iteration (:mod:`hrc_sim.app.iteration_record`), the greedy policy
    scored on a training sample and on the test partners, and the checkpoint."""
    from torch.utils.tensorboard import SummaryWriter

    from hrc_sim.agents import EpsilonSchedule, fit_iteration
    from hrc_sim.app.iteration_record import IterationRecorder

    agent, state = learner.agent, learner.state
    curve_idx = np.random.default_rng(cfg.seed + 2).choice(
        len(train_episodes), size=min(cfg.curve_episodes, len(train_episodes)), replace=False)
    curve_bt = [train_episodes[k].bt for k in curve_idx]
    curve_episodes = [train_episodes[k] for k in curve_idx]
    test_bt = [e.bt for e in test_episodes]

    def score(net: torch.nn.Module, train_lat: list[np.ndarray],
              test_lat: list[np.ndarray]) -> tuple[float, float]:
        return (greedy_mean(net, train_lat, curve_bt, curve_episodes),
                greedy_mean(net, test_lat, test_bt, test_episodes))

    schedule = EpsilonSchedule(cfg.epsilon_start, cfg.epsilon_end,
                               max(cfg.epsilon_decay * cfg.iterations, 1e-9))
    writer = SummaryWriter(str(cfg.out / TENSORBOARD), purge_step=state.iteration)
    bar = progress_bar(cfg.iterations, "q-learning", "iteration", cfg.progress, delay=0.0)
    bar.update(state.iteration)
    t_loop = time.perf_counter()
    with IterationRecorder(learner, cfg.out, writer, score,
                           None if tuner is None else tuner.checkpoint_entry) as recorder:
        for it in range(state.iteration, cfg.iterations):
            epsilon = schedule(it)
            for group in agent.optimizer.param_groups:
                group["lr"] = iteration_lr(cfg, it)
            if tuner is not None:
                tuner.refresh_if_due(it)
            rollout = collect(cfg, learner, epsilon, train_episodes, lat.train)
            loss = fit_iteration(agent, learner.replay, updates=cfg.updates_per_iteration,
                                 batch_size=cfg.batch_size, rng=agent.rng,
                                 sync_every=cfg.target_sync,
                                 update=None if tuner is None else tuner.update)
            point = {"iteration": it + 1, "epsilon": epsilon, "loss": float(loss),
                     "rollout_reward_s": rollout}
            recorder.submit(point, wall_before + (time.perf_counter() - t_loop),
                            [lat.train[k] for k in curve_idx], lat.test)
            bar.update(1)
            last = recorder.last
            if last is not None:
                bar.set_postfix(reward=f"{last['mean_reward_s']:+.2f}", eps=f"{epsilon:.2f}")
    bar.close()
    writer.flush()
    writer.close()
    return t_loop


def iteration_lr(cfg: TrainConfig, it: int) -> float:
    """The Q-learning rate of iteration ``it`` (0-based): ``lr`` for the first half, then
    falling geometrically to ``lr * lr_decay`` at the last iteration."""
    half = cfg.iterations // 2
    frac = max(it - half, 0) / max(cfg.iterations - 1 - half, 1)
    return cfg.lr * cfg.lr_decay ** min(frac, 1.0)


def collect(cfg: TrainConfig, learner: Learner, epsilon: float, train_episodes: list[Episode],
            train_lat: list[np.ndarray]) -> float:
    """One iteration's epsilon-greedy episodes into the replay; their mean reward."""
    from hrc_sim.app.pipeline import episode_q_values, epsilon_greedy_walk

    rng, replay = learner.rng, learner.replay
    picks = rng.choice(len(train_episodes), size=cfg.episodes_per_iteration)
    qs = episode_q_values(learner.agent.online, [train_lat[k] for k in picks],
                          [train_episodes[k].bt for k in picks])
    rollout = []
    for k, q in zip(picks, qs, strict=True):
        lo, hi = cfg.explore_act
        p_act = lo if lo == hi else float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
        i, a = epsilon_greedy_walk(q, epsilon, rng, p_act)
        ep = train_episodes[k]
        actions = np.zeros(i + 1, dtype=np.int64)
        actions[i] = a
        rewards = np.zeros(i + 1, dtype=np.float32)
        rewards[i] = ep.rewards[i, a]
        rollout.append(float(rewards[i]))
        table = ep.rewards[:i + 1] if cfg.all_actions else None
        replay.add_episode(train_lat[k][:i + 1], ep.bt[:i + 1], actions, rewards, table=table,
                           at_event=i == ep.n_decisions - 1, source=int(k))
    return float(np.mean(rollout))


def greedy_mean(net: torch.nn.Module, lat: list[np.ndarray], bts: list[np.ndarray],
                episodes: list[Episode]) -> float:
    """Mean reward over ``episodes`` of the greedy policy of the Q-network ``net``."""
    from hrc_sim.app.pipeline import episode_q_values, greedy_choice

    qs = episode_q_values(net, lat, bts)
    return float(np.mean([episodes[k].rewards[i, a] for k, q in enumerate(qs)
                          for i, a in [greedy_choice(q)]]))


def heldout_metrics(cfg: TrainConfig, learner: Learner, lat: Latents, train_env: PackagingEnv,
                    test_env: PackagingEnv, wall_total: float,
                    tuner: EndToEndTuner | None = None,
                    contacts: list[np.ndarray] | None = None) -> dict[str, Any]:
    """metrics.json: the greedy learner on the test partners beside the reference policies;
    ``contacts``: the test episodes' contact forecast, where the reward model has one."""
    from hrc_sim.app.pipeline import episode_q_values, greedy_choice
    from hrc_sim.envs.evaluation import reference_scores, summarize

    test_episodes = test_env.episodes
    e2e = {} if tuner is None else tuner.final_metrics()  # re-encodes the test split first
    qs = episode_q_values(learner.agent.online, lat.test, [e.bt for e in test_episodes])
    choices = [greedy_choice(q) for q in qs]
    rewards = [float(e.rewards[i, a]) for e, (i, a) in zip(test_episodes, choices, strict=True)]
    held = summarize(rewards, [e.kind for e in test_episodes])
    ref = reference_scores(test_episodes, cfg.seed + 3)
    oracle = ref["oracle"]["mean_reward_s"]
    return {
        "heldout_mean_reward_s": held["mean_reward_s"],
        "heldout_ci95_s": held["ci95_s"],
        "heldout_by_phase": held["by_phase"],
        "heldout_episodes": held["episodes"],
        "oracle_mean_reward_s": oracle,
        "random_mean_reward_s": ref["random"]["mean_reward_s"],
        "reactive_mean_reward_s": ref["reactive"]["mean_reward_s"],
        "fraction_of_oracle": held["mean_reward_s"] / oracle if oracle else 0.0,
        "best_mean_reward_s": ref["best"]["mean_reward_s"],
        "heldout_contacts": None if contacts is None else int(sum(
            bool(c[i, a]) for c, (i, a) in zip(contacts, choices, strict=True))),
        "reward_model": train_env.reward_model.name,
        "reward_fingerprint": getattr(train_env.reward_model, "fingerprint", None),
        "train_episodes": len(train_env.episodes),
        "curve": [{k: v for k, v in p.items()} for p in learner.state.curve],
        "wall_s": float(wall_total),
        "vae": lat.vae_source,
        "vae_s": float(lat.vae_s),
        **e2e,
    }


def _announce_first_use(cfg: TrainConfig) -> None:
    """One line on stderr when the default data set is not cached yet, with the time that
    generating it and parsing its frames takes for its size
    (:func:`hrc_sim.human.mocap.dataset.first_use_s`); progress bars follow."""
    from hrc_sim.human.mocap import GeneratorConfig
    from hrc_sim.human.mocap.dataset import cache_root, dataset_cached, first_use_s

    if cfg.data is None and cfg.progress and not dataset_cached(
            cfg.sessions, cfg.data_seed, GeneratorConfig(motion=cfg.motion)):
        print(f"first use: generating the default data set ({cfg.sessions} sessions, motion "
              f"{cfg.motion}) and its frame cache under {cache_root()}; about "
              f"{_duration(first_use_s(cfg.sessions))}", file=sys.stderr, flush=True)


def _duration(seconds: float) -> str:
    """``seconds`` rounded for a person: "40 s", "3 min"."""
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"


def plot_learning_curve(curve: list[dict[str, float]], path: Path,
                        metrics: dict[str, Any] | None = None) -> None:
    """The greedy policy's mean reward per iteration (train sample and held-out), as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    its = [p["iteration"] for p in curve]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    ax.plot(its, [p["mean_reward_s"] for p in curve], label="greedy, training partners")
    ax.plot(its, [p["heldout_reward_s"] for p in curve], label="greedy, held-out partners")
    if metrics:
        ax.axhline(metrics["oracle_mean_reward_s"], ls="--", c="k", lw=1, label="oracle")
        ax.axhline(0.0, ls=":", c="grey", lw=1, label="reactive")
    ax.set_xlabel("iteration")
    ax.set_ylabel("mean time saved per phase [s]")
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure_atomic(fig, path)


def main(argv: list[str] | None = None) -> int:
    """Parse the flags (one per :class:`TrainConfig` field) and train; ``--resume --out RUN``
    takes the settings not given from the run's config.json."""
    cfg = parse_tyro(TrainConfig, argv, description=__doc__, prog=_prog())
    return run_cli(lambda: _train_or_tell_how_to_resume(resumed_config(cfg, argv)))


def _prog() -> str:
    """The command as the user typed it: the console script ``hrc-train`` or the module."""
    return "hrc-train" if Path(sys.argv[0]).name == "hrc-train" else "python -m hrc_sim.train"


def resumed_config(cfg: TrainConfig, argv: list[str] | None) -> TrainConfig:
    """``cfg`` as parsed again with the run's stored settings as the defaults when it resumes a
    run folder with a config.json (so that ``--resume --out RUN`` alone continues RUN, and a
    flag given still counts: :func:`~hrc_sim.app.run.resume_state` refuses one that differs);
    the settings that may differ on resume keep this command's defaults."""
    if not (cfg.resume and (cfg.out / CONFIG).is_file()):
        return cfg
    fresh = TrainConfig()
    saved = replace(config_from_json(load_run_config(cfg.out)),
                    **{k: getattr(fresh, k) for k in RESUME_IGNORED})
    return parse_tyro(TrainConfig, argv, description=__doc__, default=saved, prog=_prog())


def _train_or_tell_how_to_resume(cfg: TrainConfig) -> int:
    try:
        return _report(cfg, train(cfg))
    except KeyboardInterrupt:
        if not (cfg.out / CONFIG).is_file():
            raise
        print(f"interrupted; resume with: python -m hrc_sim.train --resume --out {cfg.out}",
              file=sys.stderr, flush=True)
        return 130


def _report(cfg: TrainConfig, metrics: dict[str, Any]) -> int:
    contacts = metrics.get("heldout_contacts")
    seen = "" if contacts is None else (
        f", robot-person contact forecast in {contacts} of {metrics['heldout_episodes']}")
    print(f"held-out mean time saved per phase: {metrics['heldout_mean_reward_s']:+.3f} s "
          f"± {metrics['heldout_ci95_s']:.3f} (best {metrics['best_mean_reward_s']:+.3f}, "
          f"oracle {metrics['oracle_mean_reward_s']:+.3f}, "
          f"random {metrics['random_mean_reward_s']:+.3f}, reactive 0){seen} in "
          f"{metrics['wall_s']:.0f} s -> {cfg.out}")
    return 0

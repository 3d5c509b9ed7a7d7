"""Train the paper's learner: ST-GCN beta-VAE, then recurrent Q-learning (DRQN) on its latents.

``python -m hrc_sim.train`` with no arguments uses the default synthetic data set (generated and
cached on first use), the shipped physics-measured durations (``--reward timing``), pretrains
the VAE, trains the Q-function for 100 iterations of 50 minibatch updates of 128 experiences
(the paper's §4.2), evaluates on the test partners against reactive, random and oracle, and
writes ``runs/<name>/``: ``config.json``, ``metrics.json``, ``vae.pt``, ``checkpoint.pt``
(written atomically every iteration; ``--resume`` continues from it), ``learning_curve.png``
and TensorBoard event files.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from hrc_sim.atomic import atomic_path, write_json_atomic
from hrc_sim.cli import parse_tyro, run_cli

RUN_KIND = "TrainRun"


@dataclass
class TrainConfig:
    """Configuration of one training run (every field is a command-line flag)."""

    out: Path = Path("runs/default")
    """Run folder for config.json, metrics.json, checkpoints, the curve and TensorBoard events."""
    seed: int = 0
    """Seed of the networks, exploration and replay sampling."""
    reward: Literal["timing", "fixed"] = "timing"
    """Reward model: durations measured in physics (timing) or the paper's Table 1 (fixed)."""
    latent_dim: int = 16
    """Size of the VAE latent (the paper swept it)."""
    lstm_hidden: int = 64
    """LSTM hidden size of the Q-function (the paper swept it)."""
    iterations: int = 100
    """Training iterations (paper: 100)."""
    updates_per_iteration: int = 50
    """Minibatch updates per iteration (paper: 50)."""
    batch_size: int = 128
    """Experiences (steps) per minibatch (paper: 128)."""
    episodes_per_iteration: int = 256
    """Epsilon-greedy episodes collected into the replay before each iteration's updates."""
    sessions: int = 200
    """Sessions of the default synthetic data set (paper: 200 recorded sessions)."""
    data: Path | None = None
    """A folder of session_*.bvh + .json to train on instead of the synthetic set."""
    data_seed: int = 0
    """Seed of the default synthetic data set."""
    durations: Path | None = None
    """A durations.json for the timing rewards (default: the one shipped with the package)."""
    resume: bool = False
    """Continue an interrupted run in --out from its last checkpoint."""
    vae_epochs: int = 4
    """VAE pretraining epochs."""
    vae_windows: int = 6000
    """Windows drawn from the training sessions for VAE pretraining (0 = all)."""
    beta: float = 1.0
    """Weight of the KL term of the beta-VAE (paper eq. 1)."""
    aux_weight: float = 0.0
    """Weight of the VAE's supervised auxiliary activity-classification loss (paper Fig. 5);
    0 = the plain unsupervised beta-VAE. Labels: see :func:`activity_label`."""
    gamma: float = 0.99
    """Discount factor of the Q-target (paper eq. 2)."""
    lr: float = 1e-3
    """Adam learning rate of the Q-function."""
    epsilon_start: float = 1.0
    """Exploration rate at the first iteration."""
    epsilon_end: float = 0.05
    """Exploration rate after the decay."""
    epsilon_decay: float = 0.3
    """Fraction of the iterations over which epsilon decays linearly."""
    explore_act: tuple[float, float] = (0.05, 0.05)
    """Probability that an exploratory decision acts (a random non-wait action) rather than
    waits, drawn per episode log-uniformly between the two values (equal values: fixed).
    5/6 is textbook epsilon-greedy (a uniformly random action over the 6), under which an
    episode almost never gets past its first few decisions; 0.05 spreads the exploratory
    stopping time over the phase (mean 20 decisions = 5 s)."""
    double_dqn: bool = False
    """Double DQN targets (the online net picks the next action, the target net values it)."""
    q_loss: Literal["mse", "huber"] = "mse"
    """TD loss: squared error (paper eq. 2) or Huber."""
    target_sync: int = 50
    """Minibatch updates between target-network syncs (50 = once per paper iteration)."""
    curve_episodes: int = 400
    """Training episodes (a fixed sample) on which the greedy policy is scored each iteration."""
    threads: int = 2
    """torch CPU threads for the VAE (the Q-learning always runs on one)."""
    vae_cache: bool = True
    """Reuse a VAE pretrained before on the same windows with the same settings and seed
    ($HRC_SIM_CACHE/vae; a sweep over LSTM sizes or reward models pretrains it once)."""
    progress: bool = True
    """Show progress bars."""

    def validate(self) -> None:
        """Refuse values that cannot make a run, with a one-line message."""
        positive = ("latent_dim", "lstm_hidden", "iterations", "updates_per_iteration",
                    "batch_size", "episodes_per_iteration", "sessions", "vae_epochs", "threads")
        for name in positive:
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got "
                                 f"{getattr(self, name)}")
        if not 0 <= self.epsilon_end <= self.epsilon_start <= 1:
            raise ValueError("epsilon must satisfy 0 <= --epsilon-end <= --epsilon-start <= 1")
        if not 0 < self.gamma <= 1:
            raise ValueError(f"--gamma must lie in (0, 1], got {self.gamma}")
        lo, hi = self.explore_act
        if not 0 < lo <= hi <= 1:
            raise ValueError(f"--explore-act LO HI must satisfy 0 < LO <= HI <= 1, got {lo} {hi}")
        if self.target_sync < 1:
            raise ValueError(f"--target-sync must be >= 1, got {self.target_sync}")
        if self.aux_weight < 0:
            raise ValueError(f"--aux-weight must be >= 0, got {self.aux_weight}")


ACTIVITIES = ("box1_L", "box1_R", "box2_L", "box2_R", "bubble", "wrap")
"""Activity classes of the auxiliary loss: the annotated phase, and in the box phase the box type
and where it goes (what the person is doing; the Q-learner itself never sees these labels)."""


def activity_label(kind: str, box_type: int, position: str) -> int:
    """Index in :data:`ACTIVITIES` of a phase's annotated activity."""
    return ACTIVITIES.index(f"box{box_type}_{position}" if kind == "box" else kind)


@dataclass
class RunState:
    """What a checkpoint holds beyond the agent: progress, the curve and the RNG of rollouts."""

    iteration: int = 0
    curve: list[dict[str, float]] = field(default_factory=list)
    wall_s: float = 0.0


def config_json(cfg: TrainConfig) -> dict[str, Any]:
    """The settings as config.json holds them (paths as strings, tuples as lists), so that a
    saved config and a live one compare equal."""
    return json.loads(json.dumps(asdict(cfg), default=str))


RESUME_IGNORED = ("out", "resume", "progress", "threads", "vae_cache")
"""Settings that may differ between a run's config.json and the command that resumes it (a run
folder may be moved; progress bars and the cache do not change the results; the VAE's thread
count does, in the last bits, but a resumed run reuses its saved vae.pt)."""


def load_run_config(run: Path) -> dict[str, Any]:
    """A run folder's ``config.json``, checked to hold exactly the :class:`TrainConfig` fields.

    Raises:
        ValueError: one line naming the file: unreadable, not JSON, or a missing or unknown key.
    """
    path = Path(run) / "config.json"
    try:
        saved = json.loads(path.read_text())
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg}); "
                         "a damaged run folder") from None
    if not isinstance(saved, dict):
        raise ValueError(f"{path}: must hold a JSON object of training settings")
    fields = set(config_json(TrainConfig()))
    unknown, missing = sorted(set(saved) - fields), sorted(fields - set(saved))
    if unknown or missing:
        what = "; ".join(p for p in (f"unknown key(s) {', '.join(unknown)}" if unknown else "",
                                     f"missing key(s) {', '.join(missing)}" if missing else "")
                         if p)
        raise ValueError(f"{path}: not a config of this version of hrc_sim.train ({what})")
    return saved


def resume_state(cfg: TrainConfig) -> bool:
    """Check ``--out``/``--resume`` against the run folder; True when a checkpoint is resumed.

    ``--resume`` of a folder that holds a run's config.json but no checkpoint yet (the run was
    stopped during VAE pretraining or its first iteration) starts that run from the beginning,
    reusing a finished vae.pt; ``--resume`` of a folder that does not exist is refused.

    Raises:
        ValueError: nothing to resume, a run already there without ``--resume``, or ``--resume``
            with settings that differ from the saved ones.
    """
    out = cfg.out
    ckpt = out / "checkpoint.pt"
    if not cfg.resume:
        if ckpt.exists():
            raise ValueError(f"{out}: already holds a run; pass --resume or choose another --out")
        return False
    if not (out / "config.json").is_file():
        if ckpt.exists():
            raise ValueError(f"{out / 'config.json'}: missing beside the checkpoint")
        if not out.is_dir():
            raise ValueError(f"{ckpt}: nothing to resume (no checkpoint)")
        return False  # stopped before config.json was written: nothing was done yet
    saved = load_run_config(out)
    mine = config_json(cfg)
    differ = [k for k in saved if k not in RESUME_IGNORED and saved[k] != mine.get(k)]
    if differ:
        raise ValueError(f"{out / 'config.json'}: --resume with different settings: "
                         f"{', '.join(differ)}")
    return ckpt.is_file()


VAE_CACHE_VERSION = 1
"""Bump when the VAE's architecture or pretraining changes, so that old cache entries miss."""


def vae_cache_path(windows: np.ndarray, labels: np.ndarray | None, model_cfg: Any,
                   train_cfg: Any, seed: int, threads: int) -> Path:
    """Where the VAE pretrained on exactly these windows (and labels) with these settings,
    seed and torch thread count is cached: ``$HRC_SIM_CACHE/vae/<hash>.pt``.

    The key hashes the training windows' bytes themselves, so a changed data set, generator or
    window extraction cannot hit an entry made from other data. The thread count is part of
    the key because it changes the order of float sums, hence the VAE's bits: without it the
    same command would give different results depending on which run filled the cache.
    """
    import hashlib

    from hrc_sim.mocap.dataset import cache_root

    h = hashlib.blake2b(digest_size=16)
    h.update(json.dumps({"version": VAE_CACHE_VERSION, "seed": seed, "threads": threads,
                         "model": asdict(model_cfg),
                         "train": asdict(train_cfg), "shape": list(windows.shape)},
                        sort_keys=True).encode())
    h.update(np.ascontiguousarray(windows).data)
    if labels is not None:
        h.update(np.ascontiguousarray(labels, dtype=np.int64).data)
    return cache_root() / "vae" / f"{h.hexdigest()}.pt"


def _cached_or_pretrained_vae(windows: np.ndarray, labels: np.ndarray | None, model_cfg: Any,
                              train_cfg: Any, cfg: TrainConfig) -> tuple[Any, str]:
    """The VAE from the cache (``--vae-cache``) or freshly pretrained (and then cached), with
    where it came from: "cache" or "pretrained"."""
    from agents import load_vae, pretrain_vae

    cached = (vae_cache_path(windows, labels, model_cfg, train_cfg, cfg.seed, cfg.threads)
              if cfg.vae_cache else None)
    if cached is not None and cached.is_file():
        try:
            return load_vae(str(cached)), "cache"
        except ValueError:  # a damaged cache entry: pretrain again
            cached.unlink(missing_ok=True)
    vae = pretrain_vae(windows, model_cfg, train_cfg, seed=cfg.seed, labels=labels,
                       progress=cfg.progress)
    if cached is not None:
        try:
            cached.parent.mkdir(parents=True, exist_ok=True)
            vae.save(str(cached))
        except OSError:
            pass  # a cache that cannot be written only costs the pretraining next time
    return vae, "pretrained"


def _bar(total: int, desc: str, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, leave=False, file=sys.stderr)


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Run (or resume) training as configured; returns the metrics written to metrics.json."""
    # Bad settings, a bad run folder, bad data or durations fail first, before torch is even
    # imported and before anything is written into the run folder.
    cfg.validate()
    t_start = time.perf_counter()
    out = cfg.out
    ckpt_path = out / "checkpoint.pt"
    from_checkpoint = resume_state(cfg)
    from envs.packaging import PackagingEnv

    kw = dict(reward=cfg.reward, data=str(cfg.data) if cfg.data else None,
              sessions=cfg.sessions, seed=cfg.data_seed,
              durations=str(cfg.durations) if cfg.durations else None)
    train_env = PackagingEnv(split="train", **kw)
    test_env = PackagingEnv(split="test", **kw)

    import torch

    from agents import (
        DRQNAgent,
        DRQNConfig,
        EpisodeReplay,
        EpsilonSchedule,
        VAEConfig,
        VAETrainConfig,
        fit_iteration,
        load_checkpoint,
        load_vae,
        save_checkpoint,
    )
    from agents.checkpoint import rng_state_from_plain, rng_state_to_plain
    from envs.policies import POLICIES, run_episode
    from hrc_sim.behavior import BT_DIM
    from hrc_sim.evaluate import summarize
    from hrc_sim.pipeline import (
        encode_episodes,
        episode_q_values,
        episode_windows,
        epsilon_greedy_walk,
        greedy_choice,
    )
    from hrc_sim.task import N_ACTIONS

    torch.set_num_threads(cfg.threads)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out / "config.json", config_json(cfg))
    train_eps, test_eps = train_env.episodes, test_env.episodes
    train_win = episode_windows(train_env)
    test_win = episode_windows(test_env)

    from hrc_sim.mocap import ROKOKO21

    vae_path = out / "vae.pt"
    t_vae = time.perf_counter()
    if cfg.resume and vae_path.is_file():  # written atomically, after config.json: complete
        vae = load_vae(str(vae_path))
        vae_source = "resumed"
    else:
        vae_cfg = VAEConfig(parents=tuple(ROKOKO21.parents), center=0, window=25,
                            latent_dim=cfg.latent_dim, beta=cfg.beta)
        vae_train = VAETrainConfig(epochs=cfg.vae_epochs, max_windows=cfg.vae_windows,
                                   aux_weight=cfg.aux_weight)
        x_vae = np.concatenate(train_win)
        labels = None
        if cfg.aux_weight > 0:
            labels = np.concatenate([
                np.full(len(w), activity_label(e.kind, e.truth.box_type, e.truth.position))
                for e, w in zip(train_eps, train_win, strict=True)])
        vae, vae_source = _cached_or_pretrained_vae(x_vae, labels, vae_cfg, vae_train, cfg)
        del x_vae
        vae.save(str(vae_path))
    vae_s = time.perf_counter() - t_vae
    train_lat = encode_episodes(vae, train_win)
    test_lat = encode_episodes(vae, test_win)
    train_bt = [e.bt for e in train_eps]
    test_bt = [e.bt for e in test_eps]
    # The Q-function's batches are tiny: one thread is fastest, and several threads on a busy
    # 2-core machine were measured 30x slower (thread oversubscription).
    torch.set_num_threads(1)

    agent = DRQNAgent(DRQNConfig(latent_dim=cfg.latent_dim, bt_dim=BT_DIM, n_actions=N_ACTIONS,
                                 hidden=cfg.lstm_hidden, gamma=cfg.gamma, lr=cfg.lr,
                                 loss=cfg.q_loss, double=cfg.double_dqn),
                      seed=cfg.seed)
    replay = EpisodeReplay(cfg.latent_dim, BT_DIM)
    rng = np.random.default_rng(cfg.seed + 1)
    state = RunState()
    if from_checkpoint:
        ck = load_checkpoint(ckpt_path, RUN_KIND)
        agent = DRQNAgent.from_state_dict(ck["agent"], str(ckpt_path))
        replay = EpisodeReplay.from_state_dict(ck["replay"])
        rng.bit_generator.state = rng_state_from_plain(ck["rng"])
        state = RunState(int(ck["iteration"]), json.loads(ck["curve"]), float(ck["wall_s"]))
    curve_idx = np.random.default_rng(cfg.seed + 2).choice(
        len(train_eps), size=min(cfg.curve_episodes, len(train_eps)), replace=False)
    schedule = EpsilonSchedule(cfg.epsilon_start, cfg.epsilon_end,
                               max(cfg.epsilon_decay * cfg.iterations, 1e-9))

    def greedy_mean(lat, bts, eps) -> float:
        qs = episode_q_values(agent.online, lat, bts)
        return float(np.mean([eps[k].rewards[i, a] for k, q in enumerate(qs)
                              for i, a in [greedy_choice(q)]]))

    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(out / "tensorboard"), purge_step=state.iteration)
    bar = _bar(cfg.iterations, "q-learning", cfg.progress)
    bar.update(state.iteration)
    t_loop = time.perf_counter()
    wall_before = state.wall_s + (t_loop - t_start)
    for it in range(state.iteration, cfg.iterations):
        eps_now = schedule(it)
        picks = rng.choice(len(train_eps), size=cfg.episodes_per_iteration)
        qs = episode_q_values(agent.online, [train_lat[k] for k in picks],
                              [train_bt[k] for k in picks])
        rollout = []
        for k, q in zip(picks, qs, strict=True):
            lo, hi = cfg.explore_act
            p_act = lo if lo == hi else float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
            i, a = epsilon_greedy_walk(q, eps_now, rng, p_act)
            ep = train_eps[k]
            actions = np.zeros(i + 1, dtype=np.int64)
            actions[i] = a
            rewards = np.zeros(i + 1, dtype=np.float32)
            rewards[i] = ep.rewards[i, a]
            rollout.append(float(rewards[i]))
            replay.add_episode(train_lat[k][:i + 1], ep.bt[:i + 1], actions, rewards)
        loss = fit_iteration(agent, replay, updates=cfg.updates_per_iteration,
                             batch_size=cfg.batch_size, rng=agent.rng,
                             sync_every=cfg.target_sync)
        point = {"iteration": it + 1, "epsilon": eps_now, "loss": float(loss),
                 "rollout_reward_s": float(np.mean(rollout)),
                 "mean_reward_s": greedy_mean([train_lat[k] for k in curve_idx],
                                              [train_bt[k] for k in curve_idx],
                                              [train_eps[k] for k in curve_idx]),
                 "heldout_reward_s": greedy_mean(test_lat, test_bt, test_eps)}
        state.curve.append(point)
        for key, value in point.items():
            if key != "iteration":
                writer.add_scalar(key, value, it + 1)
        wall = wall_before + (time.perf_counter() - t_loop)
        save_checkpoint({"kind": RUN_KIND, "agent": agent.state_dict(),
                         "replay": replay.state_dict(), "rng": rng_state_to_plain(rng),
                         "iteration": it + 1, "curve": json.dumps(state.curve),
                         "wall_s": wall}, ckpt_path)
        bar.update(1)
        bar.set_postfix(reward=f"{point['mean_reward_s']:+.2f}", eps=f"{eps_now:.2f}")
    bar.close()
    writer.flush()
    writer.close()

    # Held-out evaluation on the test partners, beside the reference policies.
    qs = episode_q_values(agent.online, test_lat, test_bt)
    learner = [float(e.rewards[i, a]) for e, q in zip(test_eps, qs, strict=True)
               for i, a in [greedy_choice(q)]]
    kinds = [e.kind for e in test_eps]
    held = summarize(learner, kinds)
    ref = {}
    for name in ("reactive", "random", "oracle"):
        prng = np.random.default_rng(cfg.seed + 3)
        ref[name] = summarize([run_episode(e, POLICIES[name], prng)[0] for e in test_eps], kinds)
    wall_total = (state.wall_s if state.iteration >= cfg.iterations else
                  wall_before + (time.perf_counter() - t_loop))
    metrics = {
        "heldout_mean_reward_s": held["mean_reward_s"],
        "heldout_ci95_s": held["ci95_s"],
        "heldout_by_phase": held["by_phase"],
        "heldout_episodes": held["episodes"],
        "oracle_mean_reward_s": ref["oracle"]["mean_reward_s"],
        "random_mean_reward_s": ref["random"]["mean_reward_s"],
        "reactive_mean_reward_s": ref["reactive"]["mean_reward_s"],
        "fraction_of_oracle": (held["mean_reward_s"] / ref["oracle"]["mean_reward_s"]
                               if ref["oracle"]["mean_reward_s"] else 0.0),
        "reward_model": train_env.reward_model.name,
        "train_episodes": len(train_eps),
        "curve": [{k: v for k, v in p.items()} for p in state.curve],
        "wall_s": float(wall_total),
        "vae": vae_source,
        "vae_s": float(vae_s),
    }
    write_json_atomic(out / "metrics.json", metrics)
    plot_learning_curve(state.curve, out / "learning_curve.png", metrics)
    return metrics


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
    try:
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp)
    finally:
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """Parse the flags (one per :class:`TrainConfig` field) and train."""
    cfg = parse_tyro(TrainConfig, argv, description=__doc__)
    return run_cli(lambda: _report(cfg, train(cfg)))


def _report(cfg: TrainConfig, metrics: dict[str, Any]) -> int:
    print(f"held-out mean time saved per phase: {metrics['heldout_mean_reward_s']:+.3f} s "
          f"± {metrics['heldout_ci95_s']:.3f} (oracle {metrics['oracle_mean_reward_s']:+.3f}, "
          f"random {metrics['random_mean_reward_s']:+.3f}, reactive 0) in "
          f"{metrics['wall_s']:.0f} s -> {cfg.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The settings of one training run: :class:`TrainConfig` (every field a flag of ``python -m
hrc_sim.train``) and its JSON form, as a run folder's ``config.json`` holds it."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

from hrc_sim.human.mocap.styles import DEFAULT_MOTION


@dataclass
class TrainConfig:
    """Configuration of one training run (every field is a command-line flag)."""

    out: Path = Path("runs/default")
    """Run folder for config.json, metrics.json, checkpoints, the curve and TensorBoard events."""
    seed: int = 0
    """Seed of the networks, exploration and replay sampling."""
    reward: Literal["timing", "nominal-timing", "fixed"] = "timing"
    """Reward model: durations measured in physics less the safety layer's holds forecast per
    session (timing), the same durations with nobody near (nominal-timing), or the paper's
    Table 1 (fixed)."""
    latent_dim: int = 32
    """Size of the VAE latent (the paper swept it; 32 x 128 is the best cell of Fig. 4 on
    either reward model: docs/results/safe_rewards.md)."""
    lstm_hidden: int = 128
    """LSTM hidden size of the Q-function (the paper swept it)."""
    iterations: int = 150
    """Training iterations (paper: 100; 150 reach 85% of the safe oracle where 100 reach 81%,
    for about 35 s more of Q-learning on 2 cores: docs/results/learning.md)."""
    updates_per_iteration: int = 50
    """Minibatch updates per iteration (paper: 50)."""
    batch_size: int = 128
    """Experiences (steps) per minibatch (paper: 128)."""
    episodes_per_iteration: int = 256
    """Epsilon-greedy episodes collected into the replay before each iteration's updates."""
    sessions: int = 200
    """Sessions of the default synthetic data set (paper: 200 recorded sessions)."""
    data: Path | None = None
    """A folder of .bvh + .json (generated sessions, or recordings annotated by python -m
    hrc_sim.human.mocap annotate) to train on instead of the synthetic set."""
    data_seed: int = 0
    """Seed of the default synthetic data set."""
    motion: Literal["v1", "v2"] = DEFAULT_MOTION  # type: ignore[assignment]
    """Motion style of the synthetic data set (hrc_sim.human.mocap.styles): v2, the default, held to
    real mocap (benchmarks/studies/realism.py), or v1, the first style; the same plans and
    events."""
    durations: Path | None = None
    """A durations.json for the timing rewards (default: the one shipped with the package)."""
    resume: bool = False
    """Continue the run in --out from its last checkpoint, with its saved settings (a flag given
    must match them, except --iterations, which may be raised to train longer)."""
    vae_epochs: int = 4
    """VAE pretraining epochs."""
    vae_windows: int = 6000
    """Windows drawn from the training sessions for VAE pretraining (0 = all)."""
    beta: float = 1.0
    """Weight of the KL term of the beta-VAE (paper eq. 1)."""
    aux_weight: float = 0.0
    """Weight of the VAE's supervised auxiliary activity-classification loss (paper Fig. 5);
    0 = the plain unsupervised beta-VAE. Labels: see hrc_sim.app.train.ACTIVITIES."""
    gamma: float = 0.99
    """Discount factor of the Q-target (paper eq. 2)."""
    lr: float = 1e-3
    """Adam learning rate of the Q-function."""
    lr_decay: float = 0.1
    """Factor the Q-function's learning rate falls to, geometrically, over the second half of
    the iterations (1 = constant, the paper says nothing). At a constant rate the last
    iterate's greedy policy swung by up to 0.9 s per phase between neighbouring iterations."""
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
    all_actions: bool = True
    """Train every action at every stored decision on what the simulator says it earns there
    (the episode's reward table), not only the action taken; wait still bootstraps by
    eq. 2 (see agents/drqn.py). A departure from the paper, measured: with the taken action
    only (--no-all-actions) the box phase is learned in some seeds only
    (docs/results/learning.md)."""
    q_loss: Literal["mse", "huber"] = "mse"
    """TD loss: squared error (paper eq. 2) or Huber."""
    target_sync: int = 10
    """Minibatch updates between target-network syncs (50 = once per paper iteration). 10: the
    value of waiting has to travel back ~40 decisions from where the box type shows, one
    decision per sync."""
    end_to_end: bool = False
    """After the VAE pretraining, let the Q-loss train the ST-GCN encoder too (the paper's
    abstract and §1 claim end-to-end training; its §3.2 keeps the encoder fixed). Every k-th
    minibatch update (k = --encoder-every) re-encodes its episodes' windows with the current
    encoder (latent means) and backpropagates the eq. 2 loss into it; the other updates, the
    epsilon-greedy collection and the learning curve read cached latents, re-encoded with the
    fine-tuned encoder every --refresh-every iterations (and the replay's latents with
    them). Regulariser: the encoder has its own Adam at --encoder-lr (a hundredth of
    --lr, decayed with it), its BatchNorm statistics stay the pretraining's, and optionally
    --encoder-vae-weight times the VAE loss anchors it to the pretrained decoder. The
    fine-tuned VAE is saved in checkpoint.pt (vae.pt stays the pretrained one); evaluate and
    render use it."""
    encoder_lr: float = 1e-5
    """Adam learning rate of the encoder under --end-to-end (falls with --lr-decay).
    Adam moves every weight by about the rate per step, and the encoder's last dense layer sums
    4704 features: at 1e-4, 100 updates moved the latents (std ~1) by 2.0 on average; at 1e-5,
    60 updates by 0.1."""
    encoder_vae_weight: float = 0.0
    """Under --end-to-end: weight of the VAE's loss (eq. 1 on the minibatch's windows,
    through the pretrained, fixed decoder) added to the Q-loss on the encoder (0 = none)."""
    encoder_every: int = 10
    """Under --end-to-end: every k-th minibatch update goes through the encoder (1 = all;
    each costs 0.2-0.5 s on a shared core, against ~5 ms for an update on cached latents)."""
    refresh_every: int = 25
    """Under --end-to-end: iterations between re-encodings of the cached latents (both
    splits, ~50k windows, 20-40 s on a shared core) with the fine-tuned encoder."""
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
        if not 0 < self.lr_decay <= 1:
            raise ValueError(f"--lr-decay must lie in (0, 1], got {self.lr_decay}")
        if self.target_sync < 1:
            raise ValueError(f"--target-sync must be >= 1, got {self.target_sync}")
        if self.aux_weight < 0:
            raise ValueError(f"--aux-weight must be >= 0, got {self.aux_weight}")
        if self.encoder_lr <= 0 or self.encoder_vae_weight < 0:
            raise ValueError("--encoder-lr must be > 0 and --encoder-vae-weight >= 0")
        if self.encoder_every < 1 or self.refresh_every < 1:
            raise ValueError("--encoder-every and --refresh-every must be >= 1")
        if self.data is None:
            from hrc_sim.human.mocap import GeneratorConfig, partners_for_split
            from hrc_sim.human.mocap.dataset import min_sessions

            need = min_sessions("test", GeneratorConfig(motion=self.motion))
            if self.sessions < need:
                raise ValueError(f"--sessions {self.sessions}: the synthetic set needs at least "
                                 f"{need}, the first session of a test partner "
                                 f"({', '.join(partners_for_split('test'))}); or train on "
                                 "--data DIR")


def config_json(cfg: TrainConfig) -> dict[str, Any]:
    """The settings as config.json holds them (paths as strings, tuples as lists), so that a
    saved config and a live one compare equal."""
    return json.loads(json.dumps(asdict(cfg), default=str))


def config_from_json(saved: dict[str, Any]) -> TrainConfig:
    """The :class:`TrainConfig` of a config.json dict (:func:`config_json`'s inverse)."""
    paths = {k: None if saved[k] is None else Path(saved[k]) for k in ("out", "data", "durations")}
    return TrainConfig(**{**saved, **paths, "explore_act": tuple(saved["explore_act"])})


ADDED_LATER = {**{k: v for k, v in config_json(TrainConfig()).items()
                  if k in ("end_to_end", "encoder_lr", "encoder_vae_weight", "encoder_every",
                           "refresh_every")},
               "motion": "v1"}
"""Settings added after run folders were made, with the value that reproduces what a run made
before they existed did (``end_to_end`` off, the other end-to-end settings then without effect;
``motion`` "v1", the only style there was, whatever the default becomes): a config.json that
lacks them is read with these values."""


def with_added_settings(saved: dict[str, Any]) -> dict[str, Any]:
    """A saved config with the settings of :data:`ADDED_LATER` it lacks filled in."""
    return {**ADDED_LATER, **saved}


RESUME_IGNORED = ("out", "resume", "progress", "threads", "vae_cache")
"""Settings that may differ between a run's config.json and the command that resumes it (a run
folder may be moved; progress bars and the cache do not change the results; the VAE's thread
count does, in the last bits, but a resumed run reuses its saved vae.pt)."""

"""The supervised baselines of paper §4.3 on a trained run's latents, over a threshold grid.

``python -m hrc_sim.baselines RUN`` trains the three classifiers (bootstrapping, MC dropout,
both) on the run's episodes and writes ``RUN/baselines.json`` (every threshold's held-out
score, the best threshold, the paired margin to the run's RL learner) and each classifier as
``RUN/supervised_<method>.pt``; ``--end-to-end`` trains the encoder too
(``baselines_e2e.json``). :class:`BaselinePolicy` waits while the uncertainty is above the
threshold. The details: docs/design.md §14, "Baselines".
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hrc_sim.agents import (
    ClassifierConfig,
    LabelledEpisodes,
    SupervisedPolicyNet,
    fit_classifier,
    predict_with_uncertainty,
)
from hrc_sim.app.run import (
    BASELINES,
    BASELINES_E2E,
    load_run_agent,
    load_run_config,
    load_run_vae,
    require_finished,
    run_envs,
)
from hrc_sim.app.supervised_run import save_supervised
from hrc_sim.envs.episodes import Episode
from hrc_sim.envs.evaluation import paired_margin, score_choices
from hrc_sim.util.atomic import check_writable, write_json_atomic
from hrc_sim.util.cli import HelpParser, advance, progress_bar, run_cli
from hrc_sim.work.task import N_ACTIONS, WAIT, correct_action

METHODS = ("bootstrap", "dropout", "both")
THRESHOLDS = tuple(round(0.05 * k, 2) for k in range(1, 20))
"""The paper's threshold range, 0.05 to 0.95 in steps of 0.05."""


@dataclass
class BaselineConfig:
    """Training and evaluation settings of the supervised baselines."""

    methods: tuple[str, ...] = METHODS
    """Which of bootstrap | dropout | both to train."""
    thresholds: tuple[float, ...] = THRESHOLDS
    """Uncertainty thresholds to evaluate (wait while uncertainty > threshold)."""
    n_heads: int = 5
    """Bootstrap heads K (bootstrap and both)."""
    dropout: float = 0.2
    """MC-dropout rate on the last dense layer's output (dropout and both)."""
    dense: int = 64
    """Width of the dense layer before the heads."""
    updates: int = 1000
    """Adam steps of each classifier."""
    batch_size: int = 128
    """Labelled steps (whole episodes) per Adam step."""
    lr: float = 1e-3
    """Adam learning rate."""
    n_samples: int = 20
    """MC-dropout passes per prediction."""
    measure: str = "entropy"
    """Uncertainty measure (entropy | max_prob | variance; see agents.supervised)."""
    end_to_end: bool = False
    """Train the encoder with the classifier (from the run's pretrained VAE), every update."""
    encoder_lr: float = 1e-5
    """Adam learning rate of the encoder when ``end_to_end`` (the RL learner's default)."""
    encoder_every: int = 5
    """When ``end_to_end``: every k-th update goes through the encoder (1 = all); the others
    read the latents of the pretrained encoder (at 1e-5 the latents drift by ~0.1 over 200
    encoder updates, against a latent std of ~1; each encoder update costs 0.2-0.5 s)."""

    def validate(self) -> None:
        """One-line errors for settings that cannot make a baseline."""
        bad = [m for m in self.methods if m not in METHODS]
        if bad or not self.methods:
            raise ValueError(f"methods must be among {', '.join(METHODS)}, got {self.methods}")
        if not self.thresholds or not all(0 <= t <= 1 for t in self.thresholds):
            raise ValueError(f"thresholds must lie in [0, 1], got {self.thresholds}")
        if self.encoder_lr <= 0 or self.encoder_every < 1:
            raise ValueError(f"encoder_lr must be > 0 and encoder_every >= 1, got "
                             f"{self.encoder_lr}, {self.encoder_every}")
        for name in ("n_heads", "dense", "updates", "batch_size", "n_samples"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")


@dataclass
class Predictions:
    """Per episode: action probabilities (D, A) (wait = 0) and uncertainty (D,) in [0, 1]."""

    probs: list[np.ndarray] = field(default_factory=list)
    uncertainty: list[np.ndarray] = field(default_factory=list)


def train_baseline(method: str, latents: Sequence[np.ndarray], bts: Sequence[np.ndarray],
                   episodes: Sequence[Episode], cfg: BaselineConfig, hidden: int,
                   seed: int = 0, tuner: Any = None,
                   windows: Sequence[np.ndarray] | None = None, bar: Any = None
                   ) -> tuple[SupervisedPolicyNet, list[float]]:
    """Fit one classifier on every decision of ``episodes`` labelled with the phase's right
    action; returns the net (eval mode) and its per-update losses. With ``tuner`` (an
    :class:`agents.EncoderTuner`) and the episodes' ``windows`` the encoder is trained too;
    ``bar`` (a :func:`hrc_sim.util.cli.progress_bar`) counts the updates."""
    latent_dim, bt_dim = latents[0].shape[1], bts[0].shape[1]
    ccfg = ClassifierConfig.for_method(method, n_heads=cfg.n_heads, dropout=cfg.dropout,
                                       latent_dim=latent_dim, bt_dim=bt_dim,
                                       n_actions=N_ACTIONS, hidden=hidden, dense=cfg.dense)
    net = SupervisedPolicyNet(ccfg, seed=seed)
    data = LabelledEpisodes(latent_dim, bt_dim, ccfg.n_heads, np.random.default_rng(seed))
    for k, (lat, bt, ep) in enumerate(zip(latents, bts, episodes, strict=True)):
        data.add_episode(lat, bt, correct_action(ep.kind, ep.truth), source=k)
    losses = fit_classifier(net, data, updates=cfg.updates, batch_size=cfg.batch_size,
                            lr=cfg.lr, seed=seed, tuner=tuner, windows=windows,
                            encoder_every=cfg.encoder_every,
                            progress=False if bar is None else advance(bar))
    return net, losses


def predict_episodes(net: SupervisedPolicyNet, latents: Sequence[np.ndarray],
                     bts: Sequence[np.ndarray], n_samples: int = 20, measure: str = "entropy",
                     seed: int = 0) -> Predictions:
    """Probabilities and uncertainty at every decision, all episodes in one padded pass.

    The LSTM is causal, so padding an episode at its end leaves its own steps unchanged.
    """
    lengths = [len(lat) for lat in latents]
    t_max = max(lengths)

    def pad(arrs: Sequence[np.ndarray]) -> np.ndarray:
        out = np.zeros((len(arrs), t_max, arrs[0].shape[1]), dtype=np.float32)
        for k, a in enumerate(arrs):
            out[k, :len(a)] = a
        return out

    gen = torch.Generator().manual_seed(seed)
    probs, u = predict_with_uncertainty(net, pad(latents), pad(bts), n_samples=n_samples,
                                        measure=measure, generator=gen)  # type: ignore[arg-type]
    return Predictions([probs[k, :n] for k, n in enumerate(lengths)],
                       [u[k, :n] for k, n in enumerate(lengths)])


def threshold_choice(probs: np.ndarray, uncertainty: np.ndarray,
                     threshold: float) -> tuple[int, int]:
    """(decision index, action): the first decision whose uncertainty is <= ``threshold`` takes
    its most probable action; never certain enough -> (D - 1, WAIT), the reactive plan."""
    sure = np.flatnonzero(uncertainty <= threshold)
    if sure.size:
        return int(sure[0]), int(probs[sure[0]].argmax())
    return len(probs) - 1, WAIT


def sweep_thresholds(pred: Predictions, episodes: Sequence[Episode],
                     thresholds: Sequence[float]) -> list[dict[str, Any]]:
    """:func:`score_choices` at every threshold (per-episode rewards kept for pairing)."""
    rows = []
    for th in thresholds:
        choices = [threshold_choice(p, u, th) for p, u in zip(pred.probs, pred.uncertainty,
                                                              strict=True)]
        rows.append({"threshold": float(th), **score_choices(episodes, choices)})
    return rows


class BaselinePolicy:
    """A trained baseline at one threshold as an episode policy ``(episode, i, rng) -> action``.

    Predictions for all of the env's episodes are made once, on first use, by the same padded
    pass as :func:`predict_episodes` (same seed -> the same MC-dropout samples), so
    :func:`envs.evaluation.evaluate_episodes` reproduces :func:`sweep_thresholds`.
    """

    def __init__(self, net: SupervisedPolicyNet, threshold: float, env: Any,
                 latents: Sequence[np.ndarray], n_samples: int = 20, measure: str = "entropy",
                 seed: int = 0) -> None:
        if len(latents) != len(env.episodes):
            raise ValueError(f"latents for {len(latents)} episodes, the env has "
                             f"{len(env.episodes)}")
        self.net, self.threshold, self.env, self.latents = net, threshold, env, latents
        self.n_samples, self.measure, self.seed = n_samples, measure, seed
        self._choice: dict[int, tuple[int, int]] | None = None

    def _prepare(self) -> dict[int, tuple[int, int]]:
        eps = self.env.episodes
        pred = predict_episodes(self.net, self.latents, [e.bt for e in eps], self.n_samples,
                                self.measure, self.seed)
        return {id(e): threshold_choice(p, u, self.threshold)
                for e, p, u in zip(eps, pred.probs, pred.uncertainty, strict=True)}

    def __call__(self, ep: Episode, i: int, rng: np.random.Generator) -> int:
        if self._choice is None:
            self._choice = self._prepare()
        if id(ep) not in self._choice:
            raise ValueError("BaselinePolicy: the episode is not one of its env's episodes")
        at, a = self._choice[id(ep)]
        return a if i >= at else WAIT


def _strip(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row.items() if k != "rewards"}


def run_baselines(run: Path, cfg: BaselineConfig | None = None, envs: tuple[Any, Any] | None = None,
                  seed: int | None = None, write: bool = True, save: bool = True,
                  allow_unfinished: bool = False) -> dict[str, Any]:
    """Train and evaluate the baselines on a training run's latents (docs/design.md §14).

    Args:
        run: a run folder of :mod:`hrc_sim.app.train` (:mod:`hrc_sim.app.run`).
        cfg: baseline settings (defaults when None).
        envs: (train env, test env) already built for this run's data and reward (saves the
            loading); None builds them from the run's config.json.
        seed: seed of the classifiers and MC samples (default: the run's seed).
        write: write ``run/baselines.json`` (atomically).
        save: save each classifier as ``run/supervised_<method>.pt`` (atomically).
        allow_unfinished: accept a run whose training did not finish (no metrics.json).
    """
    from hrc_sim.app.pipeline import (
        encode_episodes,
        episode_q_values,
        episode_windows,
        greedy_choice,
    )

    cfg = cfg or BaselineConfig()
    cfg.validate()
    run = require_finished(Path(run), allow_unfinished)
    if write or save:
        check_writable(run, folder=True)
    rc = load_run_config(run)
    seed = int(rc["seed"]) if seed is None else seed
    t0 = time.perf_counter()
    train_env, test_env = run_envs(rc) if envs is None else envs
    wins = (episode_windows(train_env), episode_windows(test_env))
    vae = load_run_vae(run)  # the RL learner's (fine-tuned, for an end-to-end run)
    test_lat = encode_episodes(vae, wins[1])
    encoder = None
    if cfg.end_to_end:  # each method fine-tunes its own copy of the pretrained VAE
        pretrained = load_run_vae(run, fine_tuned=False)
        encoder = (pretrained, *wins)
        train_lat = (encode_episodes(pretrained, wins[0])
                     if cfg.encoder_every > 1 else
                     # every update re-encodes its windows: the stored latents are never read
                     [np.zeros((len(w), vae.latent_dim), np.float32) for w in wins[0]])
    else:
        train_lat = encode_episodes(vae, wins[0])
    train_eps, test_eps = train_env.episodes, test_env.episodes
    t_encode = time.perf_counter() - t0

    agent = load_run_agent(run)
    rl_choices = [greedy_choice(q) for q in
                  episode_q_values(agent.online, test_lat, [e.bt for e in test_eps])]
    rl = score_choices(test_eps, rl_choices)

    # the seed offset is the method's place in METHODS: one method alone is the same classifier
    # (an end-to-end classifier is not saved: it reads its own encoder, not the run's latents)
    with progress_bar(cfg.updates * len(cfg.methods), "baseline updates", unit="update") as bar:
        methods = {method: study_method(method, METHODS.index(method), cfg,
                                        (train_lat, train_eps), (test_lat, test_eps), rl,
                                        int(rc["lstm_hidden"]), seed,
                                        run if save and encoder is None else None, encoder, bar)
                   for method in cfg.methods}
    best_method = max(methods, key=lambda m: methods[m]["best"]["mean_reward_s"])
    result = {
        "run": str(run), "reward_model": test_env.reward_model.name, "config": asdict(cfg),
        "seed": seed, "frozen_encoder": not cfg.end_to_end,
        "rl_end_to_end": bool(rc["end_to_end"]),
        "rl": _strip(rl), "methods": methods, "best_method": best_method,
        "best_threshold": methods[best_method]["best"]["threshold"],
        "margin_rl_minus_best": methods[best_method]["margin_rl_minus_best"],
        "encode_s": t_encode, "wall_s": time.perf_counter() - t0,
    }
    if write:
        write_json_atomic(run / (BASELINES_E2E if cfg.end_to_end else BASELINES), result)
    return result


def study_method(method: str, m_idx: int, cfg: BaselineConfig, train: tuple[list, list],
                 test: tuple[list, list], rl: dict[str, Any], hidden: int,
                 seed: int, save_in: Path | None = None,
                 encoder: tuple[Any, list, list] | None = None, bar: Any = None
                 ) -> dict[str, Any]:
    """Train one method's classifier and sweep its threshold on both splits (latents,
    episodes); the test partners choose the best threshold, as in the paper. With ``save_in``
    (a run folder) the classifier is saved there with that threshold. ``encoder`` (pretrained
    VAE, train windows, test windows): train a copy of the encoder with it, and sweep on the
    latents of the fine-tuned copy. ``bar`` counts the classifier's updates."""
    import copy

    from hrc_sim.agents import EncoderTuner
    from hrc_sim.agents.end_to_end import parameter_change
    from hrc_sim.app.pipeline import encode_episodes

    (train_lat, train_eps), (test_lat, test_eps) = train, test
    t1 = time.perf_counter()
    tuner = None
    if encoder is not None:
        tuner = EncoderTuner(copy.deepcopy(encoder[0]), lr=cfg.encoder_lr,
                             seed=seed + 10 * m_idx)
    net, losses = train_baseline(method, train_lat, [e.bt for e in train_eps], train_eps,
                                 cfg, hidden=hidden, seed=seed + 10 * m_idx, tuner=tuner,
                                 windows=None if encoder is None else encoder[1], bar=bar)
    t_fit = time.perf_counter() - t1
    if tuner is not None:
        assert encoder is not None
        train_lat, test_lat = (encode_episodes(tuner.vae, w, batch_size=256)
                               for w in encoder[1:])
    test_rows = sweep_thresholds(
        predict_episodes(net, test_lat, [e.bt for e in test_eps], cfg.n_samples,
                         cfg.measure, seed), test_eps, cfg.thresholds)
    train_rows = sweep_thresholds(
        predict_episodes(net, train_lat, [e.bt for e in train_eps], cfg.n_samples,
                         cfg.measure, seed), train_eps, cfg.thresholds)
    best = max(range(len(test_rows)), key=lambda k: test_rows[k]["mean_reward_s"])
    honest = max(range(len(train_rows)), key=lambda k: train_rows[k]["mean_reward_s"])
    if save_in is not None:
        save_supervised(save_in, method, net, test_rows[best]["threshold"], cfg.measure,
                        cfg.n_samples)
    return {
        "thresholds": [_strip(r) for r in test_rows],
        "train_thresholds": [{"threshold": r["threshold"],
                              "mean_reward_s": r["mean_reward_s"]} for r in train_rows],
        "best": _strip(test_rows[best]),
        "best_on_train": {"threshold": train_rows[honest]["threshold"],
                          **_strip(test_rows[honest])},
        "margin_rl_minus_best": paired_margin(rl["rewards"], test_rows[best]["rewards"]),
        "final_loss": float(np.mean(losses[-50:])),
        "fit_s": t_fit,
        "encode_s": time.perf_counter() - t1 - t_fit if tuner is not None else 0.0,
        "encoder_change": (None if encoder is None or tuner is None
                           else parameter_change(encoder[0].encoder.state_dict(),
                                                 tuner.vae.encoder)),
    }


def main(argv: list[str] | None = None) -> int:
    """Train and evaluate the baselines on one training run."""
    parser = HelpParser(prog="python -m hrc_sim.baselines", description=main.__doc__)
    parser.add_argument("run", type=Path, help="a training run folder runs/<name>")
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS),
                        help="the classifiers to train (default: all three)")
    parser.add_argument("--updates", type=int, default=BaselineConfig.updates,
                        help="Adam steps per classifier (default: %(default)s)")
    parser.add_argument("--n-samples", type=int, default=BaselineConfig.n_samples,
                        help="MC-dropout samples per decision (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=None, help="default: the run's seed")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    parser.add_argument("--checkpoints-only", action="store_true",
                        help="save RUN/supervised_<method>.pt only; leave baselines.json alone")
    parser.add_argument("--end-to-end", action="store_true",
                        help="train the encoder with each classifier (from the run's vae.pt)")
    parser.add_argument("--encoder-lr", type=float, default=BaselineConfig.encoder_lr,
                        help="the encoder's learning rate under --end-to-end "
                        "(default: %(default)s)")
    parser.add_argument("--encoder-every", type=int, default=BaselineConfig.encoder_every,
                        help="under --end-to-end, every k-th step trains the encoder "
                        "(default: %(default)s)")
    parser.add_argument("--allow-unfinished", action="store_true",
                        help="accept a run whose training did not finish (no metrics.json)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = parser.parse_args(argv)
    torch.set_num_threads(max(1, args.threads))
    cfg = BaselineConfig(methods=tuple(args.methods), updates=args.updates,
                         n_samples=args.n_samples, end_to_end=args.end_to_end,
                         encoder_lr=args.encoder_lr, encoder_every=args.encoder_every)
    return run_cli(lambda: _report(args, run_baselines(args.run, cfg, seed=args.seed,
                                                       write=not args.checkpoints_only,
                                                       allow_unfinished=args.allow_unfinished)),
                   progress=not args.no_progress)


def _report(args: argparse.Namespace, res: dict[str, Any]) -> int:
    for method, m in res["methods"].items():
        b = m["best"]
        print(f"{method:9s} best threshold {b['threshold']:.2f}: {b['mean_reward_s']:+.3f} s "
              f"± {b['ci95_s']:.3f}")
    mg = res["margin_rl_minus_best"]
    where = ("supervised_<method>.pt" if args.checkpoints_only else
             BASELINES_E2E if args.end_to_end else BASELINES)
    print(f"RL {res['rl']['mean_reward_s']:+.3f} s; RL - best baseline {mg['mean_s']:+.3f} s "
          f"± {mg['ci95_s']:.3f} -> {args.run / where}")
    return 0

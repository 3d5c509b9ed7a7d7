"""Online adaptation of a trained run to one new partner (the paper's "fast adaptation" claim).

The partner's sessions arrive one at a time; after each, the learner updates on what it has
seen of this partner and is scored greedily on the partner's held-out sessions and on a fixed
sample of the training partners' episodes (forgetting). :func:`adapt_rl` (the run's DRQN),
:func:`adapt_supervised` (its MC-dropout baseline) and :func:`train_specialist` (the
reference) share one update scheme: docs/design.md §14, "Adaptation".
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hrc_sim.envs.episodes import Episode
from hrc_sim.envs.evaluation import score_choices
from hrc_sim.util.cli import progress_bar

CURVE_POINTS = (0, 1, 2, 4, 8, 16)
"""Sessions after which the curve is reported (those up to ``--sessions``, and that one)."""
GUARD_MODES = ("undo", "scale")
"""What ``--guard-mode`` accepts (see :attr:`AdaptSettings.guard_mode`)."""
GUARD_FRACTIONS = (0.5, 0.25)
"""The fractions of a session's step ``--guard-mode scale`` tries, largest first, once the whole
step (1) has failed the guard; if none passes, the session is undone (0)."""


@dataclass
class AdaptSettings:
    """How an adaptation runs (docs/design.md §14, "Adaptation")."""

    sessions: int = 16
    """Adaptation sessions K (the partner needs K + eval_sessions)."""
    eval_sessions: int = 8
    """The partner's last sessions, kept for scoring; never trained on."""
    updates: int = 300
    """Minibatch updates after each session (6 times the trainer's per iteration; chosen, see
    docs/results/adaptation.md)."""
    batch_size: int = 128
    """Steps per minibatch (the trainer's)."""
    lr: float = 3e-4
    """Adam learning rate of the updates (the trainer ends at 1e-4)."""
    partner_share: float = 0.3
    """Share of the replay's steps that are the partner's (once ``share_ramp`` sessions are
    seen)."""
    share_ramp: int = 8
    """Sessions over which the partner's share grows linearly to ``partner_share``: after k
    sessions it is ``partner_share * min(1, k / share_ramp)``; 0: the full share from the first
    session on."""
    anchor: float = 0.0
    """Weight of an L2 penalty pulling the parameters back to the unadapted ones (the sum of
    their squared change, added to the loss); 0: none."""
    old_episodes: int = 700
    """Training partners' episodes replayed beside the partner's (the default train split has
    926: with the 200 scored for forgetting, nearly all of them)."""
    old_eval_episodes: int = 200
    """Training partners' episodes scored for forgetting (disjoint from the replayed ones)."""
    target_sync: int = 10
    """Updates between target-network syncs (the default trainer's)."""
    specialist_updates: int = 1500
    """Updates of the specialist trained from scratch."""
    seed: int = 0
    """Seed of the episode samples and minibatches."""

    guard: float = 0.0
    """Forgetting guard (s): after each session the training partners' replayed episodes (what
    the learner may look at; never the forgetting score's) are scored, and if their score has
    fallen more than ``guard`` below the unadapted run's, that session's updates are undone
    (early stopping); 0: off."""
    guard_mode: str = "undo"
    """What the guard does to a session that forgets too much: ``undo`` drops its updates
    whole; ``scale`` steps the weights back along the line from the session's start to its end,
    to the largest of the fractions 0.5, 0.25 (:data:`GUARD_FRACTIONS`) that is within
    ``guard`` (0: undone, as ``undo``)."""
    distill: float = 0.0
    """RL only: weight of a distillation term holding the Q-values of the training partners'
    replayed steps to the unadapted network's (the mean squared difference over every action of
    their steps in each minibatch, added to the loss; learning without forgetting in function
    space, where ``anchor`` holds the weights; measured at 1 over the benchmark's 5 runs and not
    chosen, see docs/results/adaptation.md); 0: off."""
    guard_episodes: int = 0
    """RL only: the last ``guard_episodes`` of the ``old_episodes`` are kept out of the replay
    and the guard scores them (never trained on, so not the optimistic proxy the replayed ones
    are); 0: the guard scores the replayed episodes."""

    def validate(self) -> None:
        """One-line errors for settings that cannot adapt."""
        for name in ("sessions", "eval_sessions", "updates", "batch_size", "old_eval_episodes",
                     "specialist_updates", "target_sync"):
            if getattr(self, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1, "
                                 f"got {getattr(self, name)}")
        if self.old_episodes < 0:
            raise ValueError(f"--old-episodes must be >= 0, got {self.old_episodes}")
        if not 0 <= self.guard_episodes < max(self.old_episodes, 1):
            raise ValueError(f"--guard-episodes must be >= 0 and below --old-episodes "
                             f"({self.old_episodes}), got {self.guard_episodes}")
        if self.share_ramp < 0:
            raise ValueError(f"--share-ramp must be >= 0, got {self.share_ramp}")
        if not self.guard >= 0:
            raise ValueError(f"--guard must be >= 0, got {self.guard}")
        if self.guard_mode not in GUARD_MODES:
            raise ValueError(f"--guard-mode must be one of {', '.join(GUARD_MODES)}, "
                             f"got {self.guard_mode!r}")
        if not self.anchor >= 0:
            raise ValueError(f"--anchor must be >= 0, got {self.anchor}")
        if not self.distill >= 0:
            raise ValueError(f"--distill must be >= 0, got {self.distill}")
        if not 0 < self.partner_share <= 1:
            raise ValueError(f"--partner-share must lie in (0, 1], got {self.partner_share}")
        if not self.lr > 0:
            raise ValueError(f"--lr must be > 0, got {self.lr}")

    def share(self, k: int) -> float:
        """The partner's share of the replay after ``k`` sessions (see ``share_ramp``)."""
        if self.share_ramp <= 0:
            return self.partner_share
        return self.partner_share * min(1.0, k / self.share_ramp)

    def points(self) -> list[int]:
        """The curve's session counts: :data:`CURVE_POINTS` up to ``sessions``, and it."""
        return sorted({p for p in CURVE_POINTS if p <= self.sessions} | {self.sessions})


@dataclass
class Split:
    """Episodes with their VAE latents (D, latent) each."""

    eps: list[Episode]
    lat: list[np.ndarray]

    def __len__(self) -> int:
        return len(self.eps)


@dataclass
class PartnerData:
    """Everything an adaptation reads, encoded once by the run's VAE."""

    partner: str
    split: str
    adapt: list[Split]
    """One per adaptation session, in session order."""
    eval: Split
    old_replay: Split
    old_eval: Split
    n_sessions: int
    prepare_s: float


def choices_rl(agent: Any, split: Split) -> list[tuple[int, int]]:
    """The greedy (decision, action) of ``agent`` on each episode."""
    from hrc_sim.app.pipeline import episode_q_values, greedy_choice

    qs = episode_q_values(agent.online, split.lat, [e.bt for e in split.eps])
    return [greedy_choice(q) for q in qs]


def _stats(scored: dict[str, Any]) -> dict[str, Any]:
    keep = ("mean_reward_s", "ci95_s", "episodes", "by_phase", "wrong_action_rate",
            "mean_t_b_when_acting_s")
    return {k: scored[k] for k in keep}


class Curve:
    """Scores after each session: the partner's held-out sessions and the training partners."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []
        self.rewards: list[tuple[list[float], list[float]]] = []

    def add(self, sessions: int, partner: dict[str, Any], old: dict[str, Any]) -> None:
        self.rows.append({"sessions": sessions, "partner": _stats(partner),
                          "training_partners": _stats(old)})
        self.rewards.append((partner["rewards"], old["rewards"]))

    def summary(self, points: Sequence[int]) -> dict[str, Any]:
        """The curve at ``points``, the gain on the partner and the forgetting (paired)."""
        from hrc_sim.envs.evaluation import paired_margin

        (p0, o0), (pk, ok) = self.rewards[0], self.rewards[-1]
        drop = paired_margin(o0, ok)
        return {"curve": [r for r in self.rows if r["sessions"] in set(points)],
                "every_session": [{"sessions": r["sessions"],
                                   "partner_s": r["partner"]["mean_reward_s"],
                                   "training_partners_s": r["training_partners"]["mean_reward_s"]}
                                  for r in self.rows],
                "gain_s": paired_margin(pk, p0),
                "forgetting_s": drop}


def mixed_steps(seen: Split, old: Split, share: float) -> tuple[list[int], list[int]]:
    """(copies of each seen episode, of each old one) so the seen ones make ``share`` of the
    steps: every seen episode repeated ``round(share / (1 - share) * old steps / seen steps)``
    times (at least once); the old ones once."""
    n_seen = sum(len(e.t_b) for e in seen.eps)
    n_old = sum(len(e.t_b) for e in old.eps)
    if share >= 1 or n_old == 0:
        return [1] * len(seen), [0] * len(old)
    copies = max(1, round(share / (1 - share) * n_old / max(n_seen, 1)))
    return [copies] * len(seen), [1] * len(old)


OLD_SOURCE = 1
"""The replay ``source`` of the training partners' episodes (the partner's are 0), so that an
update can tell them apart in a minibatch (``distill``)."""


def fill_replay(replay: Any, split: Split, copies: Sequence[int], source: int = 0) -> None:
    """Add whole episodes (wait to the event) with their reward tables, ``copies`` times each,
    stored with ``source``."""
    for lat, ep, c in zip(split.lat, split.eps, copies, strict=True):
        d = ep.n_decisions
        actions, rewards = np.zeros(d, dtype=np.int64), np.zeros(d, dtype=np.float32)
        rewards[-1] = ep.rewards[-1, 0]
        for _ in range(c):
            replay.add_episode(lat, ep.bt, actions, rewards, table=ep.rewards, at_event=True,
                               source=source)


def _concat(parts: Sequence[Split]) -> Split:
    return Split([e for p in parts for e in p.eps], [x for p in parts for x in p.lat])


def regularised_update(agent: Any, anchor: float = 0.0, distill: float = 0.0) -> Any:
    """An update step for :func:`agents.fit_iteration`: the agent's eq. 2 loss plus

    - ``anchor`` times the squared L2 distance of its online parameters from their values now,
    - ``distill`` times the mean squared difference between its online Q-values and those of a
      frozen copy of its online net as it is now, over every action of the minibatch's training
      partners' steps (source :data:`OLD_SOURCE`),

    "now" being the unadapted run when called before adapting; returns the eq. 2 loss before
    the step."""
    import torch

    params = list(agent.online.parameters())
    ref = [p.detach().clone() for p in params] if anchor > 0 else []
    frozen = copy.deepcopy(agent.online).eval() if distill > 0 else None
    if frozen is not None:
        for p in frozen.parameters():
            p.requires_grad_(False)

    def step(batch: Any) -> float:
        loss, q = agent.loss_and_q(batch)
        total = loss
        if ref:
            total = total + anchor * sum(((p - r) ** 2).sum()
                                         for p, r in zip(params, ref, strict=True))
        if frozen is not None:  # adaptation's replay has tables: action_mask is set
            batch = batch.to(agent.device)
            m = batch.action_mask * (batch.sources == OLD_SOURCE).to(q.dtype)[:, None, None]
            if float(m.sum()) > 0:
                with torch.no_grad():
                    q0, _ = frozen(batch.obs)
                total = total + distill * (((q - q0) ** 2) * m).sum() / m.sum()
        agent.optimizer.zero_grad(set_to_none=True)
        total.backward()
        if agent.cfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(params, agent.cfg.grad_clip)
        agent.optimizer.step()
        agent.n_updates += 1
        return float(loss.item())

    return step


def interpolate_weights(agent: Any, start: dict[str, Any], end: dict[str, Any],
                        fraction: float) -> None:
    """Set ``agent``'s online and target networks to ``start + fraction * (end - start)``
    (state dicts of :meth:`DRQNAgent.state_dict`); the optimiser, update count and RNG are
    left as they are (the session's updates did happen; only how far the weights move is cut)."""
    for net in ("online", "target"):
        a, b = start[net], end[net]
        getattr(agent, net).load_state_dict(
            {k: a[k] + fraction * (b[k] - a[k]) if a[k].is_floating_point() else b[k]
             for k in a})
    agent.reset()


def _guarded_fraction(agent: Any, kept: dict[str, Any], within: Any, mode: str) -> float:
    """After a session that failed the guard: undo it (``undo``) or step back to the largest
    :data:`GUARD_FRACTIONS` that is ``within`` the guard (``scale``); the fraction kept."""
    if mode == "scale":
        end = copy.deepcopy(agent.state_dict())
        for fraction in GUARD_FRACTIONS:
            interpolate_weights(agent, kept, end, fraction)
            if within():
                return fraction
    agent.load_state_dict(kept)  # the session's updates undone
    return 0.0


def _guard_split(old: Split, n: int) -> tuple[Split, Split]:
    """(the training partners' episodes replayed, those the guard scores): with ``n`` > 0 the
    last ``n`` of ``old`` are kept out of the replay for the guard; 0: the guard scores the
    replayed ones."""
    if n <= 0:
        return old, old
    cut = max(len(old) - n, 0)
    return Split(old.eps[:cut], old.lat[:cut]), Split(old.eps[cut:], old.lat[cut:])


def adapt_rl(agent: Any, data: PartnerData, st: AdaptSettings) -> dict[str, Any]:
    """Adapt ``agent`` (a run's DRQN, updated in place) to the partner; see the module docs."""
    from hrc_sim.agents import EpisodeReplay, fit_iteration

    agent.cfg.all_actions = True  # the sessions' tables are known (docs/design.md §14)
    for group in agent.optimizer.param_groups:
        group["lr"] = st.lr
    rng = np.random.default_rng(st.seed)
    curve = Curve()

    def score() -> None:
        curve.add(len(curve.rows), score_choices(data.eval.eps, choices_rl(agent, data.eval)),
                  score_choices(data.old_eval.eps, choices_rl(agent, data.old_eval)))

    old_replay, guard_set = _guard_split(data.old_replay, st.guard_episodes)

    def guard_score() -> float:
        return score_choices(guard_set.eps, choices_rl(agent, guard_set))["mean_reward_s"]

    score()
    update = (regularised_update(agent, st.anchor, st.distill)
              if st.anchor > 0 or st.distill > 0 else None)
    guarded = st.guard > 0 and len(guard_set) > 0
    guard_ref = guard_score() if guarded else 0.0
    undone: list[int] = []
    fractions: list[float] = []

    def within() -> bool:
        return guard_ref - guard_score() <= st.guard

    t0 = time.perf_counter()
    bar = progress_bar(st.sessions, f"adapting to {data.partner}", unit="session", delay=0.0)
    for k in range(1, st.sessions + 1):
        seen = _concat(data.adapt[:k])
        seen_copies, old_copies = mixed_steps(seen, old_replay, st.share(k))
        replay = EpisodeReplay(agent.cfg.latent_dim, agent.cfg.bt_dim)
        fill_replay(replay, seen, seen_copies)
        fill_replay(replay, old_replay, old_copies, source=OLD_SOURCE)
        kept = copy.deepcopy(agent.state_dict()) if guarded else None
        fit_iteration(agent, replay, updates=st.updates, batch_size=st.batch_size, rng=rng,
                      sync_every=st.target_sync, update=update)
        fraction = 1.0
        if kept is not None and not within():
            fraction = _guarded_fraction(agent, kept, within, st.guard_mode)
        if fraction == 0.0:
            undone.append(k)
        fractions.append(fraction)
        score()
        bar.update(1)
    bar.close()
    return {**curve.summary(st.points()), "update_s": time.perf_counter() - t0,
            "undone_sessions": undone, "guard_fractions": fractions}


def _labelled(split: Split, copies: Sequence[int], n_heads: int, seed: int) -> Any:
    from hrc_sim.agents import LabelledEpisodes
    from hrc_sim.work.task import correct_action

    data = None
    for lat, ep, c in zip(split.lat, split.eps, copies, strict=True):
        if data is None:
            data = LabelledEpisodes(lat.shape[1], ep.bt.shape[1], n_heads,
                                    np.random.default_rng(seed))
        for _ in range(c):
            data.add_episode(lat, ep.bt, correct_action(ep.kind, ep.truth))
    return data


def choices_supervised(saved: Any, split: Split, seed: int) -> list[tuple[int, int]]:
    """The (decision, action) of a saved baseline at its threshold on each episode."""
    from hrc_sim.app.baselines import predict_episodes, threshold_choice

    pred = predict_episodes(saved.net, split.lat, [e.bt for e in split.eps], saved.n_samples,
                            saved.measure, seed)
    return [threshold_choice(p, u, saved.threshold)
            for p, u in zip(pred.probs, pred.uncertainty, strict=True)]


def adapt_supervised(saved: Any, data: PartnerData, st: AdaptSettings) -> dict[str, Any]:
    """Fine-tune a saved baseline (:class:`hrc_sim.app.supervised_run.SavedBaseline`, in
    place) on the partner's labelled sessions with the same mix and budget as :func:`adapt_rl`."""
    from hrc_sim.agents import fit_classifier

    curve = Curve()

    def score() -> None:
        curve.add(len(curve.rows),
                  score_choices(data.eval.eps, choices_supervised(saved, data.eval, st.seed)),
                  score_choices(data.old_eval.eps,
                                choices_supervised(saved, data.old_eval, st.seed)))

    score()
    t0 = time.perf_counter()
    bar = progress_bar(st.sessions, f"adapting to {data.partner}", unit="session", delay=0.0)
    for k in range(1, st.sessions + 1):
        seen = _concat(data.adapt[:k])
        seen_copies, old_copies = mixed_steps(seen, data.old_replay, st.share(k))
        both = _concat([seen, data.old_replay])
        labelled = _labelled(both, [*seen_copies, *old_copies], saved.net.cfg.n_heads,
                             st.seed + k)
        fit_classifier(saved.net, labelled, updates=st.updates, batch_size=st.batch_size,
                       lr=st.lr, seed=st.seed + k)
        score()
        bar.update(1)
    bar.close()
    return {**curve.summary(st.points()), "update_s": time.perf_counter() - t0}


def train_specialist(agent_cfg: Any, data: PartnerData, st: AdaptSettings) -> dict[str, Any]:
    """A fresh DRQN (config ``agent_cfg``) trained from scratch on the partner's adaptation
    sessions only; its greedy score on the partner's held-out sessions."""
    from hrc_sim.agents import DRQNAgent, EpisodeReplay, fit_iteration

    t0 = time.perf_counter()
    agent = DRQNAgent(type(agent_cfg)(**{**asdict(agent_cfg), "all_actions": True}),
                      seed=st.seed)
    replay = EpisodeReplay(agent_cfg.latent_dim, agent_cfg.bt_dim)
    seen = _concat(data.adapt[:st.sessions])
    fill_replay(replay, seen, [1] * len(seen))
    rng = np.random.default_rng(st.seed)
    chunk = 50
    for start in range(0, st.specialist_updates, chunk):
        frac = start / max(st.specialist_updates, 1)
        for group in agent.optimizer.param_groups:  # the trainer's: flat, then down to lr/10
            group["lr"] = agent_cfg.lr * 0.1 ** max(0.0, 2 * frac - 1)
        fit_iteration(agent, replay, updates=min(chunk, st.specialist_updates - start),
                      batch_size=st.batch_size, rng=rng, sync_every=st.target_sync)
    scored = score_choices(data.eval.eps, choices_rl(agent, data.eval))
    return {**_stats(scored), "wall_s": time.perf_counter() - t0, "rewards": scored["rewards"]}

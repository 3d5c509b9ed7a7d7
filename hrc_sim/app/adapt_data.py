"""The data of one adaptation: a partner's sessions and a sample of the training partners'
episodes, encoded once by the run's VAE (:class:`hrc_sim.app.adaptation.PartnerData`).

Which partners a run can adapt to: its test partners (``p6``, ``p7`` of the default data set,
or the test split of its ``--data`` folder) and, for a run on the default data set, the novel
partners ``p8``..``p11`` (:data:`hrc_sim.human.mocap.partners.NOVEL_PARTNERS`, split "novel"). A
training partner is refused (the run has seen it).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from hrc_sim.app.adaptation import AdaptSettings, PartnerData, Split


def _env(kw: dict[str, Any], split: str, partner: str | None = None) -> Any:
    from hrc_sim.envs.data import load_sessions
    from hrc_sim.envs.packaging import PackagingEnv

    sessions = load_sessions(data=kw["data"], split=split, sessions=kw["sessions"],
                             seed=kw["seed"], motion=kw["motion"])
    if partner is not None:
        sessions = sorted((s for s in sessions if s.partner == partner), key=lambda s: s.name)
    return PackagingEnv(reward=kw["reward"], durations=kw["durations"], session_list=sessions)


def partner_split(kw: dict[str, Any], partner: str) -> str:
    """The split that holds ``partner`` for a run with env arguments ``kw``.

    Raises:
        ValueError: one line: a training partner, or an unknown one (naming the known ones).
    """
    from hrc_sim.envs.data import load_sessions
    from hrc_sim.human.mocap.partners import NOVEL_DESCRIPTIONS, partners_for_split

    if kw["data"] is None:
        test, novel = partners_for_split("test"), tuple(NOVEL_DESCRIPTIONS)
        train = partners_for_split("train")
    else:
        test = tuple(sorted({s.partner for s in load_sessions(kw["data"], "test")}))
        train = tuple(sorted({s.partner for s in load_sessions(kw["data"], "train")}))
        novel = ()
    if partner in test:
        return "test"
    if partner in novel:
        return "novel"
    if partner in train:
        raise ValueError(f"partner {partner!r} is a training partner of this run; adapt to a "
                         f"test or novel partner: {', '.join(test + novel)}")
    raise ValueError(f"unknown partner {partner!r}; this run can adapt to "
                     f"{', '.join(test + novel)}")


def _encode(vae: Any, env: Any, eps: list) -> list[np.ndarray]:
    from hrc_sim.app.pipeline import encode_episodes, episode_windows

    return encode_episodes(vae, episode_windows(env, eps)) if eps else []


def prepare_old(run: Path, st: AdaptSettings, vae: Any = None) -> tuple[Split, Split]:
    """Two disjoint seeded samples of the training partners' episodes, encoded by the run's
    VAE: (``st.old_episodes`` to replay, ``st.old_eval_episodes`` to score forgetting on; fewer
    where the training split has fewer episodes)."""
    from hrc_sim.app.run import env_kwargs, load_run_config, load_run_vae

    vae = load_run_vae(run) if vae is None else vae
    train_env = _env(env_kwargs(load_run_config(run)), "train")
    # one seeded order of the episodes: the forgetting score takes its head, the replay the
    # next ones, so the scored episodes stay the same whatever --old-episodes is
    pick = np.random.default_rng(st.seed + 7).permutation(len(train_env.episodes))
    n_old_eval = min(st.old_eval_episodes, len(pick))
    old_eval = [train_env.episodes[i] for i in pick[:n_old_eval]]
    old_replay = [train_env.episodes[i] for i in pick[n_old_eval:n_old_eval + st.old_episodes]]
    return (Split(old_replay, _encode(vae, train_env, old_replay)),
            Split(old_eval, _encode(vae, train_env, old_eval)))


def prepare_partner(run: Path, partner: str, st: AdaptSettings,
                    old: tuple[Split, Split] | None = None) -> PartnerData:
    """The partner's first ``st.sessions`` sessions (to adapt on, in order) and last
    ``st.eval_sessions`` (to score on), encoded by the run's VAE, with the training partners'
    samples of :func:`prepare_old` (``old``: made already, for several partners of one run).

    Raises:
        ValueError: one line: unknown or training partner, or too few sessions.
    """
    from hrc_sim.app.run import env_kwargs, load_run_config, load_run_vae

    t0 = time.perf_counter()
    kw = env_kwargs(load_run_config(run))
    split = partner_split(kw, partner)
    env = _env(kw, split, partner)
    n = len(env.sessions)
    n_eval = st.eval_sessions
    if n < st.sessions + n_eval:
        raise ValueError(f"partner {partner!r} has {n} sessions: --sessions {st.sessions} leaves "
                         f"fewer than the {n_eval} kept for scoring (at most "
                         f"--sessions {max(n - n_eval, 0)})")
    vae = load_run_vae(run)
    by_session: dict[int, list] = {}
    for ep in env.episodes:
        by_session.setdefault(ep.session, []).append(ep)
    adapt = []
    for s in range(st.sessions):
        eps = by_session.get(s, [])
        adapt.append(Split(eps, _encode(vae, env, eps)))
    eval_eps = [e for s in range(n - n_eval, n) for e in by_session.get(s, [])]
    old_replay, old_eval = prepare_old(run, st, vae) if old is None else old
    return PartnerData(partner, split, adapt, Split(eval_eps, _encode(vae, env, eval_eps)),
                       old_replay, old_eval, n, time.perf_counter() - t0)

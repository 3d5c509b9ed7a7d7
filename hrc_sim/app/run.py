"""The run folder of ``python -m hrc_sim.train`` (docs/design.md §14), owned here: its file names,
its checkpoint kind, reading its config, and rebuilding its envs, VAE and agent. Every command
that reads a run (evaluate, render, baselines, sweep, the benchmarks) goes through this module,
so a run is read one way.
"""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path
from typing import Any

from hrc_sim.app.config import (
    RESUME_IGNORED,
    TrainConfig,
    config_from_json,
    config_json,
    with_added_settings,
)
from hrc_sim.util.atomic import clear_stale

RUN_KIND = "TrainRun"
"""The ``kind`` of a training run's checkpoint (agents.checkpoint refuses another kind)."""
CONFIG = "config.json"
METRICS = "metrics.json"
VAE = "vae.pt"
CHECKPOINT = "checkpoint.pt"
CURVE = "learning_curve.png"
TENSORBOARD = "tensorboard"
BASELINES = "baselines.json"
BASELINES_E2E = "baselines_e2e.json"
"""The supervised baselines trained end to end (encoder too), beside the frozen-latent ones."""


def run_folder(path: Path) -> Path:
    """The run folder named by ``path``: the folder itself, or the folder of a file in it.

    Raises:
        ValueError: ``path`` does not exist (one line naming it, not its parent folder).
    """
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such run folder or checkpoint")
    return path if path.is_dir() else path.parent


def run_digest(run: Path) -> str:
    """A digest of what the run's training wrote about itself (its ``config.json`` and
    ``metrics.json``, where present): results measured on a run keep it, so that a run
    trained again into the same folder is measured again, not looked up."""
    digest = hashlib.blake2b(digest_size=8)
    for name in (CONFIG, METRICS):
        path = Path(run) / name
        digest.update(name.encode() + (path.read_bytes() if path.is_file() else b"-"))
    return digest.hexdigest()


def is_trained(run: Path) -> bool:
    """The folder holds a trained learner (its checkpoint and its VAE)."""
    return (Path(run) / CHECKPOINT).is_file() and (Path(run) / VAE).is_file()


def require_trained(run: Path, error: type[ValueError] = ValueError) -> Path:
    """``run`` if it holds a trained learner, else ``error`` with one line naming the folder."""
    if not is_trained(run):
        raise error(f"{run}: not a training run (needs {CHECKPOINT} and {VAE})")
    return Path(run)


def require_finished(run: Path, allow_unfinished: bool = False,
                     error: type[ValueError] = ValueError) -> Path:
    """``run`` if it holds the config (valid), VAE and checkpoint of a run whose training
    finished (:func:`require_complete`), else ``error`` with one line naming the folder."""
    for name in (CONFIG, VAE, CHECKPOINT):
        if not (Path(run) / name).is_file():
            raise error(f"{run}: not a finished training run (no {name})")
    load_run_config(run)
    return require_complete(run, allow_unfinished, error)


def require_complete(run: Path, allow_unfinished: bool = False,
                     error: type[ValueError] = ValueError) -> Path:
    """``run`` unless its training did not finish: no ``metrics.json``, which ``train`` removes
    when it (re)starts and writes last. An interrupted run keeps a checkpoint.pt and vae.pt
    that load like a finished run's, so the commands that read a run refuse it, in one line
    naming the command that finishes it, unless ``allow_unfinished``."""
    if not allow_unfinished and not (Path(run) / METRICS).is_file():
        raise error(f"{run}: an unfinished training run (no {METRICS}: interrupted or still "
                    f"training); finish it with python -m hrc_sim.train --resume --out {run}, "
                    "or pass --allow-unfinished")
    return Path(run)


def load_run_config(run: Path) -> dict[str, Any]:
    """A run folder's ``config.json``, checked to hold exactly the :class:`TrainConfig` fields
    (settings added later, :data:`~hrc_sim.app.config.ADDED_LATER`, filled in when absent).

    Raises:
        ValueError: one line naming the file: unreadable, not JSON, or a missing or unknown key.
    """
    path = Path(run) / CONFIG
    try:
        saved = json.loads(path.read_text())
    except OSError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg}); "
                         "a damaged run folder") from None
    if not isinstance(saved, dict):
        raise ValueError(f"{path}: must hold a JSON object of training settings")
    saved = with_added_settings(saved)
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

    ``--iterations`` may be raised on resume, to train longer: the remaining iterations follow
    the epsilon and learning-rate schedules of the new count.

    Raises:
        ValueError: nothing to resume, a run already there without ``--resume``, or ``--resume``
            with settings that differ from the saved ones (fewer iterations too).
    """
    out = cfg.out
    ckpt = out / CHECKPOINT
    if not cfg.resume:
        if ckpt.exists():
            raise ValueError(f"{out}: already holds a run; pass --resume or choose another --out")
        return False
    if out.is_dir():
        clear_stale(out)  # what a killed run was writing when it died
    if not (out / CONFIG).is_file():
        if ckpt.exists():
            raise ValueError(f"{out / CONFIG}: missing beside the checkpoint")
        if not out.is_dir():
            raise ValueError(f"{ckpt}: nothing to resume (no checkpoint)")
        return False  # stopped before config.json was written: nothing was done yet
    saved = load_run_config(out)
    mine = config_json(cfg)
    differ = [k for k in saved if k not in RESUME_IGNORED and saved[k] != mine.get(k)
              and not (k == "iterations" and mine[k] > saved[k])]
    if differ:
        what = ", ".join(f"{k} (saved {saved[k]}, given {mine.get(k)})" for k in differ)
        raise ValueError(f"{out / CONFIG}: --resume with different settings: {what}; leave "
                         "them out to resume with the saved ones (only --iterations may be "
                         "raised)")
    return ckpt.is_file()


def config_env_kwargs(cfg: TrainConfig) -> dict[str, Any]:
    """The :class:`envs.packaging.PackagingEnv` arguments of a run's data and reward."""
    return dict(reward=cfg.reward, data=str(cfg.data) if cfg.data else None,
                sessions=cfg.sessions, seed=cfg.data_seed,
                durations=str(cfg.durations) if cfg.durations else None, motion=cfg.motion)


def env_kwargs(rc: dict[str, Any]) -> dict[str, Any]:
    """:func:`config_env_kwargs` of a saved config (``rc``: a :func:`load_run_config` or
    :func:`~hrc_sim.app.config.config_json` dict; a run from before motion styles reads v1)."""
    return config_env_kwargs(config_from_json(with_added_settings(rc)))


def config_envs(cfg: TrainConfig, test_forecast: bool = True) -> tuple[Any, Any]:
    """(train env, test env) of a run's settings; ``test_forecast=False``: the test episodes
    without their contact forecast (``PackagingEnv``'s ``forecast``). Both splits' new frames
    are parsed in one fill, and their new rewards built in one (one start of the workers each,
    not one per split)."""
    from hrc_sim.envs.data import load_splits
    from hrc_sim.envs.episodes import fill_session_rewards
    from hrc_sim.envs.packaging import PackagingEnv, reward_model

    kw = config_env_kwargs(cfg)
    train, test = load_splits(("train", "test"), kw["data"], kw["sessions"], kw["seed"],
                              kw["motion"])
    reward = reward_model(kw["reward"], kw["durations"])
    fill_session_rewards(reward, train + test,
                         forecast=[False] * len(train) + [test_forecast] * len(test))
    return (PackagingEnv(reward=reward, session_list=train, forecast=False),
            PackagingEnv(reward=reward, session_list=test, forecast=test_forecast))


@functools.lru_cache(maxsize=8)
def reward_fingerprint(reward: str, durations: str | None = None) -> str | None:
    """The rules of reward model ``reward`` on ``durations`` as its cache key has them (None
    for a model whose rewards do not depend on the session: its name and durations say it)."""
    from hrc_sim.envs.packaging import reward_model

    return getattr(reward_model(reward, durations), "fingerprint", None)


def stale_rewards(run: Path) -> str | None:
    """Why a finished run's rewards are not the ones its reward model gives now (its
    ``metrics.json`` keeps the model's :func:`reward_fingerprint`; a run without one predates
    it), or None where they are: such a run is not one of the current settings."""
    saved = json.loads((run / METRICS).read_text()).get("reward_fingerprint")
    kw = env_kwargs(load_run_config(run))
    now = reward_fingerprint(kw["reward"], kw["durations"])
    if saved == now:
        return None
    return (f"{run}: trained on other rewards than the {kw['reward']} model gives now (its "
            f"rules {saved or 'unrecorded'}, now {now}); move the run away or train it again")


def run_envs(rc: dict[str, Any]) -> tuple[Any, Any]:
    """(train env, test env) of a saved config (see :func:`env_kwargs`)."""
    return config_envs(config_from_json(with_added_settings(rc)))


def load_run_vae(run: Path, fine_tuned: bool = True) -> Any:
    """The VAE whose latents the run's learner reads: for an ``--end-to-end`` run the one
    fine-tuned with it (saved in its checkpoint), else (or with ``fine_tuned=False``) the
    pretrained ``vae.pt``."""
    from hrc_sim.agents import load_vae

    if fine_tuned and (Path(run) / CONFIG).is_file() and load_run_config(run)["end_to_end"]:
        from hrc_sim.agents import BetaVAE
        from hrc_sim.agents.aux_vae import AuxBetaVAE

        ckpt = Path(run) / CHECKPOINT
        saved = load_run_checkpoint(ckpt).get("encoder")
        if saved is None:
            raise ValueError(f"{ckpt}: an --end-to-end run's checkpoint without its encoder")
        cls = AuxBetaVAE if saved["vae"].get("kind") == AuxBetaVAE.kind else BetaVAE
        return cls.from_checkpoint(saved["vae"], str(ckpt))
    return load_vae(str(Path(run) / VAE))


def load_run_checkpoint(path: Path) -> dict[str, Any]:
    """A training checkpoint (``run/checkpoint.pt`` or another file of kind ``TrainRun``)."""
    from hrc_sim.agents import load_checkpoint

    return load_checkpoint(path, RUN_KIND)


def load_run_agent(run: Path) -> Any:
    """The run's trained DRQN agent, from its checkpoint."""
    from hrc_sim.agents import DRQNAgent

    ckpt = Path(run) / CHECKPOINT
    return DRQNAgent.from_state_dict(load_run_checkpoint(ckpt)["agent"], str(ckpt))


def save_run_checkpoint(state: dict[str, Any], run: Path) -> None:
    """Write the run's checkpoint atomically, tagged with :data:`RUN_KIND`."""
    from hrc_sim import agents

    agents.save_checkpoint({"kind": RUN_KIND, **state}, Path(run) / CHECKPOINT)

"""A trained supervised baseline saved in its run folder: ``RUN/supervised_<method>.pt``.

``python -m hrc_sim.baselines RUN`` trains the classifiers of paper §4.3 on the run's frozen VAE
latents; it saves each one here with what makes it a policy: the threshold chosen on the test
partners (as the paper does), the uncertainty measure and the MC sample count. The file is of
kind ``"SupervisedBaseline"`` (:func:`agents.load_checkpoint` refuses another kind), written
atomically. ``python -m hrc_sim.adapt --method supervised`` reads it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

SUPERVISED_KIND = "SupervisedBaseline"
"""The ``kind`` of a saved baseline's checkpoint."""


def supervised_path(run: Path, method: str) -> Path:
    """``RUN/supervised_<method>.pt``."""
    return Path(run) / f"supervised_{method}.pt"


@dataclass
class SavedBaseline:
    """A saved classifier and the settings that make it a policy."""

    net: Any
    method: str
    threshold: float
    measure: str
    n_samples: int
    dropout: float


def save_supervised(run: Path, method: str, net: Any, threshold: float, measure: str,
                    n_samples: int) -> Path:
    """Write the classifier ``net`` (an :class:`agents.SupervisedPolicyNet`) and its policy
    settings atomically to :func:`supervised_path`; returns the path."""
    from hrc_sim.agents import save_checkpoint

    path = supervised_path(run, method)
    save_checkpoint({"kind": SUPERVISED_KIND, "method": method, "threshold": float(threshold),
                     "measure": measure, "n_samples": int(n_samples), "net": net.checkpoint()},
                    path)
    return path


def load_supervised(run: Path, method: str) -> SavedBaseline:
    """The saved baseline ``method`` of ``run``.

    Raises:
        ValueError: one line: no such file (and the command that makes it), or a file of
            another kind or shape.
    """
    path = supervised_path(run, method)
    if not path.is_file():
        raise ValueError(f"{path}: no saved {method} baseline; make it with "
                         f"python -m hrc_sim.baselines {run} --methods {method} --checkpoints-only")
    return saved_baseline(path)


def saved_baseline(path: Path, ck: dict[str, Any] | None = None) -> SavedBaseline:
    """The baseline saved in ``path`` (``ck``: its checkpoint dict, already read).

    Raises:
        ValueError: one line naming the file: unreadable, or of another kind or shape.
    """
    from hrc_sim.agents import ClassifierConfig, SupervisedPolicyNet, load_checkpoint
    from hrc_sim.agents.errors import CheckpointError

    ck = load_checkpoint(path, SUPERVISED_KIND) if ck is None else ck
    try:
        cfg = ClassifierConfig(**ck["net"]["config"])
        net = SupervisedPolicyNet(cfg)
        net.load_state_dict(ck["net"]["state"])
        saved = SavedBaseline(net, str(ck["method"]), float(ck["threshold"]),
                              str(ck["measure"]), int(ck["n_samples"]), float(cfg.dropout))
    except (KeyError, TypeError, RuntimeError, ValueError) as exc:
        raise CheckpointError(f"{path}: not a {SUPERVISED_KIND} checkpoint "
                              f"({str(exc).splitlines()[0][:120]})") from None
    net.eval()
    return saved

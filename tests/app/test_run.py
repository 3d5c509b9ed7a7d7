"""hrc_sim.app.run: what a run folder holds, and a digest of the training that made it."""

from __future__ import annotations

import json
from pathlib import Path

from hrc_sim.app.run import CONFIG, METRICS, run_digest


def _run(folder: Path, config: dict, metrics: dict | None) -> Path:
    folder.mkdir()
    (folder / CONFIG).write_text(json.dumps(config))
    if metrics is not None:
        (folder / METRICS).write_text(json.dumps(metrics))
    return folder


def test_run_digest_follows_the_training_not_the_folder(tmp_path: Path) -> None:
    a = _run(tmp_path / "a", {"seed": 0, "latent_dim": 16}, {"heldout": 2.85})
    b = _run(tmp_path / "b", {"seed": 0, "latent_dim": 16}, {"heldout": 2.85})
    assert run_digest(a) == run_digest(b)  # the same training in another folder
    first = run_digest(a)
    (a / CONFIG).write_text(json.dumps({"seed": 0, "latent_dim": 32}))  # trained again
    assert run_digest(a) != first
    (b / METRICS).write_text(json.dumps({"heldout": 2.00}))
    assert run_digest(b) != first
    c = _run(tmp_path / "c", {"seed": 0, "latent_dim": 16}, None)  # unfinished: no metrics
    assert run_digest(c) != first and len(run_digest(c)) == 16

"""hrc_sim.app.run: what a run folder holds, and a digest of the training that made it."""

from __future__ import annotations

import json
from pathlib import Path

from hrc_sim.app.run import CONFIG, METRICS, reward_fingerprint, run_digest, stale_rewards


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


def test_a_run_on_rewards_its_model_no_longer_gives_is_stale(tmp_path: Path) -> None:
    from dataclasses import replace

    from hrc_sim.app.config import TrainConfig, config_json

    now = reward_fingerprint("timing")
    assert now is not None and reward_fingerprint("fixed") is None
    timing = config_json(replace(TrainConfig(), reward="timing"))
    fresh = _run(tmp_path / "fresh", timing, {"reward_fingerprint": now})
    assert stale_rewards(fresh) is None
    old = _run(tmp_path / "old", timing, {"reward_fingerprint": "0" * 32})
    why = stale_rewards(old)
    assert why is not None and why.startswith(f"{old}: trained on other rewards than the timing")
    assert "0" * 32 in why and now in why
    unrecorded = _run(tmp_path / "unrecorded", timing, {})  # a run from before the record
    assert "rules unrecorded" in stale_rewards(unrecorded)
    fixed = _run(tmp_path / "fixed", config_json(replace(TrainConfig(), reward="fixed")), {})
    assert stale_rewards(fixed) is None  # the table's rewards do not change under a run


def test_resuming_clears_what_a_killed_run_was_writing(tmp_path: Path) -> None:
    from dataclasses import replace

    from hrc_sim.app.config import TrainConfig, config_json
    from hrc_sim.app.run import resume_state

    cfg = replace(TrainConfig(), out=tmp_path / "run", resume=True)
    _run(cfg.out, config_json(cfg), None)
    (cfg.out / ".checkpoint.pt.k1ll3d.tmp").write_bytes(b"half a checkpoint")
    assert resume_state(cfg) is False  # no checkpoint yet: the run starts over
    assert sorted(p.name for p in cfg.out.iterdir()) == [CONFIG]

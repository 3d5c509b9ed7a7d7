"""The novel partners (split "novel"): outside the training range, generated *in addition*.

The default data set's bytes are pinned in test_data_bytes.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrc_sim.envs.data import DataError, load_sessions, split_partners
from hrc_sim.human.mocap.dataset import NOVEL_SEED, dataset_key, novel_config
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_session, write_session
from hrc_sim.human.mocap.partners import (
    NOVEL_DESCRIPTIONS,
    NOVEL_PARTNERS,
    PARTNERS,
    partner,
    partners_for_split,
)
from hrc_sim.human.mocap.styles import DEFAULT_MOTION


def test_novel_partners_lie_outside_the_training_range() -> None:
    train = [partner(p) for p in partners_for_split("train")]
    ids = [p.pid for p in NOVEL_PARTNERS]
    assert ids == list(partners_for_split("novel")) == sorted(NOVEL_DESCRIPTIONS, key=ids.index)
    assert not set(ids) & {p.pid for p in PARTNERS}
    assert all(len(NOVEL_DESCRIPTIONS[i].splitlines()) == 1 for i in ids)
    late, fast, mirror, hesitant = NOVEL_PARTNERS

    def top(attr: str) -> float:
        return max(getattr(p, attr) for p in train)

    def bottom(attr: str) -> float:
        return min(getattr(p, attr) for p in train)

    assert late.divergence > top("divergence") + 0.15
    assert fast.speed > top("speed") and fast.reach_time < bottom("reach_time") - 0.2
    assert fast.pause < bottom("pause")
    assert mirror.mirrored and not any(p.mirrored for p in PARTNERS)
    assert hesitant.hesitation > 2 * top("hesitation") and hesitant.pause > top("pause")


def _storage_stance(session) -> tuple[float, float]:
    """(pelvis y off the storage middle when the first box leaves its place, the side of the
    chosen box: +1 or -1)."""
    from hrc_sim.cell.layout import DEFAULT_LAYOUT as lay

    ph = session.annotation["phases"][0]
    k = ph["truth"]["box_type"]
    y_mid = 0.5 * (lay.storage_position(1)[1] + lay.storage_position(2)[1])
    side = np.sign(lay.storage_position(k)[1] - y_mid)
    pos, _ = session.objects["box0"]
    moved = np.flatnonzero(np.linalg.norm(pos - pos[0], axis=1) > 0.02)
    return float(session.clip.root_pos[moved[0], 1] - y_mid), float(side)


def test_mirrored_partner_stands_on_the_other_side() -> None:
    """At the storage, every training partner stands toward the box it takes; p10 away from it."""
    cfg = novel_config()
    mirror = [_storage_stance(generate_session(i, NOVEL_SEED, cfg)) for i in (2, 6, 10)]
    usual = [_storage_stance(generate_session(i, 0)) for i in (0, 1, 2)]
    assert all(dy * side < -0.05 for dy, side in mirror), mirror
    assert all(dy * side > 0.05 for dy, side in usual), usual


def test_novel_split(monkeypatch: pytest.MonkeyPatch) -> None:
    assert novel_config().partners == ("p8", "p9", "p10", "p11")
    assert dataset_key(100, NOVEL_SEED, novel_config()) != dataset_key(200, 0, GeneratorConfig())
    assert split_partners(["p0", "p6", "p9"], "novel") == {"p9"}
    assert split_partners(["p0", "p6", "p9"], "test") == {"p6"}
    with pytest.raises(DataError, match="unknown split 'new'"):
        load_sessions(split="new")


def test_the_novel_set_follows_the_motion_style(monkeypatch: pytest.MonkeyPatch,
                                                tmp_path: Path) -> None:
    """A v1 run's novel partners are generated in v1 (their own cache key), not in the
    default style: ``load_sessions(split="novel", motion=...)`` asks for that style."""
    import hrc_sim.human.mocap.dataset as dataset

    assert novel_config("v1").motion == "v1" and novel_config().motion == DEFAULT_MOTION
    assert (dataset_key(100, NOVEL_SEED, novel_config("v1"))
            != dataset_key(100, NOVEL_SEED, novel_config("v2")))
    asked = []

    def fake(cache_dir=None, workers=None, motion="?"):
        asked.append(motion)
        raise DataError(f"{tmp_path}: stop here")

    monkeypatch.setattr(dataset, "novel_dataset", fake)
    for motion in ("v1", "v2"):
        with pytest.raises(DataError, match="stop here"):
            load_sessions(split="novel", motion=motion)
    assert asked == ["v1", "v2"]


def test_novel_sessions_load(tmp_path: Path) -> None:
    """A folder of novel partners' sessions: only they are in the novel split."""
    cfg = novel_config()
    for i in range(2):
        write_session(generate_session(i, NOVEL_SEED, cfg), tmp_path, i)
    write_session(generate_session(6, 0), tmp_path, 6)
    got = load_sessions(data=tmp_path, split="novel")
    assert sorted(s.partner for s in got) == ["p8", "p9"]
    with pytest.raises(DataError, match="no session of the 'novel' split"):
        load_sessions(data=_only(tmp_path, "session_0006"), split="novel")


def _only(folder: Path, stem: str) -> Path:
    out = folder / "only"
    out.mkdir()
    for suffix in (".bvh", ".json"):
        (out / f"{stem}{suffix}").write_bytes((folder / f"{stem}{suffix}").read_bytes())
    return out

"""Every kind of output, failing halfway (the serializer raises, or the disk is full): the old
file stays intact and no temporary file is left behind; a finished write has the usual mode."""

from __future__ import annotations

import errno
import json
import os
import stat
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from hrc_sim import agents
from hrc_sim.app.train import plot_learning_curve
from hrc_sim.cell.scene import save_png
from hrc_sim.human.humanoid import BodyShape
from hrc_sim.human.mocap import write_bvh
from hrc_sim.human.mocap.generator import generate_session, session_paths, write_session
from hrc_sim.human.retarget import RetargetResult
from hrc_sim.util import atomic
from hrc_sim.work.timing import DEFAULT_DURATIONS, DurationTable, write_json_atomic

torch.set_num_threads(1)
OLD = b"the previous output, which must survive"


class _FullDisk:
    """A file object that takes ``room`` bytes, then fails like a full disk."""

    def __init__(self, fh, room: int = 100) -> None:
        self.fh, self.room = fh, room

    def write(self, data):
        if self.room <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        n = min(len(data), self.room)
        self.room -= n
        self.fh.write(data[:n])
        if n < len(data):
            raise OSError(errno.ENOSPC, "No space left on device")
        return n

    def __getattr__(self, name):
        return getattr(self.fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()


def _full_disk_open(monkeypatch) -> None:
    """hrc_sim.util.atomic's writers get files that fill up after 100 bytes."""
    import builtins

    real = builtins.open
    monkeypatch.setattr(atomic, "open", lambda *a, **k: _FullDisk(real(*a, **k)), raising=False)


def _check_failed_write(folder: Path, targets: list[Path], write: Callable[[], None],
                        error: type[BaseException] = OSError) -> None:
    for t in targets:
        t.write_bytes(OLD)
    with pytest.raises(error):
        write()
    for t in targets:
        assert t.read_bytes() == OLD, t
    assert sorted(p.name for p in folder.iterdir()) == sorted(t.name for t in targets)


@pytest.fixture(scope="module")
def session():
    return generate_session(0, seed=2)


def test_generator_session_files(session, tmp_path, monkeypatch) -> None:
    bvh, js = session_paths(tmp_path, 0)
    _full_disk_open(monkeypatch)
    _check_failed_write(tmp_path, [bvh, js], lambda: write_session(session, tmp_path, 0))


def test_generator_json_after_a_good_bvh(session, tmp_path, monkeypatch) -> None:
    bvh, js = session_paths(tmp_path, 0)
    import hrc_sim.human.mocap.generator as gen

    def boom(*_a, **_k):
        raise TypeError("annotation cannot be serialized")

    monkeypatch.setattr(gen.json, "dumps", boom)
    js.write_bytes(OLD)
    with pytest.raises(TypeError):
        write_session(session, tmp_path, 0)
    assert js.read_bytes() == OLD and bvh.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == [bvh.name, js.name]


def test_bvh(session, tmp_path, monkeypatch) -> None:
    out = tmp_path / "clip.bvh"
    _full_disk_open(monkeypatch)
    _check_failed_write(tmp_path, [out], lambda: write_bvh(session.clip, out))


def test_durations_and_metrics_json(tmp_path, monkeypatch) -> None:
    table = DurationTable.load(DEFAULT_DURATIONS)
    out = tmp_path / "durations.json"
    _full_disk_open(monkeypatch)
    _check_failed_write(tmp_path, [out], lambda: table.save(out))
    metrics = tmp_path / "metrics.json"
    _check_failed_write(tmp_path, [out, metrics],
                        lambda: write_json_atomic(metrics, {"curve": list(range(500))}))
    monkeypatch.undo()
    _check_failed_write(tmp_path, [out, metrics],
                        lambda: write_json_atomic(metrics, {"bad": object()}), TypeError)


def test_rename_failure_keeps_the_old_file(tmp_path, monkeypatch) -> None:
    out = tmp_path / "metrics.json"

    def no_rename(src, dst):
        raise OSError(errno.EXDEV, "Invalid cross-device link")

    monkeypatch.setattr(atomic.os, "replace", no_rename)
    _check_failed_write(tmp_path, [out], lambda: write_json_atomic(out, {"a": 1}))


def test_checkpoint(tmp_path, monkeypatch) -> None:
    out = tmp_path / "checkpoint.pt"
    real = torch.save

    def half_then_fail(obj, f, *a, **k):
        f.write(b"\x80\x02half a pickle")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(torch, "save", half_then_fail)
    _check_failed_write(tmp_path, [out],
                        lambda: agents.save_checkpoint({"kind": "x", "w": torch.ones(3)}, out))
    monkeypatch.setattr(torch, "save", real)
    agents.save_checkpoint({"kind": "x", "w": torch.ones(3)}, out)
    assert agents.load_checkpoint(out, "x")["w"].sum() == 3


def test_retarget_npz(tmp_path, monkeypatch) -> None:
    result = RetargetResult(np.zeros((3, 5)), np.zeros((3, 2)), 100.0, ("a", "b"),
                            np.zeros((3, 2, 3)), BodyShape())
    out = tmp_path / "motion.npz"
    real = np.savez

    def half_then_fail(f, **arrays):
        f.write(b"PK\x03\x04 half a zip")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", half_then_fail)
    _check_failed_write(tmp_path, [out], lambda: result.save(out))
    monkeypatch.setattr(np, "savez", real)
    result.save(out)
    with np.load(out) as z:
        assert z["qpos"].shape == (3, 5)


def test_png_outputs(tmp_path, monkeypatch) -> None:
    import imageio.v3 as iio

    out = tmp_path / "scene.png"
    image = np.zeros((8, 8, 3), np.uint8)
    real = iio.imwrite

    def half_then_fail(path, img, *a, **k):
        Path(path).write_bytes(b"\x89PNG half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(iio, "imwrite", half_then_fail)
    _check_failed_write(tmp_path, [out], lambda: save_png(out, image))
    monkeypatch.setattr(iio, "imwrite", real)
    save_png(out, image)
    assert iio.imread(out).shape == (8, 8, 3)

    import matplotlib.figure

    curve_png = tmp_path / "learning_curve.png"
    def savefig_half(self, path, **_k):
        half_then_fail(path, None)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig_half)
    curve = [{"iteration": 1, "mean_reward_s": 0.1, "heldout_reward_s": 0.0}]
    _check_failed_write(tmp_path, [out, curve_png], lambda: plot_learning_curve(curve, curve_png))


def test_finished_writes_get_the_mode_open_would_give(session, tmp_path) -> None:
    mask = os.umask(0o022)
    try:
        write_session(session, tmp_path, 0)
        write_json_atomic(tmp_path / "m.json", {"a": 1})
        agents.save_checkpoint({"kind": "x"}, tmp_path / "c.pt")
    finally:
        os.umask(mask)
    for p in tmp_path.iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p.name
    assert json.loads((tmp_path / "m.json").read_text()) == {"a": 1}


def test_clear_stale_removes_what_a_killed_writer_left_and_nothing_else(tmp_path) -> None:
    run = tmp_path / "run"
    with atomic.atomic_path(run / "checkpoint.pt") as tmp:
        tmp.write_bytes(b"half")
        left = tmp.with_name(tmp.name + "x.tmp")  # as if a SIGKILL had come mid-write
        left.write_bytes(b"half")
    (run / "notes.tmp").write_text("a user's file")
    assert atomic.clear_stale(run) == [left]
    assert sorted(p.name for p in run.iterdir()) == ["checkpoint.pt", "notes.tmp"]

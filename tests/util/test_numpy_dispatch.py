"""hrc_sim.util.numpy_dispatch: importing hrc_sim first holds numpy at x86-64-v3, and a data
set made with numpy's AVX-512 loops gets a key of its own."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from hrc_sim.human.mocap import dataset
from hrc_sim.human.mocap.generator import GeneratorConfig
from hrc_sim.util import numpy_dispatch

_REPORT = "from hrc_sim.util.numpy_dispatch import active_above_v3; print(active_above_v3())"


def _run(code: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != numpy_dispatch.VARIABLE}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120, check=True)
    return proc.stdout.strip()


@pytest.mark.skipif(platform.machine() != "x86_64", reason="numpy's x86-64 dispatch targets")
def test_hrc_sim_first_runs_no_loop_above_v3() -> None:
    assert _run(f"import hrc_sim, numpy; {_REPORT}") == "()"
    # numpy first: its loops are this CPU's (none above v3 on an AVX2 CPU, some on AVX-512)
    native = _run(f"import numpy; import hrc_sim; {_REPORT}")
    assert native.startswith("(") and native.endswith(")")


def test_this_process_is_pinned() -> None:
    """The test session imports hrc_sim before numpy (tests/conftest.py)."""
    assert numpy_dispatch.pinned()


def test_avx512_loops_name_another_data_set(monkeypatch: pytest.MonkeyPatch,
                                            tmp_path) -> None:
    pinned_key = dataset.dataset_key(200, 0, GeneratorConfig())
    monkeypatch.setattr(dataset, "active_above_v3", lambda: ("X86_V4",))
    assert dataset.dataset_key(200, 0, GeneratorConfig()) != pinned_key
    monkeypatch.setattr(dataset, "generate_sessions", lambda *a, **k: None)
    with pytest.warns(UserWarning, match="X86_V4 loops: the data set"):
        dataset.default_dataset(1, 0, cache_dir=tmp_path)

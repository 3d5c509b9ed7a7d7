"""The generator CLI with worker processes writes the same bytes as the API in this process.

Generator bytes in one process are checked in test_generator.py."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from hrc_sim.human.mocap.generator import generate_sessions

ROOT = Path(__file__).resolve().parents[3]


def test_generator_cli_with_workers_writes_the_same_bytes(tmp_path: Path) -> None:
    api = generate_sessions(3, 21, tmp_path / "api", workers=1)
    res = subprocess.run([sys.executable, "-m", "hrc_sim.mocap", "generate", "--sessions", "3",
                          "--seed", "21", "--workers", "2", "--out", str(tmp_path / "cli")],
                         capture_output=True, text=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert res.returncode == 0, res.stderr
    cli = sorted((tmp_path / "cli").iterdir())
    assert [p.name for p in cli] == sorted(n for p in api for n in (p.name,
                                                                    p.with_suffix(".json").name))
    for p in cli:
        assert p.read_bytes() == (tmp_path / "api" / p.name).read_bytes(), p.name

"""Same seed, same bytes on the CPU, whatever the process layout.

Already covered elsewhere: generator bytes in one process (test_mocap_generator), the same skill
trial twice in one world (test_robot_skills), training in one process (test_train) and across
processes after a SIGKILL (test_interruption). Here: the generator CLI with worker processes
against the API in this process, and a skill trial in a fresh world against the same trial in a
world that ran other episodes first (no state leaks from one episode into the next).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

from hrc_sim.human.mocap.generator import generate_sessions
from hrc_sim.robot.episodes import EpisodeSpec, run_episode
from hrc_sim.robot.skills import SkillWorld

ROOT = Path(__file__).resolve().parents[1]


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


def test_a_skill_trial_does_not_depend_on_what_ran_before() -> None:
    spec = EpisodeSpec("lift_unlift", 2, "L", 1)
    fresh = run_episode(SkillWorld(), spec, seed=5)
    used = SkillWorld()
    run_episode(used, EpisodeSpec("pick_place", 1, "R", 0), seed=5)
    again = run_episode(used, spec, seed=5)
    assert {k: dataclasses.asdict(v) for k, v in fresh.items()} == \
        {k: dataclasses.asdict(v) for k, v in again.items()}
    assert all(r.success for r in fresh.values())

"""The physics referee's results do not move when its code is made faster (real MuJoCo).

A fixed set of physics episodes (one generated session, every phase, two decisions and two
actions each, plus their reactive runs) is played and its completion times, robot activities and
safety figures are compared with ``tests/data/referee_regression.json``. Times and distances
must match to 1e-6 (a shift by one 2 ms step fails), forces and speeds to 1e-3 relative: enough
to catch a regression, not so tight that another mujoco patch release or CPU fails it. The
same numbers came out under OpenBLAS's Haswell and Prescott kernels.

If the session generator or the skills change on purpose, regenerate the file with
``MUJOCO_GL=egl python tests/envs/test_physics_regression.py`` and say why in the commit.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from hrc_sim.envs.data import load_sessions
from hrc_sim.envs.episodes import build_episodes
from hrc_sim.envs.physics import PhysicsReferee
from hrc_sim.human.mocap import generate_session, write_session
from hrc_sim.work.timing import TimingReward

ABS_TOL = 1e-6
REL_TOL = 1e-3
RELATIVE_KEYS = ("peak_contact_force_n", "max_tcp_speed_m_s")
SAFETY_KEYS = ("min_separation_m", "below_0_5_s", "below_0_2_s", "contact_steps", "contacts",
               "peak_contact_force_n", "ssm_violations", "ssm_violation_s", "max_tcp_speed_m_s")


def fixed_plays(folder: Path, cache: Path) -> list[dict]:
    """Play the fixed episodes with the safety layer off; one row per play (completion,
    activities, safety)."""
    write_session(generate_session(0, 3), folder, 0)
    sessions = load_sessions(data=folder, split="all")
    episodes = build_episodes(sessions, TimingReward.default())
    referee = PhysicsReferee(cache_dir=str(cache), safety="off")  # the robot as planned
    rows = []
    try:
        for k, ep in enumerate(episodes):
            for i, a in ((0, 1 + k % 5), (ep.n_decisions - 1, 1 + (k + 2) % 5)):
                play = referee.play(ep, sessions[ep.session], i, a)
                proactive, reactive = play["runs"]
                rows.append({
                    "phase": ep.phase_index, "decision": i, "action": play["action"],
                    "saved_s": play["saved_s"], "completion_s": play["completion_s"],
                    "reactive_completion_s": play["reactive_completion_s"],
                    "activities": [[x["kind"], x["start_s"], x["end_s"]]
                                   for x in play["activities"]],
                    "safety": {key: proactive.safety.as_dict()[key] for key in SAFETY_KEYS},
                    "reactive_safety": {key: reactive.safety.as_dict()[key]
                                        for key in SAFETY_KEYS}})
    finally:
        referee.close()
    return rows


EXPECTED_PATH = Path(__file__).parents[1] / "data" / "referee_regression.json"


def _close(a, b, key: str = "") -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k], k) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_close(x, y, key) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) or isinstance(b, float):
        rel = REL_TOL * abs(float(b)) if key in RELATIVE_KEYS else 0.0
        return abs(float(a) - float(b)) <= ABS_TOL + rel
    return a == b


def test_the_tolerances_catch_a_regression() -> None:
    row = json.loads(EXPECTED_PATH.read_text())[1]
    assert row["safety"]["peak_contact_force_n"] > 100
    moved = json.loads(json.dumps(row))
    moved["safety"]["peak_contact_force_n"] *= 1.002
    assert not _close(moved, row)
    moved = json.loads(json.dumps(row))
    moved["completion_s"] += 0.002  # one physics step
    assert not _close(moved, row)
    moved = json.loads(json.dumps(row))
    moved["safety"]["peak_contact_force_n"] *= 1.0005
    assert _close(moved, row)


def test_fixed_episodes_play_as_before(tmp_path):
    expected = json.loads(EXPECTED_PATH.read_text())
    rows = fixed_plays(tmp_path / "sessions", tmp_path / "cache")
    assert len(rows) == len(expected) >= 6
    for got, want in zip(rows, expected, strict=True):
        assert _close(got, want), f"phase {want['phase']} decision {want['decision']} " \
                                  f"{want['action']}: {got} != {want}"
    # the set exercises what the referee decides: gains, losses and safety events
    saved = [r["saved_s"] for r in rows]
    assert max(saved) > 1.0 and min(saved) < -1.0


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        out = fixed_plays(Path(tmp) / "sessions", Path(tmp) / "cache")
    text = json.dumps(out, indent=1)
    if len(sys.argv) > 1:
        Path(sys.argv[1]).write_text(text + "\n")
    else:
        EXPECTED_PATH.write_text(text + "\n")
    print(f"{len(out)} plays", file=sys.stderr)

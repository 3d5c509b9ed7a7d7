"""Hand-made sessions for the env's tests (no data set needed)."""

from __future__ import annotations

import numpy as np

from hrc_sim.envs.episodes import Session


def _session(seed: int, partner: str = "p0") -> Session:
    rng = np.random.default_rng(seed)
    fps = 100.0
    frames = rng.normal(size=(2400, 21, 3)).astype(np.float32)
    t = {"box_type": 2, "position": "L", "next": "bubble"}
    phases = [
        {"kind": "box", "start_s": 0.0, "end_s": 8.0, "event_s": 8.0, "truth": t},
        {"kind": "bubble", "start_s": 8.0, "end_s": 13.1, "event_s": 13.1,
         "truth": dict(t, next="wrap")},
        {"kind": "wrap", "start_s": 13.1, "end_s": 20.0, "event_s": 20.0,
         "truth": dict(t, next="wrap")},
    ]
    return Session(f"s{seed}", partner, fps, frames, phases)

"""The paper's figures and protocol, shared by the paper-figure scripts of this folder.

The plumbing (flags, sweep, outputs) is :mod:`hrc_sim.app.bench_sweep`; what is the paper's own
(its reported figures and the default learner's exploration schemes) is here.
"""

from __future__ import annotations

from pathlib import Path

PAPER_RL_S = 3.4
"""Paper §4.2: the trained models eliminate 3.4 s of waiting per phase on average."""
PAPER_BASELINE_S = 2.9
"""Paper §4.3: best baseline, bootstrapping + dropout at threshold 0.3: about 2.9 s."""
PAPER_BASELINE_THRESHOLD = 0.3
DEFAULT_SCHEME = [0.05, 0.05]
"""The default learner's exploration scheme (``explore_act``): act with p 0.05."""
UNIFORM_SCHEME = [0.833, 0.833]
"""Uniform random exploratory actions (5/6 act: textbook epsilon-greedy over 6 actions)."""


def scheme(job) -> list[float]:
    """The exploration scheme a sweep job trains with."""
    return [float(v) for v in job.overrides.get("explore_act", DEFAULT_SCHEME)]


def setting(job) -> str:
    """The reward model and the learner's size a sweep job trains with, in words."""
    cfg = job.train_config(Path("."))
    return f"{cfg.reward} rewards, latent {cfg.latent_dim} x LSTM {cfg.lstm_hidden}"

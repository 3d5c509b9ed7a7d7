"""``python -m hrc_sim.sweep`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from tests.app.bad_inputs import Case, one_line_tests

CASES: list[Case] = [
    Case("sweep-missing", "hrc_sim.sweep", ("{d}/missing.json",),
         ("missing.json", "cannot read")),
    Case("sweep-wrong-key", "hrc_sim.sweep", ("{d}/sweep_key.json",),
         ("sweep_key.json", "unknown key(s) seed")),
    Case("sweep-wrong-field", "hrc_sim.sweep", ("{d}/sweep_field.json",),
         ("sweep_field.json", "grid.latent is not a TrainConfig field")),
    Case("sweep-bad-toml", "hrc_sim.sweep", ("{d}/sweep_bad.toml",),
         ("sweep_bad.toml", "not valid TOML")),
    Case("sweep-unknown-executor", "hrc_sim.sweep", ("{d}/sweep_key.json", "--executor", "slurm"),
         ("--executor", "'slurm'")),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)

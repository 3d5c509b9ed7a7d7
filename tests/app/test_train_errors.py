"""``python -m hrc_sim.train`` fed the mistakes users make: one line on stderr, non-zero exit, no
traceback, no half-written output (:mod:`bad_inputs`)."""

from __future__ import annotations

from tests.app.bad_inputs import TINY, Case, one_line_tests

CASES: list[Case] = [
    Case("train-unknown-reward", "hrc_sim.train", ("--reward", "table", "--out", "{d}/t1"),
         ("'table'", "--reward"), out="t1"),
    Case("train-bad-int", "hrc_sim.train", ("--latent-dim", "big", "--out", "{d}/t2"),
         ("--latent-dim", "'big'"), out="t2"),
    Case("train-unknown-flag", "hrc_sim.train", ("--latent", "8", "--out", "{d}/t3"),
         ("--latent",), out="t3"),
    Case("train-zero-iterations", "hrc_sim.train",
         ("--data", "{d}/sess", "--iterations", "0", "--out", "{d}/t4"),
         ("--iterations must be >= 1",), out="t4"),
    Case("train-explore-act-order", "hrc_sim.train",
         ("--data", "{d}/sess", "--explore-act", "0.5", "0.1", "--out", "{d}/t4b"),
         ("--explore-act LO HI", "0.5 0.1"), out="t4b"),
    Case("train-missing-data", "hrc_sim.train", ("--data", "{d}/nodata", "--out", "{d}/t5"),
         ("nodata", "not a folder of sessions"), out="t5"),
    Case("train-annotation-contradicts", "hrc_sim.train",
         ("--data", "{d}/contra", *TINY, "--out", "{d}/t6"),
         ("session_0000.json", "after the clip's end"), out="t6"),
    Case("train-durations-schema", "hrc_sim.train",
         ("--data", "{d}/sess", "--reward", "timing", "--durations", "{d}/dur_schema.json",
          "--out", "{d}/t7"), ("dur_schema.json", "schema"), out="t7"),
    Case("train-durations-missing", "hrc_sim.train",
         ("--data", "{d}/sess", "--durations", "{d}/missing.json", "--out", "{d}/t8"),
         ("missing.json", "cannot read"), out="t8"),
    Case("train-resume-nothing", "hrc_sim.train",
         ("--data", "{d}/sess", "--resume", "--out", "{d}/t9"), ("nothing to resume",),
         out="t9"),
    Case("train-resume-corrupt-config", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--resume", "--out", "{d}/run_badjson"),
         ("run_badjson/config.json", "not valid JSON"), out="run_badjson/metrics.json"),
    Case("train-resume-config-wrong-key", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--resume", "--out", "{d}/run_badkey"),
         ("run_badkey/config.json", "unknown key(s) latnt_dim"), out="run_badkey/metrics.json"),
    Case("train-resume-other-settings", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--seed", "5", "--resume", "--out", "{d}/run_garbage"),
         ("config.json", "different settings: seed"), out="run_garbage/metrics.json"),
    Case("train-resume-garbage-checkpoint", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--resume", "--out", "{d}/run_garbage"),
         ("run_garbage/vae.pt", "not a readable checkpoint"), out="run_garbage/metrics.json"),
    Case("train-run-already-there", "hrc_sim.train",
         ("--data", "{d}/sess", *TINY, "--out", "{d}/run_garbage"),
         ("run_garbage", "already holds a run"), out="run_garbage/metrics.json"),
]


ran, test_bad_input_gives_one_line_and_no_output = one_line_tests(CASES)


def test_a_run_stopped_before_its_first_checkpoint_left_no_metrics(ran) -> None:
    work, _ = ran
    # train-annotation-contradicts and friends fail before the run folder is made at all
    for name in ("t5", "t6", "t7", "t8"):
        assert not (work / name).exists()

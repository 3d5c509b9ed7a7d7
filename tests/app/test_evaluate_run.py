"""``python -m hrc_sim.evaluate --checkpoint`` scores what it was given, on the data it names
(issue 31 §1).

A run is scored on its own data and reward when no data flag is given (the held-out figure of
its metrics.json, exactly); other data are said so and recorded with their fingerprint; a saved
supervised baseline is scored as itself, and a file that is no policy is refused.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from hrc_sim.app.baselines import BaselineConfig, run_baselines
from hrc_sim.app.evaluate import env_settings, main
from hrc_sim.app.run import load_run_config
from hrc_sim.human.mocap.dataset import manifest_fingerprint


def _eval(capsys, *argv: str) -> tuple[int, dict | None, str]:
    out = Path(argv[argv.index("--out") + 1])
    code = main(list(argv))
    err = capsys.readouterr().err.strip()
    return code, json.loads(out.read_text()) if out.is_file() else None, err


def test_a_run_is_scored_on_its_own_data_and_reward(tiny_run, tmp_path, capsys) -> None:
    metrics = json.loads((tiny_run / "metrics.json").read_text())
    data = Path(load_run_config(tiny_run)["data"])
    code, res, err = _eval(capsys, "--checkpoint", str(tiny_run), "--out", str(tmp_path / "e.json"))
    assert code == 0 and "note:" not in err, err
    assert res["mean_reward_s"] == metrics["heldout_mean_reward_s"]
    assert res["episodes"] == metrics["heldout_episodes"] and res["reward"] == "fixed"
    assert res["protocol"]["data"] == {"kind": "folder", "folder": str(data.resolve()),
                           "fingerprint": manifest_fingerprint(data), "run_data": True}


def test_other_data_are_said_and_recorded(tiny_run, tmp_path, capsys) -> None:
    data = Path(load_run_config(tiny_run)["data"])
    copy = tmp_path / "copy"
    shutil.copytree(data, copy)
    (copy / "manifest.json").unlink()  # a user's folder: its fingerprint is computed
    code, res, err = _eval(capsys, "--checkpoint", str(tiny_run), "--data", str(copy),
                           "--out", str(tmp_path / "e.json"))
    assert code == 0
    assert err.startswith(f"note: scoring {tiny_run} on the folder {copy}, not on the data it "
                          f"was trained on (the folder {data})"), err
    recorded = res["protocol"]["data"]
    assert recorded["folder"] == str(copy.resolve()) and recorded["run_data"] is False
    assert recorded["fingerprint"] == manifest_fingerprint(data)  # the same sessions


def test_a_synthetic_run_keeps_its_set_unless_flags_change_it(tiny_run) -> None:
    rc = {**load_run_config(tiny_run), "data": None, "sessions": 12, "data_seed": 3,
          "motion": "v1", "reward": "timing"}

    def flags(**kw) -> argparse.Namespace:
        return argparse.Namespace(**{"data": None, "sessions": None, "data_seed": None,
                                     "motion": None, "reward": None, **kw})

    kw = env_settings(flags(), rc)
    assert (kw["data"], kw["sessions"], kw["seed"], kw["motion"], kw["reward"]) == \
        (None, 12, 3, "v1", "timing")
    kw = env_settings(flags(motion="v2", reward="fixed"), rc)
    assert (kw["sessions"], kw["seed"], kw["motion"], kw["reward"]) == (12, 3, "v2", "fixed")
    assert env_settings(flags(data=Path("rec")), rc)["data"] == "rec"
    assert env_settings(flags(), None)["sessions"] == 200  # a reference policy: the default set


def test_a_saved_baseline_is_scored_as_itself(tiny_run, tmp_path, capsys) -> None:
    code, res, _ = _eval(capsys, "--checkpoint", str(tiny_run / "supervised_dropout.pt"),
                         "--out", str(tmp_path / "e.json"))
    assert code == 0 and res["policy"] == f"supervised:dropout:{tiny_run}"
    # the classifier of conftest's tiny_run, trained again: its figure at the saved threshold
    again = run_baselines(tiny_run, BaselineConfig(methods=("dropout",), updates=10, n_samples=3,
                                                   dense=8, thresholds=(0.5, 0.9)),
                          write=False, save=False)["methods"]["dropout"]["best"]
    assert res["threshold"] == again["threshold"]
    assert res["mean_reward_s"] == again["mean_reward_s"]


def test_a_file_that_is_no_policy_is_refused(tiny_run, tmp_path, capsys) -> None:
    out = tmp_path / "e.json"
    code, res, err = _eval(capsys, "--checkpoint", str(tiny_run / "vae.pt"), "--out", str(out))
    assert code == 1 and res is None and "\n" not in err
    assert err.startswith(f"error: {tiny_run / 'vae.pt'}: a ") and "not a policy" in err, err

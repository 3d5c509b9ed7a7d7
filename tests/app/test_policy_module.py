"""``python -m hrc_sim.evaluate --policy-module``: a user's own policy on the official protocol
(issue 29 §1, §2, §5).

A policy file of the test's own that always waits reproduces the reactive figures exactly, fast
and physics; a stateful policy is reset before every episode and sees what the env shows; bad
specs and bad policies are refused in one line, with a non-zero exit and nothing written; every
result carries its ``protocol`` block.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from hrc_sim.app.evaluate import main
from hrc_sim.app.protocol import PINNED, locked_versions
from hrc_sim.human.mocap.dataset import manifest_fingerprint

POLICIES = '''
import numpy as np

from hrc_sim.work.task import ACTION_NAMES, WAIT


class Wait:
    def reset(self):
        pass

    def act(self, observation, info):
        return WAIT


class Counting:
    """Waits 3 decisions, then lifts; checks its own count against the env's."""

    def __init__(self, wait="3"):
        self.wait, self.seen = int(wait), None

    def reset(self):
        self.seen = 0

    def act(self, observation, info):
        assert info["decision"] == self.seen, (info["decision"], self.seen)
        assert observation["frames"].shape == (25, 21, 3) and observation["bt"].shape == (10,)
        self.seen += 1
        return np.int64(ACTION_NAMES.index("lift")) if self.seen > self.wait else WAIT


class Returns:
    def __init__(self, value):
        self.value = {"nan": float("nan"), "seven": 7, "half": 2.5}[value]

    def reset(self):
        pass

    def act(self, observation, info):
        return self.value if info["decision"] == 2 else WAIT


class Raises:
    def reset(self):
        pass

    def act(self, observation, info):
        raise RuntimeError("my network is broken")


class NoAct:
    def reset(self):
        pass
'''


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    """Two short sessions of the test partner p6."""
    from hrc_sim.human.mocap import default_dataset
    from hrc_sim.human.mocap.generator import GeneratorConfig

    return default_dataset(sessions=2, seed=0, cache_dir=tmp_path_factory.mktemp("data"),
                           config=GeneratorConfig(second_box_prob=0.0, max_bubbles=1,
                                                  bubble_prob=0.3, partners=("p6",)),
                           workers=1)


@pytest.fixture(scope="module")
def policies(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mine") / "my_policies.py"
    path.write_text(textwrap.dedent(POLICIES))
    return path


def _eval(capsys, data: Path, out: Path, *who: str, mode: str = "fast") -> tuple[int, dict, str]:
    code = main([*who, "--data", str(data), "--split", "test", "--mode", mode, "--out", str(out),
                 "--no-progress"])
    err = capsys.readouterr().err.strip()
    return code, json.loads(out.read_text()) if out.is_file() else None, err


def _without(result: dict, *keys: str) -> dict:
    return {k: v for k, v in result.items() if k not in keys}


def test_a_waiting_policy_file_is_the_reactive_robot_fast(data, policies, tmp_path, capsys):
    code, mine, err = _eval(capsys, data, tmp_path / "mine.json",
                            "--policy-module", f"{policies}:Wait")
    assert code == 0, err
    code, ref, err = _eval(capsys, data, tmp_path / "ref.json", "--policy", "reactive")
    assert code == 0, err
    assert mine["policy"] == f"{policies}:Wait" and mine["policy_args"] == []
    assert _without(mine, "policy", "policy_args") == _without(ref, "policy")
    assert mine["episodes"] == mine["protocol"]["episodes"]["count"] > 0


def test_a_waiting_policy_file_is_the_reactive_robot_in_physics(data, policies, tmp_path,
                                                                capsys):
    code, mine, err = _eval(capsys, data, tmp_path / "mine.json",
                            "--policy-module", f"{policies}:Wait", "--episodes", "1",
                            mode="physics")
    assert code == 0, err
    code, ref, err = _eval(capsys, data, tmp_path / "ref.json", "--policy", "reactive",
                           "--episodes", "1", mode="physics")
    assert code == 0, err
    assert "safety" in mine and "fluency" in mine and mine["protocol"]["mode"] == "physics"
    assert (_without(mine, "policy", "policy_args", "real_time_factor")
            == _without(ref, "policy", "real_time_factor"))


def test_a_stateful_policy_is_reset_every_episode(data, policies, tmp_path, capsys):
    from hrc_sim.envs.packaging import PackagingEnv
    from hrc_sim.work.task import ACTION_NAMES

    code, res, err = _eval(capsys, data, tmp_path / "e.json", "--policy-module",
                           f"{policies}:Counting", "--policy-arg", "2")
    assert code == 0, err
    env = PackagingEnv(data=str(data), split="test")
    lift = ACTION_NAMES.index("lift")
    expected = [float(ep.rewards[min(2, ep.n_decisions - 1), lift]) if ep.n_decisions > 2
                else 0.0 for ep in env.episodes]
    assert res["policy_args"] == ["2"]
    assert res["mean_reward_s"] == pytest.approx(sum(expected) / len(expected), abs=1e-12)


def test_the_protocol_block(data, tmp_path, capsys):
    code, res, _ = _eval(capsys, data, tmp_path / "e.json", "--policy", "oracle",
                         "--episodes", "3", "--seed", "4")
    assert code == 0
    p = res["protocol"]
    assert p["data"]["fingerprint"] == manifest_fingerprint(data) and p["data"]["kind"] == "folder"
    assert (p["split"], p["reward"], p["mode"], p["safety"]) == ("test", "timing", "fast", "none")
    assert p["episodes"]["count"] == 3 and p["episodes"]["seed"] == 4
    assert p["episodes"]["available"] >= 3 and p["hrc_sim"] == "0.1.0"
    locked = locked_versions()
    for name in PINNED:
        assert p["versions"][name]["locked"] == locked[name]
        assert p["versions"][name]["matches_lock"] == (p["versions"][name]["installed"]
                                                       == locked[name])


@pytest.mark.parametrize("spec, problem", [
    ("no_such_pkg.policies:make", "no_such_pkg.policies:make: module no_such_pkg.policies "
                                  "not found"),
    ("hrc_sim.work.task:make_policy", "hrc_sim.work.task:make_policy: no factory make_policy in "
                                 "hrc_sim.work.task"),
    ("{policies}:Nothing", "{policies}:Nothing: no factory Nothing in {policies}"),
    ("{policies}:NoAct", "{policies}:NoAct: the object (NoAct) lacks act()"),
    ("{policies}", "{policies}: expected PKG.MODULE:FACTORY or path/to/file.py:FACTORY"),
    ("missing/file.py:make", "missing/file.py:make: no such file missing/file.py"),
])
def test_a_bad_spec_is_refused_in_one_line(data, policies, tmp_path, capsys, spec, problem):
    spec, problem = spec.format(policies=policies), problem.format(policies=policies)
    out = tmp_path / "e.json"
    code, res, err = _eval(capsys, data, out, "--policy-module", spec)
    assert code == 1 and res is None and "\n" not in err, err
    assert err.startswith(f"error: {problem}"), err


@pytest.mark.parametrize("value, problem", [
    ("nan", "action nan is not an integer index of Discrete(6)"),
    ("seven", "action 7 out of range 0..5"),
    ("half", "action 2.5 is not an integer index of Discrete(6)"),
])
def test_an_action_outside_the_space_names_the_episode(data, policies, tmp_path, capsys, value,
                                                       problem):
    spec = f"{policies}:Returns"
    code, res, err = _eval(capsys, data, tmp_path / "e.json", "--policy-module", spec,
                           "--policy-arg", value)
    assert code == 1 and res is None and "\n" not in err, err
    assert err.startswith(f"error: {spec} at episode 0 (session_0000, box phase), decision 2: "
                          f"{problem}"), err


def test_a_policy_that_raises_is_reported_with_the_episode(data, policies, tmp_path, capsys):
    spec = f"{policies}:Raises"
    code, res, err = _eval(capsys, data, tmp_path / "e.json", "--policy-module", spec)
    assert code == 1 and res is None and "\n" not in err, err
    assert err == (f"error: {spec} raised RuntimeError: my network is broken at episode 0 "
                   "(session_0000, box phase), decision 0"), err


def test_policy_arg_needs_a_policy_module(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--policy", "reactive", "--policy-arg", "x", "--out", "e.json"])
    assert exc.value.code == 2 and "--policy-arg needs --policy-module" in capsys.readouterr().err

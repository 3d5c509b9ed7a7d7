"""The trial pool plays trials on workers and gives back what one process playing them in turn
gives: the order, the numbers bit for bit (physics trials on 2 local processes and through
``benchmarks/studies/physics_vs_fast.py`` on a Ray cluster started here on 127.0.0.1), a failed
trial's error in its place, a worker's crash raised.
"""

from __future__ import annotations

import importlib.util
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.app.trial_pool import (
    PhysicsTrials,
    PlayedReferee,
    play_physics,
    run_trials,
    shards,
)

ROOT = Path(__file__).resolve().parents[2]
SESSIONS = 8  # the default synthetic set's smallest size with two test sessions
SEED = 1  # its first three trials: session 1, then two of session 0 (two shards, reordered)


class _Player:
    """A cheap deterministic player: a seeded number per item, ValueError on a negative one,
    KeyError on 99 (not caught)."""

    def __init__(self, salt: int) -> None:
        self.salt, self.plays = salt, 0

    def play(self, item: int) -> tuple[int, float, int]:
        if item < 0:
            raise ValueError(f"negative item {item}")
        if item == 99:
            raise KeyError(item)
        self.plays += 1
        return item, float(np.random.default_rng(item + self.salt).normal()), os.getpid()

    def report(self) -> dict[str, float]:
        return {"plays": self.plays}

    def close(self) -> None:
        pass


class _Open:
    """Picklable ``open_player`` of :class:`_Player`."""

    def __call__(self) -> _Player:
        return _Player(salt=7)


def test_shards_keep_a_key_together_and_balance_the_counts():
    keys = ["a", "b", "a", "c", "b", "a", "d"]
    parts = shards(keys, 2)
    assert sorted(i for p in parts for i in p) == list(range(len(keys)))
    for k in set(keys):
        assert sum(any(keys[i] == k for i in p) for p in parts) == 1  # one shard per key
    assert parts == [[0, 2, 5, 6], [1, 4, 3]]  # the largest key first, each on the shorter
    assert shards(keys, 1) == [[0, 2, 5, 1, 4, 3, 6]] and len(shards(keys, 10)) == 4


def test_two_process_workers_give_the_serial_results_in_order():
    items = [5, 3, -1, 8, 3, 0]
    keys = ["s1", "s0", "s1", "s2", "s0", "s2"]
    seen: list[tuple[int, object]] = []
    serial = run_trials(_Open(), items, keys, workers=1, catch=(ValueError,))
    pooled = run_trials(_Open(), items, keys, workers=2, catch=(ValueError,),
                        on_result=lambda i, r: seen.append((i, r)))
    assert [i for i, _ in seen] == list(range(len(items)))  # in order, each once
    for s, p in zip(serial.results, pooled.results, strict=True):
        if isinstance(s, ValueError):
            assert isinstance(p, ValueError) and str(p) == str(s) == "negative item -1"
        else:
            assert p[:2] == s[:2] and s[2] == os.getpid() != p[2]
    pid = {k: {pooled.results[i][2] for i, kk in enumerate(keys) if kk == k and items[i] >= 0}
           for k in set(keys)}
    assert all(len(v) == 1 for v in pid.values()) and len(set().union(*pid.values())) == 2
    assert pooled.report["plays"] == serial.report["plays"] == 5
    assert pooled.workers == 2 and serial.workers == 1 and len(pooled.shards) == 2
    with pytest.raises(RuntimeError, match="worker .* failed: KeyError: 99"):
        run_trials(_Open(), [1, 99, 2], ["a", "b", "a"], workers=2, catch=(ValueError,))


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A temporary data and retarget cache for this module (and the workers it starts)."""
    old = os.environ.get("HRC_SIM_CACHE")
    path = tmp_path_factory.mktemp("trial_pool_cache")
    os.environ["HRC_SIM_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("HRC_SIM_CACHE", None)
    else:
        os.environ["HRC_SIM_CACHE"] = old


@pytest.fixture(scope="module")
def bench():
    """benchmarks/studies/physics_vs_fast.py as a module (its pick_trials and trial_row)."""
    spec = importlib.util.spec_from_file_location(
        "physics_vs_fast", ROOT / "benchmarks" / "studies" / "physics_vs_fast.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def serial(cache, bench):
    """The benchmark's first three trials (layer on) and the first again with the layer off,
    played in this process: (env, trials, plays)."""
    from hrc_sim.envs.packaging import PackagingEnv

    env = PackagingEnv(split="test", sessions=SESSIONS, reward="timing")
    picks = bench.pick_trials(env, SEED)[:3]
    trials = [("pfl", *t) for t in picks] + [("off", *picks[0])]
    run = play_physics(env, trials, PhysicsTrials({"sessions": SESSIONS, "reward": "timing"}))
    assert not any(isinstance(r, Exception) for r in run.results)
    return env, trials, run


def _numbers(play: dict) -> dict:
    """A play without its timings (``sim_s`` of one call is a difference of running sums,
    ``wall_s`` the clock): floats, the runs' dataclasses of floats, compared with ``==``."""
    return {k: v for k, v in play.items() if k not in ("sim_s", "wall_s")}


def test_physics_trials_on_two_processes_are_the_serial_ones_bit_for_bit(serial):
    env, trials, run = serial
    assert [env.episodes[idx].session for _, idx, _, _ in trials] == [1, 0, 0, 1]
    pooled = play_physics(env, trials, PhysicsTrials({"sessions": SESSIONS, "reward": "timing"}),
                          workers=2)
    assert pooled.workers == 2 and sorted(s["trials"] for s in pooled.shards) == [2, 2]
    assert [_numbers(p) for p in pooled.results] == [_numbers(p) for p in run.results]
    assert pooled.report["sim_s"] == pytest.approx(run.report["sim_s"], rel=1e-12)
    assert {"sim_s:pfl", "sim_s:off"} <= set(pooled.report)  # a referee per mode
    referee = PlayedReferee(env, "off", trials, pooled.results)
    _, idx, i, a = trials[3]
    ep = env.episodes[idx]
    assert referee.play(ep, env.sessions[ep.session], i, a) is pooled.results[3]
    with pytest.raises(KeyError, match="no play of session"):
        referee.play(ep, env.sessions[ep.session], i, 0)


def _free_ports(n: int) -> list[int]:
    """``n`` distinct free ports (all bound at once, so that none is handed out twice)."""
    socks = [socket.socket() for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


@pytest.fixture
def ray_cluster(cache):
    """A one-node Ray cluster on 127.0.0.1 with token authentication (Ray's default mode) and
    a token of its own: (address, environment for its clients)."""
    pytest.importorskip("ray")
    ray_cli = Path(sys.executable).parent / "ray"
    if not ray_cli.is_file():
        pytest.skip(f"{ray_cli}: no ray command beside this Python")
    temp = Path(tempfile.mkdtemp(prefix="hrc_ray_", dir="/tmp"))  # short: socket paths
    (temp / "token").write_text(secrets.token_hex(32))
    env = {k: v for k, v in os.environ.items() if k != "RAY_AUTH_TOKEN"}
    env.update({"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN_PATH": str(temp / "token"),
                "MUJOCO_GL": "egl", "PYTHONUNBUFFERED": "1"})
    port, client, dashboard, agent = _free_ports(4)
    cmd = [str(ray_cli), "start", "--head", "--node-ip-address", "127.0.0.1", "--port", str(port),
           "--num-cpus", "2", "--include-dashboard", "false", "--disable-usage-stats",
           "--ray-client-server-port", str(client), "--dashboard-port", str(dashboard),
           "--dashboard-agent-listen-port", str(agent), "--temp-dir", str(temp / "r"),
           "--block"]
    log = open(temp / "ray.log", "w")
    # --block: the processes of this cluster stay in its own process group, ended below (not
    # `ray stop`, which stops every Ray instance on the machine)
    head = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while "Ray runtime started" not in (temp / "ray.log").read_text():
            if head.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"ray start failed:\n{(temp / 'ray.log').read_text()[-2000:]}")
            time.sleep(0.5)
        yield f"127.0.0.1:{port}", env
    finally:
        head.send_signal(signal.SIGTERM)
        try:
            head.wait(5)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(head.pid, signal.SIGKILL)  # its group: the cluster's own processes
        except ProcessLookupError:
            pass
        head.wait()
        log.close()
        shutil.rmtree(temp, ignore_errors=True)


def test_the_benchmark_through_a_ray_cluster_gives_the_serial_trials(serial, bench, ray_cluster,
                                                                      tmp_path):
    address, env = ray_cluster
    penv, trials, run = serial
    cmd = [sys.executable, str(ROOT / "benchmarks" / "studies" / "physics_vs_fast.py"),
           "--sessions", str(SESSIONS), "--episodes", "3", "--seed", str(SEED),
           "--safety", "pfl", "--executor", "ray", "--address", address, "--workers", "2",
           "--out", str(tmp_path)]
    out = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    doc = json.loads((tmp_path / f"physics_vs_fast_seed{SEED}.json").read_text())
    assert doc["summary"]["executor"] == "ray" and doc["summary"]["workers"] == 2
    rows = [bench.trial_row(penv, idx, i, a, p) for (_, idx, i, a), p in zip(trials, run.results,
                                                                              strict=True)]
    assert doc["trials"] == json.loads(json.dumps(rows[:3])) and doc["failures"] == []


def test_address_without_ray_is_refused_in_one_line(tmp_path):
    cmd = [sys.executable, str(ROOT / "benchmarks" / "studies" / "safety.py"), "--address",
           "127.0.0.1:1", "--out", str(tmp_path)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--address needs --executor ray" in out.stderr

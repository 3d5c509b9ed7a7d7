"""One data set on every CPU: the generator's bytes do not depend on the BLAS kernel, and under
the lock they are pinned.

The generator's products and smoothing avoid BLAS (:mod:`hrc_sim.human.mocap.rotations`), whose
kernel OpenBLAS picks for the CPU at load time; the kernels are forced here with
``OPENBLAS_CORETYPE`` in subprocesses. The pinned hashes depend on numpy alone (the generator
imports nothing else that computes) and hold under the locked numpy; under another numpy they
are skipped, and ``make test-latest`` reports whether the bytes moved.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_sim.app.protocol import locked_versions
from hrc_sim.human.mocap.dataset import dataset_key, fingerprint
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_session, write_session
from hrc_sim.human.mocap.styles import V2

ROOT = Path(__file__).resolve().parents[1]
LOCKED_NUMPY = locked_versions()["numpy"]
under_locked_numpy = pytest.mark.skipif(
    np.__version__ != LOCKED_NUMPY,
    reason=f"bytes pinned under the lock's numpy {LOCKED_NUMPY}, not {np.__version__}")

V1_SHA256 = {  # session -> sha256 of its .bvh and .json, motion v1, seed 0
    0: ("30845d80cf1a3ae0165dd92a83a283a2a2df5804cc3b0b1e10cff0b829531186",
        "a9b7f89a3d724d7445507f915787bffd63a4b97911eae66a4a8993f6bcad75be"),
    5: ("49e275d467abf113773f1e0ab7819046575279128b1a3367e8b566c9ff301953",
        "9d269960ea21e66985b514737ff583657fe465d1f5717bdf6de4eddd86c9a1f3"),
    11: ("e384114bbdad9f0d4b1218272fdd20a2898681111246c11f13290e981eb90aad",
         "8aca8a43c624b0da8f899ad1cadc6902f99d21ad4405aad120d82dd30c8370ce"),
}
V2_SHA256 = {  # session -> sha256 of its .bvh bytes + .json bytes, the default (v2), seed 0
    0: "79eb57c9e7b219fe505e6bc4ce3a811a71cf38f6d63872eed6d0be4f9415199c",
    3: "10aa800aff61e048f98c4d0364733268cff19a6a2e52fa0c89813789e87cf491",  # p3, left-handed
    6: "1336aa30d52627fa11d08964145768b38f5421424e62ee1bbd321c44f4db049a",  # test partner p6
    7: "458d48ab822f7134066e595d5a4eb9e98fcfaa7f5c64c7c0f840fd71923e140f",  # test partner p7
}


def _sha(*paths: Path) -> str:
    return hashlib.sha256(b"".join(p.read_bytes() for p in paths)).hexdigest()


@under_locked_numpy
def test_sessions_keep_their_bytes(tmp_path: Path) -> None:
    v1 = GeneratorConfig(motion="v1")
    for i, (bvh_sha, json_sha) in V1_SHA256.items():
        bvh, js = write_session(generate_session(i, 0, v1), tmp_path / "v1", i)
        assert (_sha(bvh), _sha(js)) == (bvh_sha, json_sha), f"v1 session {i} changed"
    for i, want in V2_SHA256.items():
        bvh, js = write_session(generate_session(i, 0, GeneratorConfig()), tmp_path / "v2", i)
        assert _sha(bvh, js) == want, f"default session {i} changed"


_GENERATE = """
import hashlib, sys
from pathlib import Path
from hrc_sim.envs.data import _cached_frames
from hrc_sim.human.mocap import load_session
from hrc_sim.human.mocap.generator import GeneratorConfig, generate_session, write_session
out = Path(sys.argv[1])
for i in (0, 6):
    bvh, js = write_session(generate_session(i, 0, GeneratorConfig()), out, i)
    frames, _, _ = _cached_frames(bvh, load_session)
    print(i, hashlib.sha256(bvh.read_bytes() + js.read_bytes()).hexdigest(),
          hashlib.sha256(frames.tobytes()).hexdigest())
"""


def test_every_blas_kernel_writes_the_same_sessions_and_frames(tmp_path: Path) -> None:
    """Sessions 0 and 6 and the suit frames read back from them, generated under four of
    OpenBLAS's x86-64 kernels (before the generator avoided BLAS, each kernel wrote other
    bytes)."""
    if os.uname().machine != "x86_64":
        pytest.skip("OPENBLAS_CORETYPE names x86-64 kernels")
    seen = {}
    for core in ("Prescott", "Nehalem", "Sandybridge", "Haswell"):
        env = {**os.environ, "OPENBLAS_CORETYPE": core, "HRC_SIM_CACHE": str(tmp_path / core)}
        proc = subprocess.run([sys.executable, "-c", _GENERATE, str(tmp_path / core)], env=env,
                              cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        seen[core] = proc.stdout
    assert len(set(seen.values())) == 1, seen


def test_the_key_names_the_parameters_and_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    v2 = dataset_key(200, 0, GeneratorConfig(motion="v2"))
    assert dataset_key(200, 0, GeneratorConfig()) == v2
    assert v2 != dataset_key(200, 0, GeneratorConfig(motion="v1"))
    assert v2 != dataset_key(100, 0, GeneratorConfig())
    assert GeneratorConfig().key_dict()["motion_knobs"]["leg_soft_reach"] == V2.leg_soft_reach
    monkeypatch.setattr(np, "__version__", "0.0.1")  # a set cached under another numpy misses
    assert dataset_key(200, 0, GeneratorConfig()) != v2


def test_fingerprint_is_the_content(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    for folder in (a, b):
        write_session(generate_session(6, 0, GeneratorConfig()), folder, 6)
    assert fingerprint(a) == fingerprint(b)
    ann = json.loads((b / "session_0006.json").read_text())
    ann["phases"][0]["event_s"] += 0.01
    (b / "session_0006.json").write_text(json.dumps(ann))
    assert fingerprint(a) != fingerprint(b)

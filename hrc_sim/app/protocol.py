"""What an evaluation was measured on: the ``protocol`` block of every evaluation JSON.

:func:`protocol_record` gathers the package version, the data and its content fingerprint, the
split and episodes, the reward model, the mode, the safety layer's mode and the versions of the
packages that compute the figures (:data:`PINNED`), installed and locked. Two results are
comparable when the fields of :data:`COMPARED` agree; :func:`differences` lists those that differ.
"""

from __future__ import annotations

import importlib.metadata
import platform
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import hrc_sim

LOCK = Path(__file__).resolve().parents[2] / "requirements" / "lock-py311.txt"
"""The locked install (``make setup``); absent in a wheel installed without the repository."""
PINNED = ("mujoco", "torch", "numpy")
"""The packages whose versions change the figures (physics, learner, data set bytes)."""
COMPARED = ("data.fingerprint", "split", "reward", "mode")
"""Protocol fields that must agree for two results to be compared."""
NOTED = ("episodes.count", "episodes.seed", "safety", "hrc_sim", "python",
         *(f"versions.{name}.installed" for name in PINNED))
"""Protocol fields that may differ between comparable results, marked when they do."""


def locked_versions(lock: Path = LOCK) -> dict[str, str]:
    """``name -> version`` of a pip-tools lock file's ``name==version`` lines ({} if none)."""
    try:
        lines = lock.read_text().splitlines()
    except OSError:
        return {}
    out = {}
    for line in lines:
        requirement = line.split("#", 1)[0].split(";", 1)[0].strip().rstrip("\\").strip()
        name, sep, version = requirement.partition("==")
        if sep and name and not name.startswith("-"):
            out[name.strip().lower().replace("_", "-")] = version.strip()
    return out


def installed_version(name: str) -> str | None:
    """The installed distribution's version (None: not installed)."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def versions_record(lock: Path = LOCK) -> dict[str, Any]:
    """The :data:`PINNED` packages, installed and locked, and whether all match the lock."""
    locked = locked_versions(lock)
    packages = {}
    for name in PINNED:
        have, want = installed_version(name), locked.get(name)
        packages[name] = {"installed": have, "locked": want,
                          "matches_lock": have is not None and have == want}
    try:
        where = lock.relative_to(LOCK.parents[1]).as_posix()
    except ValueError:
        where = str(lock)
    return {"lock": where if locked else None, **packages,
            "all_match_lock": all(p["matches_lock"] for p in packages.values())}


def protocol_record(data: dict[str, Any], split: str, episodes: int, available: int,
                    seed: int, reward: str, mode: str, safety: str) -> dict[str, Any]:
    """The ``protocol`` block of one evaluation: ``data`` is its data record (see
    :func:`hrc_sim.app.evaluate.data_record`), ``episodes`` of ``available`` were scored (a
    sample drawn with ``seed`` unless all), ``safety`` the safety layer's mode ("none": no
    layer)."""
    return {"hrc_sim": hrc_sim.__version__, "python": platform.python_version(),
            "data": data, "split": split,
            "episodes": {"count": int(episodes), "available": int(available),
                         "seed": int(seed)},
            "reward": reward, "mode": mode, "safety": safety, "versions": versions_record()}


def field(protocol: dict[str, Any] | None, dotted: str) -> Any:
    """A protocol field by its dotted name (``"data.fingerprint"``); None when absent."""
    value: Any = protocol
    for key in dotted.split("."):
        if not isinstance(value, dict):
            return None
        value = value.get(key)
    return value


def differences(protocols: Sequence[dict[str, Any] | None],
                fields: Sequence[str] = COMPARED) -> list[str]:
    """The ``fields`` whose values are not the same in all ``protocols``."""
    return [f for f in fields if len({repr(field(p, f)) for p in protocols}) > 1]


__all__ = ["COMPARED", "LOCK", "NOTED", "PINNED", "differences", "field", "installed_version",
           "locked_versions", "protocol_record", "versions_record"]

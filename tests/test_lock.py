"""The lock and pyproject.toml agree: every dependency of the project and of each extra is
pinned in the lock, at a version inside pyproject.toml's range (``make setup`` adds `pip check`
over what it installed)."""

from __future__ import annotations

from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from hrc_sim.app.protocol import LOCK, locked_versions

tomllib = pytest.importorskip("tomllib")  # Python 3.11+, as the lock
ROOT = Path(__file__).resolve().parents[1]


def locked() -> dict[str, Version]:
    return {name: Version(v) for name, v in locked_versions(LOCK).items()}


def declared() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        reqs += extra
    extra_pins = (ROOT / "requirements" / "lock.in").read_text().splitlines()
    reqs += [line for line in extra_pins if line.strip() and not line.startswith("#")]
    return [Requirement(r) for r in reqs]


def test_every_declared_dependency_is_pinned_inside_its_range() -> None:
    pins = locked()
    assert len(pins) > 50  # direct and transitive
    for req in declared():
        name = canonicalize_name(req.name)
        assert name in pins, f"{LOCK.name}: {req.name} is not pinned (run `make lock`)"
        assert req.specifier.contains(pins[name], prereleases=True), \
            f"{LOCK.name}: {req.name}=={pins[name]} is outside pyproject's {req} (run `make lock`)"


def test_the_lock_pins_the_cpu_torch() -> None:
    assert str(locked()["torch"]).endswith("+cpu")

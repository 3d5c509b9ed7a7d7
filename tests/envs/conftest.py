"""Fixtures of the env's tests: a fast-mode env on two hand-made sessions."""

from __future__ import annotations

import pytest

from hrc_sim.envs.packaging import PackagingEnv
from tests.envs.sessions import _session


@pytest.fixture()
def env() -> PackagingEnv:
    return PackagingEnv(reward="fixed", session_list=[_session(0), _session(1)])

"""``--policy-module SPEC``: load a user's policy (:class:`envs.user_policy.Policy`) by name.

``SPEC`` is ``PKG.MODULE:FACTORY`` (a module on ``sys.path``) or ``path/to/file.py:FACTORY``;
``FACTORY`` is called with the ``--policy-arg`` strings, in order, and must return an object
with ``reset()`` and ``act(observation, info)``. Whatever goes wrong (no such module or file,
no such factory, the import or the factory raising, an object without ``act``) is a
``ValueError`` of one line that names the spec and the problem.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from hrc_sim.envs.user_policy import Policy, check_policy


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _from_file(spec: str, path: Path) -> ModuleType:
    if not path.is_file():
        raise ValueError(f"{spec}: no such file {path}")
    digest = hashlib.sha1(str(path.resolve()).encode()).hexdigest()[:8]
    name = f"_policy_{path.stem}_{digest}"  # a file's module: a name no package has
    module_spec = importlib.util.spec_from_file_location(name, path)
    if module_spec is None or module_spec.loader is None:
        raise ValueError(f"{spec}: {path} cannot be imported as a Python module")
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module  # dataclasses and pickle look their module up there
    try:
        module_spec.loader.exec_module(module)
    except Exception as exc:
        sys.modules.pop(name, None)
        raise ValueError(f"{spec}: importing {path} raised {_one_line(exc)}") from exc
    return module


def _from_name(spec: str, name: str) -> ModuleType:
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (name == exc.name or name.startswith(exc.name + ".")):
            raise ValueError(f"{spec}: module {name} not found (on sys.path: is its package "
                             "installed, or is it a file? give path/to/file.py:FACTORY)"
                             ) from None
        raise ValueError(f"{spec}: importing {name} raised {_one_line(exc)}") from exc
    except Exception as exc:
        raise ValueError(f"{spec}: importing {name} raised {_one_line(exc)}") from exc


def load_module(spec: str) -> tuple[ModuleType, str]:
    """The module of ``spec`` and the factory's name in it."""
    where, sep, factory = spec.rpartition(":")
    if not sep or not where or not factory.isidentifier():
        raise ValueError(f"{spec}: expected PKG.MODULE:FACTORY or path/to/file.py:FACTORY")
    is_file = where.endswith(".py") or "/" in where or "\\" in where
    return (_from_file(spec, Path(where)) if is_file else _from_name(spec, where)), factory


def load_policy(spec: str, args: Sequence[str] = ()) -> Policy:
    """``FACTORY(*args)`` of ``spec``, checked to be a :class:`~envs.user_policy.Policy`."""
    module, factory = load_module(spec)
    make: Any = getattr(module, factory, None)
    if make is None:
        raise ValueError(f"{spec}: no factory {factory} in {spec.rpartition(':')[0]}")
    if not callable(make):
        raise ValueError(f"{spec}: {factory} is a {type(make).__name__}, not a callable factory")
    try:
        policy = make(*args)
    except Exception as exc:
        raise ValueError(f"{spec}: {factory}({', '.join(map(repr, args))}) raised "
                         f"{_one_line(exc)}") from exc
    return check_policy(policy, spec)


__all__ = ["load_module", "load_policy"]

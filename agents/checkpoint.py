"""Atomic save and safe load of checkpoints made of plain tensors, numbers, strings and dicts.

Everything ``agents`` saves is a nested dict of tensors and Python scalars / lists / strings, so
``torch.load(path, weights_only=True)`` reads it without unpickling arbitrary objects.
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hrc_sim.agents.errors import CheckpointError

FORMAT_VERSION = 1


def save_checkpoint(obj: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """Write ``obj`` to ``path`` atomically (temp file in the same folder, then ``os.replace``).

    A reader never sees a half-written file: either the old checkpoint or the new one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes 0600; give the mode open() would
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def load_checkpoint(path: str | os.PathLike[str], kind: str | None = None) -> dict[str, Any]:
    """Read a checkpoint with ``weights_only=True``; check its ``kind`` tag when one is given.

    Raises:
        CheckpointError: one line naming the file, when it is missing, unreadable or of the
            wrong kind.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint file does not exist")
    try:
        with warnings.catch_warnings(record=True) as caught:  # a corrupt file also warns
            warnings.simplefilter("always")
            obj = torch.load(path, map_location="cpu", weights_only=True)
        for w in caught:  # a readable file: pass its warnings on
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    except Exception as exc:  # torch raises many types for a corrupt file
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        raise CheckpointError(
            f"{path}: not a readable checkpoint ({type(exc).__name__}: {first[:120]})"
        ) from None
    if not isinstance(obj, dict):
        raise CheckpointError(f"{path}: checkpoint holds a {type(obj).__name__}, not a dict")
    if kind is not None and obj.get("kind") != kind:
        raise CheckpointError(f"{path}: checkpoint is a {obj.get('kind')!r}, expected {kind!r}")
    return obj


def rng_state_to_plain(rng: np.random.Generator) -> dict[str, Any]:
    """A numpy generator's state with its big integers as decimal strings (weights_only safe)."""
    st = rng.bit_generator.state
    return {"bit_generator": st["bit_generator"],
            "state": {k: str(v) for k, v in st["state"].items()},
            "has_uint32": int(st["has_uint32"]), "uinteger": int(st["uinteger"])}


def rng_state_from_plain(d: dict[str, Any]) -> dict[str, Any]:
    """The inverse of :func:`rng_state_to_plain`: a state to assign to ``bit_generator.state``."""
    return {"bit_generator": d["bit_generator"],
            "state": {k: int(v) for k, v in d["state"].items()},
            "has_uint32": int(d["has_uint32"]), "uinteger": int(d["uinteger"])}

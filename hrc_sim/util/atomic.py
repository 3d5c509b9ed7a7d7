"""Atomic file writes: a temporary file in the target's folder, then ``os.replace``.

Every output of hrc_sim goes through here, so a reader, or a rerun after a crash, sees the old
file or the new one, never half of one. :func:`atomic_path` gives the file the mode ``open()``
would; :func:`check_writable` refuses an impossible output before the work (docs/design.md §13).
"""

from __future__ import annotations

import errno
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    The caller writes the temporary path (by name, for libraries that only take a path; keep
    ``suffix`` the extension such a library infers the format from). On any exception the
    temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    except OSError as exc:
        raise _naming(exc, path) from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        if exc.filename not in (str(tmp), tmp):
            raise  # a library's own file, or a message of its own: as it is
        raise _naming(exc, path) from None
    finally:
        tmp.unlink(missing_ok=True)


def clear_stale(folder: str | os.PathLike[str], suffix: str = ".tmp") -> list[Path]:
    """Remove the temporary files :func:`atomic_path` left in ``folder`` when its writer was
    killed mid-write (a SIGKILL runs no cleanup); the removed paths. Only for a folder no other
    writer is working in, such as a run folder its resumed run owns."""
    gone = [p for p in Path(folder).glob(f".*{suffix}") if p.is_file()]
    for p in gone:
        p.unlink(missing_ok=True)
    return gone


def _naming(exc: OSError, path: Path) -> OSError:
    """``exc`` as an error of ``path`` (the user's file), not of a temporary file."""
    return type(exc)(exc.errno, exc.strerror or str(exc), str(path))


def check_writable(path: str | os.PathLike[str], folder: bool = False) -> Path:
    """``path`` if a command can write it: a file (or with ``folder``, a folder) whose folder
    exists and takes a new file, or can be made where the nearest existing folder above it
    takes one. Checked by creating and removing a probe file there, so a read-only file
    system, missing permission or a file in the way is found before any work.

    Raises:
        OSError: one line naming ``path`` and why it cannot be written.
    """
    path = Path(path)
    if not folder and path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "Is a directory (expected a file name)", str(path))
    if folder and path.exists() and not path.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, "Not a directory (a file is there)", str(path))
    above = path if folder else path.parent
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, f"Not a directory: {above} is a file",
                                 str(path))
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-check.", dir=above)
    except OSError as exc:
        where = "" if above == (path if folder else path.parent) else f" (in {above})"
        raise type(exc)(exc.errno, f"cannot be written{where}: {exc.strerror}",
                        str(path)) from None
    os.close(fd)
    os.unlink(probe)
    return path


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)


def write_json_atomic(path: str | os.PathLike[str], doc: Any) -> None:
    """Write ``doc`` as indented JSON to ``path`` so that a reader never sees a half-written file.

    The document is serialized before the file is created, so a value JSON cannot encode
    (a ``TypeError``) leaves no trace at all.
    """
    write_text_atomic(path, json.dumps(doc, indent=1) + "\n")


def save_figure_atomic(fig: Any, path: str | os.PathLike[str]) -> None:
    """Save a matplotlib figure to ``path`` atomically (format from its extension) and close it,
    whether or not the save succeeds, so that a failed plot leaks neither a file nor a figure."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path, suffix=Path(path).suffix or ".png") as tmp:
            fig.savefig(tmp)
    finally:
        plt.close(fig)

"""Process-wide allocator settings for long physics runs.

Fixes glibc's mmap threshold so that every block of 1 MiB or more gets its own mapping and is
returned whole on free, keeping a long physics run's resident set flat. Only commands that run
long physics loops call it: it changes allocation for the whole process. Why: docs/design.md §13.
"""

from __future__ import annotations

import ctypes

MMAP_THRESHOLD_BYTES = 1 << 20
"""Blocks of this size or more get their own mapping (glibc's static default is 128 KiB; its
dynamic one rises to 32 MiB on 64-bit)."""
_M_MMAP_THRESHOLD = -3
"""glibc's ``mallopt`` parameter number (``<malloc.h>``)."""


def pin_mmap_threshold(nbytes: int = MMAP_THRESHOLD_BYTES) -> bool:
    """Fix glibc's mmap threshold at ``nbytes`` for this process (which also stops its dynamic
    adjustment), as ``MALLOC_MMAP_THRESHOLD_=nbytes`` in the environment would; False where the
    C library is not glibc (nothing changed)."""
    if nbytes <= 0:
        raise ValueError(f"mmap threshold must be > 0 bytes, got {nbytes}")
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, nbytes))

"""Process-wide allocator settings for long physics runs (issue 16's soak).

A physics worker builds and drops a world per session (a retargeted clip, the remembered
poses: 20-50 MiB each). glibc's default mmap threshold is dynamic: after a large block is freed
it rises (up to 32 MiB), so later large temporaries are carved from the main heap between
long-lived blocks, and the heap cannot shrink when a world goes: the resident set swings by a
world or two between samples although nothing leaks (benchmarks/RESULTS.md, "Where the soak's
RSS swing comes from"). Fixing the threshold keeps every block of 1 MiB or more in its own
mapping, returned whole on free. Measured: 1,000 physics episodes, RSS within +8.2% of the
warm-up sample at every sample (RESULTS.md, the soak section).

Only the doors that run long physics loops call this (``evaluate --mode physics``, the soak's
workers): it changes allocation for the whole process, so a library constructor must not.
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

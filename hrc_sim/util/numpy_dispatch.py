"""numpy's SIMD dispatch held at x86-64-v3, so a seed makes the same data set on every x86-64
CPU (docs/design.md §6).

On an AVX-512 CPU numpy's float64 loops round otherwise and the generator would write other
sessions; ``NPY_DISABLE_CPU_FEATURES`` turns them off but is read only when numpy is imported,
so :func:`pin` runs first in ``hrc_sim/__init__.py``. Where numpy came first, :func:`pinned` says
so and the data set's key names the loops. Imports only the standard library.
"""

from __future__ import annotations

import os
import platform
import sys

ABOVE_V3 = ("X86_V4", "AVX512_ICL", "AVX512_SPR")
"""numpy's x86-64 dispatch targets above x86-64-v3 (AVX2, FMA) in the locked numpy."""
VARIABLE = "NPY_DISABLE_CPU_FEATURES"


def pin() -> None:
    """Turn numpy's loops above x86-64-v3 off for this process and its children, where numpy is
    not imported yet and the user has not set ``NPY_DISABLE_CPU_FEATURES`` themselves."""
    if platform.machine().lower() in ("x86_64", "amd64") and "numpy" not in sys.modules:
        os.environ.setdefault(VARIABLE, " ".join(ABOVE_V3))


def active_above_v3() -> tuple[str, ...]:
    """numpy's dispatch targets above x86-64-v3 that this process runs (empty where pinned, or
    where the CPU has none)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:  # another numpy layout: no claim
        return ()
    return tuple(f for f in ABOVE_V3 if __cpu_features__.get(f))


def pinned() -> bool:
    """Whether numpy runs this process's float64 loops as on an AVX2 CPU."""
    return not active_above_v3()

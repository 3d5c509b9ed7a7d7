"""hrc_sim.util.memory: the pinned mmap threshold keeps large blocks out of the heap (issue 16)."""

from __future__ import annotations

import ctypes
import subprocess
import sys

import pytest

from hrc_sim.util.memory import pin_mmap_threshold

PROBE = """
import ctypes, sys
from hrc_sim.util.memory import pin_mmap_threshold
libc = ctypes.CDLL("libc.so.6")
class Info(ctypes.Structure):
    _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                                               "usmblks", "fsmblks", "uordblks", "fordblks",
                                               "keepcost")]
libc.mallinfo2.restype = Info
libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
libc.free.argtypes = [ctypes.c_void_p]
if sys.argv[1] == "pin":
    assert pin_mmap_threshold()
libc.free(libc.malloc(8 << 20))  # glibc's dynamic threshold rises past 8 MiB on this free
before = libc.mallinfo2().hblkhd
block = libc.malloc(2 << 20)
print(libc.mallinfo2().hblkhd - before)
"""


def _glibc_with_mallinfo2() -> bool:
    try:
        return hasattr(ctypes.CDLL("libc.so.6"), "mallinfo2")
    except OSError:
        return False


@pytest.mark.skipif(not _glibc_with_mallinfo2(), reason="needs glibc >= 2.33 (mallinfo2)")
def test_a_pinned_threshold_maps_large_blocks_after_a_large_free():
    """Unpinned, a 2 MiB block after an 8 MiB free comes from the heap (the fragmentation the
    soak showed); pinned at 1 MiB it gets its own mapping."""
    mapped = {}
    for mode in ("pin", "default"):
        out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True,
                             text=True, check=True)
        mapped[mode] = int(out.stdout.split()[-1])
    assert mapped["default"] == 0
    assert mapped["pin"] >= 2 << 20


def test_a_threshold_must_be_positive():
    with pytest.raises(ValueError, match="must be > 0"):
        pin_mmap_threshold(0)

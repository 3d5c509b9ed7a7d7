"""Cut a BVH file to a span of its motion frames, keeping everything else byte for byte.

How the clips in this folder were made from the full CMU files (see README.md): the hierarchy,
the ``Frame Time`` line and each kept motion line are copied unchanged (line ends included, so a
file with mixed CRLF and LF keeps them); only the ``Frames:`` count is rewritten.

    python tests/data/cmu/trim_bvh.py SRC.bvh DST.bvh FIRST COUNT
"""

from __future__ import annotations

import re
import sys
from pathlib import Path


def trim_bvh(src: Path, dst: Path, first: int, count: int) -> None:
    """Write motion frames ``[first, first + count)`` of ``src`` to ``dst`` as a valid BVH."""
    lines = src.read_bytes().splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if line.strip().lower().startswith(b"frame time"))
    declared = re.search(rb"(?i)frames:\s*(\d+)", b"".join(lines[:k]))
    if declared is None:
        raise SystemExit(f"{src}: no 'Frames:' line")
    motion = lines[k + 1:k + 1 + int(declared.group(1))]
    if first < 0 or count < 1 or first + count > len(motion):
        raise SystemExit(f"{src}: frames {first}..{first + count} outside its {len(motion)}")
    head = [re.sub(rb"(?i)^(\s*frames:\s*)\d+", rb"\g<1>" + str(count).encode(), line)
            for line in lines[:k + 1]]
    tmp = dst.with_name(f".{dst.name}.tmp")
    tmp.write_bytes(b"".join(head + motion[first:first + count]))
    tmp.replace(dst)


if __name__ == "__main__":
    if len(sys.argv) != 5:
        raise SystemExit(__doc__.strip().splitlines()[-1].strip())
    trim_bvh(Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]))

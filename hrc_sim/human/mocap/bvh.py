"""BVH (Biovision Hierarchy) read and write, with strict, line-numbered errors.

Reading maps BVH's Y-up axes onto the world's z-up ones (``(x, y, z) -> (z, x, y)``), follows
each joint's channel order and detects the unit scale from the hip height; writing uses
centimetres and yaw-first channels, atomically. Axes, units and why our own parser:
docs/design.md §7, "BVH and clips".
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hrc_sim.human.mocap.clip import Clip
from hrc_sim.human.mocap.rotations import apply, euler_to_matrix, matmul, matrix_to_euler
from hrc_sim.human.mocap.skeleton import MocapError, Skeleton
from hrc_sim.util.atomic import write_text_atomic

P_BVH_TO_WORLD = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""world = P @ bvh: world x = BVH z, world y = BVH x, world z = BVH y."""

UNIT_SCALES: dict[str, float] = {
    "metres": 1.0,
    "centimetres": 0.01,
    "millimetres": 0.001,
    "inches": 0.0254,
    "CMU ASF units": 2.54 / 100.0 / 0.45,
}
"""Candidate unit scales (metres per file unit) for detection from the hip height."""

HIP_HEIGHT_M = 0.95
"""Typical adult hip (root) height the detection aims at."""

MAX_ABS_VALUE = 1e7
"""Largest magnitude accepted for any number in a file (10 km in millimetres): anything beyond is
a damaged file, and would overflow the forward kinematics."""

WRITE_UNIT_M = 0.01
WRITE_ORDER = "YXZ"


@dataclass
class _Joint:
    name: str
    parent: int
    line: int
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    channels: list[str] = field(default_factory=list)
    end_site: np.ndarray | None = None


def _clip_repr(text: str, limit: int = 160) -> str:
    """A message kept to one readable line (a garbled file can hold one enormous token)."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


class _Tokens:
    """Whitespace tokens of the HIERARCHY block with their 1-based line numbers."""

    def __init__(self, src: str, lines: list[str]) -> None:
        self.src = src
        self.items: list[tuple[str, int]] = []
        self.motion_line = 0
        for n, line in enumerate(lines, start=1):
            parts = line.split()
            if parts and parts[0].upper() == "MOTION":
                self.motion_line = n
                break
            self.items.extend((p, n) for p in parts)
        self.pos = 0
        self.last_line = len(lines)

    def error(self, line: int, problem: str) -> MocapError:
        return MocapError(f"{self.src}:{line}: {_clip_repr(problem)}")

    def next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            line = self.motion_line or self.last_line
            raise self.error(line, f"unexpected end of HIERARCHY while reading {what} (truncated?)")
        tok = self.items[self.pos]
        self.pos += 1
        return tok

    def expect(self, word: str) -> int:
        tok, line = self.next(repr(word))
        if tok.upper() != word.upper():
            raise self.error(line, f"expected {word!r}, found {tok!r}")
        return line

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            value = float(tok)
        except ValueError:
            raise self.error(line, f"{what}: cannot parse {tok!r} as a number") from None
        if not math.isfinite(value):
            raise self.error(line, f"{what}: non-finite value {tok!r}")
        if abs(value) > MAX_ABS_VALUE:
            raise self.error(line, f"{what}: implausible value {tok!r} (|x| > {MAX_ABS_VALUE:g})")
        return value


def _parse_hierarchy(tk: _Tokens) -> list[_Joint]:
    tk.expect("HIERARCHY")
    tok, line = tk.next("ROOT")
    if tok.upper() != "ROOT":
        raise tk.error(line, f"expected 'ROOT', found {tok!r}")
    joints: list[_Joint] = []
    name, _ = tk.next("root name")
    stack = [len(joints)]
    joints.append(_Joint(name, -1, line))
    tk.expect("{")
    while stack:
        tok, line = tk.next("joint contents or '}'")
        key = tok.upper()
        cur = joints[stack[-1]]
        if key == "OFFSET":
            cur.offset = np.array([tk.number(f"OFFSET of {cur.name}") for _ in range(3)])
        elif key == "CHANNELS":
            n_tok, n_line = tk.next("channel count")
            if not n_tok.isdigit():
                raise tk.error(n_line, f"CHANNELS of {cur.name}: bad count {n_tok!r}")
            chans = [tk.next("channel name")[0] for _ in range(int(n_tok))]
            for c in chans:
                if c.lower() not in _CHANNELS:
                    raise tk.error(n_line, f"CHANNELS of {cur.name}: unknown channel {c!r}")
            cur.channels = chans
        elif key == "JOINT":
            jname, _ = tk.next("joint name")
            if any(j.name == jname for j in joints):
                raise tk.error(line, f"duplicate joint name {jname!r}")
            stack.append(len(joints))
            joints.append(_Joint(jname, stack[-2], line))
            tk.expect("{")
        elif key == "END":
            tk.expect("Site")
            tk.expect("{")
            tk.expect("OFFSET")
            cur.end_site = np.array([tk.number(f"End Site of {cur.name}") for _ in range(3)])
            tk.expect("}")
        elif key == "}":
            stack.pop()
        else:
            raise tk.error(line, f"unexpected {tok!r} in the block of joint {cur.name!r}")
    if tk.pos != len(tk.items):
        tok, line = tk.items[tk.pos]
        raise tk.error(line, f"unexpected {tok!r} after the ROOT block (one root only)")
    return joints


_CHANNELS = {"xposition", "yposition", "zposition", "xrotation", "yrotation", "zrotation"}


def _parse_motion(src: str, lines: list[str], motion_line: int, n_channels: int
                  ) -> tuple[np.ndarray, float, int]:
    """Motion values (T, C), frame time, and the 1-based line number of the first frame."""
    if motion_line == 0:
        raise MocapError(f"{src}:{len(lines)}: no MOTION section (truncated?)")
    header: dict[str, tuple[str, int]] = {}
    n = motion_line
    while len(header) < 2:
        if n >= len(lines):
            raise MocapError(f"{src}:{len(lines)}: MOTION header incomplete (truncated?)")
        text = lines[n].strip()
        n += 1
        if not text:
            continue
        key, _, value = text.partition(":")
        key = " ".join(key.split()).lower()
        if key not in ("frames", "frame time"):
            raise MocapError(f"{src}:{n}: expected 'Frames:' and 'Frame Time:', found {text!r}")
        header[key] = (value.strip(), n)
    try:
        n_frames = int(header["frames"][0])
    except ValueError:
        raise MocapError(f"{src}:{header['frames'][1]}: bad frame count "
                         f"{header['frames'][0]!r}") from None
    try:
        frame_time = float(header["frame time"][0])
    except ValueError:
        frame_time = float("nan")
    if not frame_time > 0 or not math.isfinite(frame_time):
        raise MocapError(f"{src}:{header['frame time'][1]}: bad frame time "
                         f"{header['frame time'][0]!r}")
    fast = _well_formed_values(lines, n, n_frames, n_channels)
    if fast is not None:
        return fast[0], frame_time, fast[1]
    values, line_nos = _checked_values(src, lines, n, n_frames, n_channels, header["frames"][1])
    return values, frame_time, line_nos[0]


def _well_formed_values(lines: list[str], start: int, n_frames: int, n_channels: int
                        ) -> tuple[np.ndarray, int] | None:
    """The motion values read by numpy's C reader (the same doubles as ``float``, a third of
    the time) and the line of the first frame, where the block is well formed: ``n_frames``
    non-blank lines of ``n_channels`` finite, plausible numbers. None otherwise:
    :func:`_checked_values` then finds the fault and names its line."""
    first = next((k for k in range(start, len(lines)) if lines[k].strip()), None)
    if first is None:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            values = np.loadtxt(lines[first:], dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        return None
    if (values.shape != (n_frames, n_channels) or not np.isfinite(values).all()
            or (np.abs(values) > MAX_ABS_VALUE).any()):
        return None
    return values, first + 1


def _checked_values(src: str, lines: list[str], n: int, n_frames: int, n_channels: int,
                    frames_line: int) -> tuple[np.ndarray, list[int]]:
    """The motion values (T, C) read line by line, each fault raised with its line; and the
    1-based line number of each frame."""
    rows: list[list[str]] = []
    line_nos: list[int] = []
    for k in range(n, len(lines)):
        parts = lines[k].split()
        if not parts:
            continue
        if len(parts) != n_channels:
            last = not any(rest.strip() for rest in lines[k + 1:k + 2]) and k + 2 >= len(lines)
            raise MocapError(f"{src}:{k + 1}: {len(parts)} values, but the hierarchy declares "
                             f"{n_channels} channels{' (truncated?)' if last else ''}")
        rows.append(parts)
        line_nos.append(k + 1)
    if len(rows) < n_frames:
        raise MocapError(f"{src}:{len(lines)}: truncated: Frames: {n_frames} declared but only "
                         f"{len(rows)} motion lines")
    if len(rows) > n_frames:
        raise MocapError(f"{src}:{line_nos[n_frames]}: motion line {n_frames + 1} beyond the "
                         f"declared Frames: {n_frames}")
    if n_frames == 0:
        raise MocapError(f"{src}:{frames_line}: the clip has no frames")
    try:
        values = np.array(rows, dtype=np.float64)
    except ValueError:
        for parts, ln in zip(rows, line_nos, strict=True):
            for p in parts:
                try:
                    float(p)
                except ValueError:
                    raise MocapError(f"{src}:{ln}: cannot parse {p!r} as a number") from None
        raise
    bad = ~np.isfinite(values)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise MocapError(f"{src}:{line_nos[r]}: non-finite value {rows[r][c]!r} in channel "
                         f"{c + 1}")
    huge = np.abs(values) > MAX_ABS_VALUE
    if huge.any():
        r, c = np.argwhere(huge)[0]
        raise MocapError(f"{src}:{line_nos[r]}: implausible value {rows[r][c]!r} in channel "
                         f"{c + 1} (|x| > {MAX_ABS_VALUE:g})")
    return values.reshape(n_frames, n_channels), line_nos


def detect_unit_scale(hip_height_units: float, src: str = "<bvh>", line: int = 0) -> float:
    """Metres per file unit whose hip height is closest (in ratio) to :data:`HIP_HEIGHT_M`.

    Raises:
        MocapError: no candidate unit gives a hip height within a factor 1.6 of 0.95 m.
    """
    if not hip_height_units > 0:
        raise MocapError(f"{src}:{line}: cannot detect the unit scale: hip height "
                         f"{hip_height_units:g} units is not positive; pass scale=")
    best = min(UNIT_SCALES.values(),
               key=lambda s: abs(math.log(hip_height_units * s / HIP_HEIGHT_M)))
    if abs(math.log(hip_height_units * best / HIP_HEIGHT_M)) > math.log(1.6):
        raise MocapError(f"{src}:{line}: cannot detect the unit scale from a hip height of "
                         f"{hip_height_units:g} units; pass scale=")
    return best


def read_bvh(path: str | os.PathLike, scale: float | None = None) -> Clip:
    """Read a BVH file into a :class:`Clip` in world axes and metres.

    Args:
        path: the file.
        scale: metres per file unit; detected from the hip height when None.

    Returns:
        A clip whose skeleton is the file's own (names, parents, offsets in metres, world axes).
        ``clip.fps = 1 / Frame Time``.

    Raises:
        MocapError: ``"<file>:<line>: <problem>"`` for a truncated file, a channel count that
            does not match, a non-numeric or non-finite value, a malformed hierarchy.
    """
    src = str(path)
    if scale is not None and not (math.isfinite(scale) and scale > 0):
        raise MocapError(f"{src}:0: unit scale must be a positive number of metres per unit, "
                         f"got {scale!r}")
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise MocapError(f"{src}:0: cannot read: {e.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    lines = text.splitlines()
    tk = _Tokens(src, lines)
    joints = _parse_hierarchy(tk)
    n_channels = sum(len(j.channels) for j in joints)
    values, frame_time, first_line = _parse_motion(src, lines, tk.motion_line, n_channels)
    t = values.shape[0]

    root_line = joints[0].line
    local_b = np.empty((t, len(joints), 3, 3))
    root_b = np.tile(joints[0].offset, (t, 1))
    offsets_b = np.array([j.offset for j in joints])
    col = 0
    for k, j in enumerate(joints):
        rot_cols, order, pos = [], "", np.zeros((t, 3))
        has_pos = False
        for c in j.channels:
            axis, kind = c[0].upper(), c[1:].lower()
            if kind == "rotation":
                rot_cols.append(col)
                order += axis
            else:
                pos[:, "XYZ".index(axis)] = values[:, col]
                has_pos = True
            col += 1
        if order:
            local_b[:, k] = euler_to_matrix(np.radians(values[:, rot_cols]), order)
        else:
            local_b[:, k] = np.eye(3)
        if k == 0:
            root_b = root_b + pos
        elif has_pos:
            spread = np.ptp(pos, axis=0).max()
            if spread > 1e-4 * max(1.0, np.abs(offsets_b).max()):
                raise MocapError(f"{src}:{j.line}: joint {j.name!r} has varying position "
                                 "channels; only the root may translate")
            offsets_b[k] = offsets_b[k] + pos[0]
    if scale is None:
        scale = detect_unit_scale(float(np.median(root_b[:, 1])), src, root_line)
    p = P_BVH_TO_WORLD
    offsets_w = apply(p, offsets_b) * scale
    offsets_w[0] = 0.0
    ends = tuple((k, tuple(float(v) for v in apply(p, j.end_site) * scale))
                 for k, j in enumerate(joints) if j.end_site is not None)
    skeleton = Skeleton(tuple(j.name for j in joints), tuple(j.parent for j in joints),
                        offsets_w, ends)
    rotations = matmul(matmul(p, local_b), p.T)
    meta = {"unit_scale": float(scale), "frame_time": frame_time,
            "first_motion_line": first_line}
    return Clip(skeleton, 1.0 / frame_time, apply(p, root_b) * scale, rotations, src, root_line,
                meta)


def _hierarchy_text(sk: Skeleton, unit: float) -> list[str]:
    children: list[list[int]] = [[] for _ in sk.names]
    for c, par in sk.edges:
        children[par].append(c)
    ends = dict(sk.end_sites)
    pt = P_BVH_TO_WORLD.T
    rot = " ".join(f"{a}rotation" for a in WRITE_ORDER)
    out = ["HIERARCHY"]

    def vec(v: np.ndarray) -> str:
        return " ".join(f"{x:.6f}" for x in apply(pt, np.asarray(v, dtype=np.float64)) / unit)

    def emit(k: int, depth: int) -> None:
        pad = "\t" * depth
        head = "ROOT" if k == 0 else "JOINT"
        out.append(f"{pad}{head} {sk.names[k]}")
        out.append(f"{pad}{{")
        out.append(f"{pad}\tOFFSET {vec(sk.offsets[k])}")
        chans = f"6 Xposition Yposition Zposition {rot}" if k == 0 else f"3 {rot}"
        out.append(f"{pad}\tCHANNELS {chans}")
        for c in children[k]:
            emit(c, depth + 1)
        if not children[k]:
            out.append(f"{pad}\tEnd Site")
            out.append(f"{pad}\t{{")
            out.append(f"{pad}\t\tOFFSET {vec(ends.get(k, (0.0, 0.0, 0.0)))}")
            out.append(f"{pad}\t}}")
        out.append(f"{pad}}}")

    emit(0, 0)
    return out


def write_bvh(clip: Clip, path: str | os.PathLike) -> None:
    """Write ``clip`` as BVH in centimetres (Y up), atomically.

    The joint order of the file is the skeleton's order (it is topological, and BVH lists
    children depth-first; skeletons built here and read from BVH are depth-first already, and
    any other order is written depth-first, which ``read_bvh`` reads back in that order).

    Raises:
        MocapError: the clip holds non-finite values (nothing is written).
    """
    sk = clip.skeleton
    if not (np.isfinite(clip.root_pos).all() and np.isfinite(clip.rotations).all()):
        raise MocapError(f"{path}:0: refusing to write a clip with non-finite values")
    pt = P_BVH_TO_WORLD.T
    root = apply(pt, clip.root_pos) / WRITE_UNIT_M
    local_b = matmul(matmul(pt, clip.rotations), P_BVH_TO_WORLD)
    angles = np.degrees(matrix_to_euler(local_b, WRITE_ORDER))
    order = _depth_first(sk)
    values = np.concatenate([root, angles[:, order].reshape(clip.n_frames, -1)], axis=1)
    text = "\n".join(_hierarchy_text(_reorder(sk, order), WRITE_UNIT_M))
    fmt = " ".join(["%.4f"] * values.shape[1]) + "\n"
    body = "".join(fmt % tuple(r) for r in values.tolist())
    header = f"{text}\nMOTION\nFrames: {clip.n_frames}\nFrame Time: {1.0 / clip.fps:.8f}\n"
    write_text_atomic(path, header + body)


def _depth_first(sk: Skeleton) -> list[int]:
    children: list[list[int]] = [[] for _ in sk.names]
    for c, par in sk.edges:
        children[par].append(c)
    order: list[int] = []
    stack = [0]
    while stack:
        k = stack.pop()
        order.append(k)
        stack.extend(reversed(children[k]))
    return order


def _reorder(sk: Skeleton, order: list[int]) -> Skeleton:
    if order == list(range(sk.n_joints)):
        return sk
    new_index = {old: new for new, old in enumerate(order)}
    parents = tuple(-1 if sk.parents[o] < 0 else new_index[sk.parents[o]] for o in order)
    ends = tuple((new_index[j], off) for j, off in sk.end_sites)
    return Skeleton(tuple(sk.names[o] for o in order), parents, sk.offsets[order], ends)

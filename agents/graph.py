"""Skeleton bone graph -> ST-GCN spatial-partition adjacency (Yan et al. 2018, §3.3/§3.4).

Each joint's neighbourhood is split in three partitions (the joint itself, neighbours closer to
the ``center`` joint, neighbours farther); ``A[k, i, j]`` is the weight with which joint ``j``
reaches joint ``i`` through partition ``k``, and the partitions sum to one normalised graph
(``"mean"`` or ``"symmetric"``). The construction: docs/design.md §16.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Literal

import numpy as np

from hrc_sim.agents.errors import GraphError

ROOT, CENTRIPETAL, CENTRIFUGAL = 0, 1, 2
NUM_PARTITIONS = 3


def validate_parents(parents: Sequence[int]) -> None:
    """Check that ``parents`` describes one tree (one root ``-1``, indices in range, no cycle).

    Raises:
        GraphError: naming the first problem found.
    """
    n = len(parents)
    if n == 0:
        raise GraphError("parents: the skeleton has no joints")
    roots = [j for j, p in enumerate(parents) if p == -1]
    if len(roots) != 1:
        raise GraphError(f"parents: expected exactly one root (-1), found {len(roots)}")
    for j, p in enumerate(parents):
        if int(p) != p or not (p == -1 or 0 <= p < n) or p == j:
            raise GraphError(f"parents[{j}] = {p} is not a valid parent index for {n} joints")
    for j in range(n):  # walk up from every joint; a cycle never reaches the root
        seen, k = 0, j
        while parents[k] != -1:
            k = parents[k]
            seen += 1
            if seen > n:
                raise GraphError(f"parents: joint {j} lies on a cycle, not a tree")


def edges_from_parents(parents: Sequence[int]) -> list[tuple[int, int]]:
    """The bones as (parent, child) pairs, in joint order."""
    validate_parents(parents)
    return [(int(p), j) for j, p in enumerate(parents) if p != -1]


def hop_distances(parents: Sequence[int], center: int) -> np.ndarray:
    """Number of bones between every joint and ``center``: int array of shape (J,)."""
    validate_parents(parents)
    n = len(parents)
    if not 0 <= center < n:
        raise GraphError(f"center joint {center} is out of range for {n} joints")
    nbrs: list[list[int]] = [[] for _ in range(n)]
    for p, c in edges_from_parents(parents):
        nbrs[p].append(c)
        nbrs[c].append(p)
    dist = np.full(n, -1, dtype=np.int64)
    dist[center] = 0
    queue = deque([center])
    while queue:
        i = queue.popleft()
        for j in nbrs[i]:
            if dist[j] < 0:
                dist[j] = dist[i] + 1
                queue.append(j)
    return dist


def normalized_graph(
    parents: Sequence[int], normalization: Literal["mean", "symmetric"] = "mean"
) -> np.ndarray:
    """Normalised bone graph with self loops, shape (J, J): the sum of the three partitions."""
    validate_parents(parents)
    n = len(parents)
    a = np.eye(n, dtype=np.float64)
    for p, c in edges_from_parents(parents):
        a[p, c] = a[c, p] = 1.0
    deg = a.sum(axis=1)
    if normalization == "mean":
        return a / deg[:, None]
    if normalization == "symmetric":
        d = 1.0 / np.sqrt(deg)
        return d[:, None] * a * d[None, :]
    raise GraphError(f"normalization must be 'mean' or 'symmetric', not {normalization!r}")


def spatial_adjacency(
    parents: Sequence[int],
    center: int,
    normalization: Literal["mean", "symmetric"] = "mean",
) -> np.ndarray:
    """The ST-GCN spatial-partition adjacency of a skeleton tree.

    Args:
        parents: parent index of each joint, ``-1`` for the root; length J.
        center: the joint that stands for the body's centre (e.g. the hips).
        normalization: ``"mean"`` (rows of the summed graph sum to 1) or ``"symmetric"``.

    Returns:
        float32 array of shape (3, J, J): partitions root, centripetal, centrifugal, with
        ``A[k, i, j]`` the weight of joint ``j`` in joint ``i``'s output (see module docstring).
    """
    ahat = normalized_graph(parents, normalization)
    dist = hop_distances(parents, center)
    n = len(parents)
    out = np.zeros((NUM_PARTITIONS, n, n), dtype=np.float64)
    nz = np.argwhere(ahat != 0.0)
    for i, j in nz:
        if dist[j] == dist[i]:
            k = ROOT
        elif dist[j] < dist[i]:
            k = CENTRIPETAL
        else:
            k = CENTRIFUGAL
        out[k, i, j] = ahat[i, j]
    return out.astype(np.float32)

"""The skeleton graph of ``hrc_sim.agents.graph``: the ST-GCN 3-partition adjacency."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_sim.agents import GraphError, spatial_adjacency
from hrc_sim.agents.graph import normalized_graph
from tests.agents.agent_data import SKELETON


def test_adjacency_partitions_of_a_three_joint_chain():
    a = spatial_adjacency([-1, 0, 1], center=0)  # 0 - 1 - 2, distances 0, 1, 2
    assert a.shape == (3, 3, 3) and a.dtype == np.float32
    np.testing.assert_allclose(a[0], np.diag([1 / 2, 1 / 3, 1 / 2]), rtol=1e-6)
    # centripetal: out joint i gathers from its neighbour nearer the centre
    np.testing.assert_allclose(a[1], [[0, 0, 0], [1 / 3, 0, 0], [0, 1 / 2, 0]], rtol=1e-6)
    # centrifugal: from the neighbour farther from the centre
    np.testing.assert_allclose(a[2], [[0, 1 / 2, 0], [0, 0, 1 / 3], [0, 0, 0]], rtol=1e-6)
    np.testing.assert_allclose(a.sum(0).sum(1), 1.0, rtol=1e-6)  # rows of the sum sum to 1

    mid = spatial_adjacency([-1, 0, 1], center=1)  # distances 1, 0, 1
    np.testing.assert_allclose(mid[1], [[0, 1 / 2, 0], [0, 0, 0], [0, 1 / 2, 0]], rtol=1e-6)
    np.testing.assert_allclose(mid[2], [[0, 0, 0], [1 / 3, 0, 1 / 3], [0, 0, 0]], rtol=1e-6)

    sym = spatial_adjacency([-1, 0, 1], center=0, normalization="symmetric")
    np.testing.assert_allclose(sym.sum(0), normalized_graph([-1, 0, 1], "symmetric"), rtol=1e-6)
    assert sym[1, 1, 0] == pytest.approx(1 / np.sqrt(3 * 2))  # 1 / sqrt(d_1 d_0)


def test_adjacency_of_the_skeleton_is_a_consistent_partition():
    a = spatial_adjacency(SKELETON, center=0)
    ahat = normalized_graph(SKELETON)
    np.testing.assert_allclose(a.sum(0), ahat, rtol=1e-6)
    assert np.count_nonzero(a[0]) == len(SKELETON)  # a tree: only self loops are "root"
    # every bone is centripetal one way and centrifugal the other; partitions never overlap
    np.testing.assert_array_equal(a[1] > 0, (a[2] > 0).T)
    assert np.all((a > 0).sum(0) == (ahat > 0))
    assert np.count_nonzero(a[1]) == len(SKELETON) - 1  # one parent per non-root joint


@pytest.mark.parametrize("parents, msg", [
    ([-1, 2, 1], "cycle"), ([-1, -1, 0], "exactly one root"), ([-1, 5], "not a valid parent"),
])
def test_bad_skeletons_give_a_clear_error(parents, msg):
    with pytest.raises(GraphError, match=msg):
        spatial_adjacency(parents, center=0)
    with pytest.raises(GraphError, match="out of range"):
        spatial_adjacency([-1, 0], center=7)

"""The compiled grid labelling gives scipy's connected components, numbered by first cell."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from demos_ros.core import grid_kernels
from demos_ros.core.synthesis.elevation_graph import _MOVES, _UNDIRECTED, _edges, _label


def _scipy_label(edges, nodes):
    """The sparse-matrix labelling the kernel replaced: components of the undirected graph, renumbered
    0.. in the row-major order of their first node."""
    _, H, W = edges.shape
    src, dst = [], []
    for k in _UNDIRECTED:
        s = np.flatnonzero(edges[k])
        src.append(s)
        dst.append(s + _MOVES[k, 0] * W + _MOVES[k, 1])
    src, dst = np.concatenate(src), np.concatenate(dst)
    adj = coo_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(H * W, H * W)).tocsr()
    _, lab = connected_components(adj, directed=False)
    flat = nodes.ravel()
    ids, first = np.unique(lab[flat], return_index=True)
    order = np.argsort(np.flatnonzero(flat)[first])
    remap = np.full(lab.max() + 1, -1, dtype=np.int32)
    remap[ids[order]] = np.arange(len(ids), dtype=np.int32)
    return np.where(flat, remap[lab], -1).astype(np.int32).reshape(H, W)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("corner_cut", [False, True])
def test_label_grid_is_scipys_components_numbered_by_first_cell(seed, corner_cut):
    rng = np.random.default_rng(seed)
    H, W = rng.integers(5, 40, 2)
    nodes = rng.random((H, W)) < rng.uniform(0.3, 0.8)
    height = np.round(rng.normal(0.0, 0.1, (H, W)), 2)
    edges = _edges(nodes, height, 0.1, no_corner_cut=corner_cut)
    got = _label(edges, nodes)
    np.testing.assert_array_equal(got, _scipy_label(edges, nodes))
    assert got.dtype == np.int32 and (got[~nodes] == -1).all() and (got[nodes] >= 0).all()


def test_label_grid_of_no_node_and_of_isolated_nodes():
    nodes = np.zeros((3, 4), bool)
    edges = np.zeros((8, 3, 4), bool)
    assert (grid_kernels.label_grid(edges, nodes, _MOVES, _UNDIRECTED) == -1).all()
    nodes[0, 3] = nodes[2, 0] = True                     # no edges: one component each, by first cell
    lab = grid_kernels.label_grid(edges, nodes, _MOVES, _UNDIRECTED)
    assert lab[0, 3] == 0 and lab[2, 0] == 1 and (lab[~nodes] == -1).all()

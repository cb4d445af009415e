"""Compiled loops over 2-D cell grids (numba), for the elevation graph's region labelling.

* :func:`label_grid` -- connected components of a grid graph whose edges are given per cell
  and move, numbered by their first cell in row-major order: what
  ``scipy.sparse.csgraph.connected_components`` and a renumbering gave, without building a
  sparse matrix (about half a millisecond of scipy per labelling on a 40 x 40 grid, three per graph).

Compiled on first use and cached (``cache=True``), like :mod:`demos_ros.core.point_kernels`;
``warm_up`` compiles or loads it.
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["label_grid", "warm_up"]


@njit(cache=True, nogil=True, boundscheck=False)
def label_grid(edges, nodes, moves, undirected):
    """(H, W) int32 component id of every ``nodes`` cell (-1 elsewhere), ids 0, 1, ... in the
    row-major order of each component's first cell.

    ``edges`` (M, H, W) bool: an edge from cell (i, j) to (i + moves[k, 0], j + moves[k, 1]) where
    ``edges[k, i, j]``; only the moves ``undirected`` (indices into ``moves``) are read, each edge
    taken both ways (one direction of each undirected edge, as a symmetric grid graph has them)."""
    H, W = nodes.shape
    lab = np.full((H, W), -1, np.int32)
    queue = np.empty(H * W, np.int64)
    nxt = 0
    for s in range(H * W):
        si, sj = s // W, s % W
        if not nodes[si, sj] or lab[si, sj] >= 0:
            continue
        lab[si, sj] = nxt
        head, tail = 0, 1
        queue[0] = s
        while head < tail:
            u = queue[head]
            head += 1
            ui, uj = u // W, u % W
            for m in undirected:
                di, dj = moves[m, 0], moves[m, 1]
                # to u + move along the edge at u, to u - move along the edge at u - move
                for vi, vj, ei, ej in ((ui + di, uj + dj, ui, uj), (ui - di, uj - dj, ui - di, uj - dj)):
                    if 0 <= vi < H and 0 <= vj < W and edges[m, ei, ej] and lab[vi, vj] < 0:
                        lab[vi, vj] = nxt
                        queue[tail] = vi * W + vj
                        tail += 1
        nxt += 1
    return lab


def warm_up() -> None:
    """Compile (or load from the cache) the kernels."""
    label_grid(np.zeros((8, 2, 2), bool), np.ones((2, 2), bool), np.zeros((8, 2), np.int64), np.arange(4))

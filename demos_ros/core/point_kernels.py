"""Compiled single-thread loops over the points of a cloud (numba), for the per-cloud passes
that numpy can only write as many whole-array passes and scatters.

Each kernel is one or two loops over the N points, with the arithmetic of the numpy
expressions it replaces, operation for operation (IEEE float32 / float64 as numpy rounds them,
no fast-math), so the results are equal bit for bit; ``test/test_point_kernels.py`` checks
each one against that numpy composition.  Callers (``perception.cloud``,
``synthesis.elevation_graph``) keep the arrays' meaning; the kernels only make them.

* :func:`split_xyz` -- an (N, 3) cloud as three contiguous columns, and whether it is finite:
  ``synthesis.synthesiser.prepare_scene_stages``.
* :func:`voxel_last` -- one point per occupied voxel (the last one), from a bit per voxel:
  ``perception.cloud.voxel_downsample_indices``.
* :func:`gather_xyz` -- the three columns at a set of indices, in one loop.
* :func:`grid_order` -- the counting sort of points by 2-D index cell (stable, as numpy's
  radix ``argsort(kind="stable")``) and the cells' start offsets: ``perception.cloud.build_grid_index``.
* :func:`bin_tops` -- elevation-graph cells of the points, each cell's highest z, point count
  and top-surface count: ``ElevationGraph.build_stages``.
* :func:`cell_extents` -- per cell the x / y extent of the points off the floor band in blocked
  cells: ``elevation_graph._blocked_boxes``.

Compiled on first use and cached next to this file (``cache=True``; ≈ 3.5 s for all of them
once per installation, a fraction of a second to load afterwards; ``NUMBA_CACHE_DIR`` moves the
cache); ``warm_up`` compiles or loads them all, e.g. before a node's timer starts.  Costs:
``bench/tick.py`` (its stage profile: a 300 k-point cloud prepared in ≈ 10 ms, 28 ms in numpy).
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["bin_tops", "cell_extents", "gather_xyz", "grid_order", "split_xyz", "voxel_last", "warm_up"]

_JIT = dict(cache=True, nogil=True, fastmath=False, boundscheck=False)


@njit(**_JIT)
def voxel_last(x, y, z, inv, kmin, dims):
    """(N',) int32 indices, increasing, of the last point of each occupied voxel.

    x, y, z (N,) float32 finite; ``inv`` float32 1 / voxel size; ``kmin`` (3,) float32 and
    ``dims`` (3,) int64 the smallest key and the key count along y, x, z (the key order of
    the linear voxel key, at most 2**31 cells).  Key of a point along an axis: floor(a * inv) -
    kmin in float32, exact whole numbers below 2**24.  One backward pass over the points with
    one bit per voxel (dims.prod() / 8 bytes, 150 kB for a room at 5 cm): the first point met
    going backwards is the voxel's last."""
    n = x.shape[0]
    nx, nz = dims[1], dims[2]
    seen = np.zeros((dims[0] * nx * nz + 63) // 64, np.uint64)
    out = np.empty(n, np.int32)
    m = 0
    for i in range(n - 1, -1, -1):                   # branch-free: every index written, the new ones kept
        ky = np.int64(np.floor(y[i] * inv) - kmin[0])
        kx = np.int64(np.floor(x[i] * inv) - kmin[1])
        kz = np.int64(np.floor(z[i] * inv) - kmin[2])
        k = (ky * nx + kx) * nz + kz
        word, bit = k >> 6, np.uint64(1) << np.uint64(k & 63)
        out[m] = i
        m += (seen[word] & bit) == 0
        seen[word] |= bit
    return out[:m][::-1].copy()


@njit(**_JIT)
def gather_xyz(x, y, z, idx):
    """(x[idx], y[idx], z[idx]) for indices ``idx`` (M,) of any integer dtype, in one loop (numpy
    casts int32 indices to intp for each of the three gathers)."""
    m = idx.shape[0]
    gx = np.empty(m, x.dtype)
    gy = np.empty(m, y.dtype)
    gz = np.empty(m, z.dtype)
    for k in range(m):
        i = idx[k]
        gx[k], gy[k], gz[k] = x[i], y[i], z[i]
    return gx, gy, gz


@njit(**_JIT)
def grid_order(cid, n_cells):
    """(order (N,) int64, start (n_cells + 1,) int64) of points with cell ids ``cid`` (N,) in
    [0, n_cells): ``order`` sorts them by cell, ties in input order (a stable sort), and cell c
    holds ``order[start[c]:start[c + 1]]``."""
    n = cid.shape[0]
    start = np.zeros(n_cells + 1, np.int64)
    for i in range(n):
        start[cid[i] + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cid[i]
        order[fill[c]] = i
        fill[c] += 1
    return order, start


@njit(**_JIT)
def split_xyz(pts):
    """(x, y, z, finite): contiguous (N,) copies of the columns of ``pts`` (N, 3), in its dtype,
    and whether every coordinate is finite -- one pass for three column copies and a
    finiteness test."""
    n = pts.shape[0]
    x = np.empty(n, pts.dtype)
    y = np.empty(n, pts.dtype)
    z = np.empty(n, pts.dtype)
    finite = True
    for p in range(n):
        a, b, c = pts[p, 0], pts[p, 1], pts[p, 2]
        x[p], y[p], z[p] = a, b, c
        finite &= np.isfinite(a) & np.isfinite(b) & np.isfinite(c)
    return x, y, z, finite


@njit(**_JIT)
def bin_tops(x, y, z, x0, y0, c, H, W, z_max, top_band):
    """Elevation-graph binning of finite points x, y, z (N,) (float32 or float64, one dtype).

    A point is kept when z <= z_max (``z_max`` in the points' dtype, as numpy compares an array
    with a Python float) and its cell i = floor((x - x0) / c), j = floor((y - y0) / c)
    (float64) lies in the H x W grid.  Returns

    * ``flat`` (N,) int32: i W + j of each kept point, -1 for the others;
    * ``top`` (H W,) the highest z of each cell, in the points' dtype (-inf without points);
    * ``count`` (H W,) int32 points per cell;
    * ``top_count`` (H W,) int64 points per cell with z >= top - top_band (float64): the
      cell's top surface.
    """
    n = x.shape[0]
    HW = H * W
    cell = np.empty(n, np.int32)                       # flat cell, HW for the points that are not binned
    for p in range(n):                                 # branch-free: the tests are data, not jumps
        i = np.floor((np.float64(x[p]) - x0) / c)
        j = np.floor((np.float64(y[p]) - y0) / c)
        ok = (z[p] <= z_max) & (i >= 0.0) & (i < H) & (j >= 0.0) & (j < W)
        cell[p] = np.int32(i) * W + np.int32(j) if ok else HW
    top = np.full(HW + 1, -np.inf, z.dtype)
    count = np.zeros(HW + 1, np.int32)
    for p in range(n):
        f = cell[p]
        count[f] += 1
        top[f] = max(top[f], z[p])
    top_count = np.zeros(HW + 1, np.int64)
    flat = np.empty(n, np.int32)
    for p in range(n):
        f = cell[p]
        top_count[f] += np.float64(z[p]) >= np.float64(top[f]) - top_band
        flat[p] = f if f < HW else -1
    return flat, top[:HW].copy(), count[:HW].copy(), top_count[:HW].copy()


@njit(**_JIT)
def cell_extents(x, y, z, flat, blocked, z_lo, z_hi, n_cells):
    """(4, n_cells) (x_lo, y_lo, x_hi, y_hi) in the points' dtype of the points x, y, z (N,) binned
    in ``flat`` (N,) (-1: not binned) whose cell is ``blocked`` (n_cells,) and whose z is off the
    floor band (z > z_hi or z < z_lo, both in the points' dtype); (inf, inf, -inf, -inf) in cells
    without one."""
    ext = np.empty((4, n_cells + 1), x.dtype)         # column n_cells: the points that do not count
    ext[:2] = np.inf
    ext[2:] = -np.inf
    for p in range(x.shape[0]):                        # branch-free, as bin_tops
        f = flat[p]
        ok = (f >= 0) & blocked[max(f, 0)] & ((z[p] > z_hi) | (z[p] < z_lo))
        f = f if ok else n_cells
        ext[0, f] = min(ext[0, f], x[p])
        ext[1, f] = min(ext[1, f], y[p])
        ext[2, f] = max(ext[2, f], x[p])
        ext[3, f] = max(ext[3, f], y[p])
    return ext[:, :n_cells].copy()


def warm_up() -> None:
    """Compile (or load from the cache) every kernel for float32 and float64 clouds."""
    x = np.zeros(4, np.float32)
    voxel_last(x, x, x, np.float32(10.0), np.zeros(3, np.float32), np.ones(3, np.int64))
    for i in (np.zeros(2, np.int32), np.zeros(2, np.int64)):
        gather_xyz(x, x, x, i)
    grid_order(np.zeros(4, np.int32), 1)
    grid_order(np.zeros(4, np.int64), 1)
    for dt in (np.float32, np.float64):
        x, y, z, _ = split_xyz(np.zeros((4, 3), dt))
        flat, _, _, _ = bin_tops(x, y, z, 0.0, 0.0, 0.2, 2, 2, dt(1.0), 0.03)
        cell_extents(x, y, z, flat, np.ones(4, bool), dt(-0.1), dt(0.1), 4)

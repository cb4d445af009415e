"""The compiled point kernels give the numpy compositions' results bit for bit.

Each reference below is the whole-array numpy code the kernel replaced in ``perception.cloud``
and ``synthesis.elevation_graph``; the clouds are random (no spatial order), float32 and
float64, with points on cell and voxel borders, outside the grid and above the height cap.
"""
from __future__ import annotations

import numpy as np
import pytest

from demos_ros.core import point_kernels
from demos_ros.core.perception.cloud import build_grid_index, voxel_downsample_indices
from demos_ros.core.synthesis.elevation_graph import ElevationGraph, ElevationGraphConfig


def _cloud(seed: int, n: int, dtype=np.float32) -> np.ndarray:
    """Random points in a 6 x 5 x 2.5 m box, a fifth of them snapped to 5 cm (borders of cells and voxels)."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform([-1.0, -2.0, -0.1], [5.0, 3.0, 2.4], (n, 3))
    snap = rng.random(n) < 0.2
    pts[snap] = np.round(pts[snap] / 0.05) * 0.05
    return pts.astype(dtype)


# -- references: the numpy code the kernels replaced -----------------------------------------
def _voxel_reference(x, y, z, voxel):
    inv = np.float32(1.0 / voxel)
    keys, lo, dims = [], [], []
    for a in (y, x, z):
        k = a * inv
        np.floor(k, out=k)
        kmin = float(np.floor(np.float32(a.min()) * inv))
        lo.append(kmin)
        dims.append(int(float(np.floor(np.float32(a.max()) * inv))) - int(kmin) + 1)
        keys.append(k)
    lin = None
    for k, kmin, n in zip(keys, lo, dims):
        k -= np.float32(kmin)
        ki = k.astype(np.int32)
        lin = ki if lin is None else lin * np.int32(n) + ki
    ids = np.arange(len(x), dtype=np.int32)
    rep = np.empty(int(np.prod(dims)), np.int32)
    rep[lin] = ids
    return np.flatnonzero(rep[lin] == ids).astype(np.int32)


def _cell_index(a, lo, c, n):
    u = np.subtract(a, lo, dtype=np.float64)
    u /= c
    np.floor(u, out=u)
    np.clip(u, -1.0, float(n), out=u)
    return u.astype(np.int32)


def _bin_reference(pts, x0, y0, c, H, W, z_max_py, top_band):
    keep = pts[:, 2] <= z_max_py                                   # an array against a Python float
    i = _cell_index(pts[:, 0], x0, c, H)
    j = _cell_index(pts[:, 1], y0, c, W)
    keep &= (i >= 0) & (i < H) & (j >= 0) & (j < W)
    flat = i.astype(np.int64) * W + j
    fk, zk = flat[keep], pts[:, 2][keep]
    top = np.full(H * W, -np.inf, dtype=pts.dtype)
    np.maximum.at(top, fk, zk)
    count = np.bincount(fk, minlength=H * W).astype(np.int32)
    band = top.astype(np.float64) - top_band
    top_count = np.bincount(fk[zk >= band[fk]], minlength=H * W)
    return np.where(keep, flat, -1), top, count, top_count


def _extents_reference(pts, flat, blocked, z_lo_py, z_hi_py, n_cells):
    kept = flat >= 0
    zk = pts[kept, 2]
    obst = (zk > z_hi_py) | (zk < z_lo_py)
    obst &= blocked[flat[kept]]
    f = flat[kept][obst]
    rows = np.flatnonzero(kept)[obst]
    ext = np.empty((4, n_cells), dtype=pts.dtype)
    ext[:2], ext[2:] = np.inf, -np.inf
    for a in range(2):
        np.minimum.at(ext[a], f, pts[rows, a])
        np.maximum.at(ext[2 + a], f, pts[rows, a])
    return ext


# -- tests --------------------------------------------------------------------------------
@pytest.mark.parametrize("voxel", [0.05, 0.1, 0.07])
@pytest.mark.parametrize("seed", [0, 1])
def test_voxel_last_keeps_the_numpy_points(seed, voxel):
    pts = _cloud(seed, 60_000)
    x, y, z = (np.ascontiguousarray(pts[:, k]) for k in range(3))
    got = voxel_downsample_indices(x, y, z, voxel)
    want = _voxel_reference(x, y, z, voxel)
    np.testing.assert_array_equal(got, want)
    assert got.dtype == np.int32 and np.all(np.diff(got) > 0)


def test_voxel_last_of_one_voxel_is_its_last_point():
    x = np.full(5, 0.01, np.float32)
    assert voxel_downsample_indices(x, x, x, 0.05).tolist() == [4]


@pytest.mark.parametrize("cell", [0.2, 0.33])
def test_grid_order_is_the_stable_sort(cell):
    pts = _cloud(2, 40_000)
    index, order = build_grid_index(pts[:, 0].copy(), pts[:, 1].copy(), cell)
    cx = np.minimum(((pts[:, 0] - np.float32(index.x0)) * np.float32(1.0 / cell)).astype(np.int32), index.ncx - 1)
    cy = np.minimum(((pts[:, 1] - np.float32(index.y0)) * np.float32(1.0 / cell)).astype(np.int32), index.ncy - 1)
    cid = cy * index.ncx + cx
    np.testing.assert_array_equal(order, np.argsort(cid, kind="stable"))
    np.testing.assert_array_equal(np.diff(index.start), np.bincount(cid, minlength=index.ncx * index.ncy))
    assert index.start[0] == 0 and index.start[-1] == len(pts)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_bin_tops_and_extents_match_numpy(dtype):
    pts = _cloud(3, 80_000, dtype)
    x0, y0, c, H, W = -0.4, -1.2, 0.2, 24, 20                      # the grid misses part of the cloud
    z_floor, max_height, band, step = 0.0, 1.9, 0.03, 0.12
    x, y, z = (np.ascontiguousarray(pts[:, k]) for k in range(3))
    flat, top, count, top_count = point_kernels.bin_tops(x, y, z, x0, y0, c, H, W,
                                                         pts.dtype.type(z_floor + max_height), band)
    want = _bin_reference(pts, x0, y0, c, H, W, z_floor + max_height, band)
    for g, w in zip((flat, top, count, top_count), want):
        np.testing.assert_array_equal(g, w)
    assert (flat == -1).any() and (flat >= 0).any()
    blocked = np.random.default_rng(4).random(H * W) < 0.5
    dt = pts.dtype.type
    ext = point_kernels.cell_extents(x, y, z, flat, blocked, dt(z_floor - step), dt(z_floor + step), H * W)
    np.testing.assert_array_equal(ext, _extents_reference(pts, flat, blocked, z_floor - step, z_floor + step, H * W))
    assert np.isfinite(ext[0]).any() and not np.isfinite(ext[0][~blocked]).any()


def test_height_cap_is_compared_in_float32_like_numpy():
    """A float32 z just above the float64 cap but equal to it in float32 is kept, as numpy keeps it."""
    cap = 1.9000000001                                              # float32(cap) == float32(1.9)
    pts = np.array([[0.1, 0.1, 1.9], [0.1, 0.1, 0.5]], np.float32)
    flat, top, count, _ = point_kernels.bin_tops(*pts.T.copy(), 0.0, 0.0, 0.2, 1, 1, np.float32(cap), 0.03)
    assert (pts[:, 2] <= cap).all() and flat.tolist() == [0, 0] and count.tolist() == [2]
    assert top[0] == np.float32(1.9)


def test_graph_of_a_cloud_with_nan_rows_is_the_graph_of_its_finite_rows():
    pts = _cloud(5, 30_000)
    bad = pts.copy()
    bad[::97, 1] = np.nan
    cfg = ElevationGraphConfig()
    a = ElevationGraph.build(bad, (2.0, 0.5), 0.0, cfg)
    b = ElevationGraph.build(pts[np.isfinite(bad).all(1)], (2.0, 0.5), 0.0, cfg)
    for name in ("height", "count", "coverage", "cls", "blocked_box", "walkable", "component"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_split_xyz_is_the_columns_and_their_finiteness(dtype):
    pts = _cloud(6, 10_000, dtype)
    x, y, z, finite = point_kernels.split_xyz(pts)
    for k, col in enumerate((x, y, z)):
        np.testing.assert_array_equal(col, pts[:, k])
        assert col.dtype == dtype and col.flags.c_contiguous
    assert finite
    for bad in (np.nan, np.inf, -np.inf):
        worse = pts.copy()
        worse[7, 2] = bad
        assert not point_kernels.split_xyz(worse)[3]


def test_graph_from_columns_is_the_graph_from_rows():
    pts = _cloud(7, 30_000)
    cfg = ElevationGraphConfig()
    a = ElevationGraph.build(pts, (2.0, 0.5), 0.0, cfg)
    b = ElevationGraph.build(tuple(np.ascontiguousarray(pts[:, k]) for k in range(3)), (2.0, 0.5), 0.0, cfg)
    for name in ("height", "count", "coverage", "cls", "blocked_box", "clearance", "walkable", "component"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_warm_up_compiles_every_kernel():
    point_kernels.warm_up()
    for k in (point_kernels.voxel_last, point_kernels.grid_order, point_kernels.split_xyz, point_kernels.bin_tops,
              point_kernels.cell_extents):
        assert k.signatures, k

"""Scene cloud ingest (once per cloud) and exact k-nearest queries (per tick).

``SceneCloud`` does everything that can be done once per incoming cloud:

1. drops non-finite points and rejects clouds with a coordinate beyond
   ``PerceptionConfig.max_coordinate`` (a byte-order or offset error);
2. voxel down-sampling at ``PerceptionConfig.voxel_size`` (one input point is
   kept per occupied voxel; voxels are aligned to the world origin, so the
   same scene gives the same voxels in every message);
3. sorts the points into a coarse 2-D (x, y) grid, so that the points of one
   grid row segment are contiguous in memory.

A query for the k points nearest to a root then reads only the grid cells
around the root (a few contiguous slices), computes float32 squared
distances and selects with ``argpartition``.  The result is exact: the block
of cells is grown until it contains every point closer than the k-th
candidate.

Points are stored as three contiguous float32 arrays (structure of arrays).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from demos_ros.core import point_kernels
from demos_ros.core.perception.config import PerceptionConfig


class CloudError(ValueError):
    """The scene cloud given to perception is malformed."""


# ---------------------------------------------------------------------------
# pure functions


def as_soa(points=None, x=None, y=None, z=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return contiguous float32 (N,) x, y, z from an (N,3) array or three arrays."""
    if points is not None:
        if x is not None or y is not None or z is not None:
            raise CloudError("give either points (N,3) or x, y, z arrays, not both")
        pts = np.asarray(points)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise CloudError(f"points must have shape (N, 3), got {pts.shape}")
        if not np.issubdtype(pts.dtype, np.number):
            raise CloudError(f"points must be numeric, got dtype {pts.dtype}")
        return tuple(np.ascontiguousarray(pts[:, i], dtype=np.float32) for i in range(3))
    if x is None or y is None or z is None:
        raise CloudError("give points (N,3) or all three of x, y, z")
    out = tuple(np.ascontiguousarray(np.asarray(a).reshape(-1), dtype=np.float32) for a in (x, y, z))
    if not (out[0].shape == out[1].shape == out[2].shape):
        raise CloudError(
            f"x, y, z must have the same length, got {out[0].shape[0]}, {out[1].shape[0]}, {out[2].shape[0]}"
        )
    return out


def check_coordinate_range(bounds: tuple[tuple[float, float], ...], max_coordinate: float) -> None:
    """Raise CloudError when a bound ((xmin, xmax), (ymin, ymax), (zmin, zmax)) exceeds +-max_coordinate."""
    for axis, (amin, amax) in zip("xyz", bounds):
        worst = amin if abs(amin) >= abs(amax) else amax
        if not abs(worst) <= max_coordinate:
            raise CloudError(
                f"cloud has {axis} = {worst:g} m, beyond +-{max_coordinate:g} m (max_coordinate): "
                "such values come from a wrong is_bigendian flag or field offset; shift a georeferenced "
                "cloud to a local frame or raise PerceptionConfig.max_coordinate")


def voxel_downsample_indices(
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    voxel_size: float,
    dense_max_cells: int = 2**28,
    bounds: tuple[tuple[float, float], ...] | None = None,
) -> np.ndarray:
    """Indices of one point per occupied voxel of edge ``voxel_size``.

    Voxel (i, j, k) holds the points with floor(x * (1 / voxel_size)) == i
    (same for y, z; the product is taken in float32), so voxels are aligned
    to the world origin and the voxel of a point depends on that point alone.
    A voxel is represented by the **last** of its input points: a real input
    point, not a centroid (no smoothing across surfaces; at a surface border,
    e.g. a box edge, the kept point may lie up to one voxel below the top).
    The rule makes down-sampling nest: for voxel sizes v and m v (m a power
    of two, so that the float32 inverses are exact multiples) the points kept
    at m v from the points kept at v are those kept at m v from all points
    (:func:`nests`).  Uses a dense occupancy bit grid over the bounding box when
    it has at most ``dense_max_cells`` cells (one compiled backward pass,
    ``point_kernels.voxel_last``, no sort), else a sort of voxel keys; the keys are exact for every finite
    float32 cloud.  ``bounds`` ((xmin, xmax), (ymin, ymax), (zmin, zmax))
    saves a pass when known.  Returns (N',) int32 indices in increasing
    (input) order.

    Raises CloudError when a point is not finite or a coordinate times
    1 / voxel_size overflows float32 (its voxel is undefined).
    """
    (N,) = x.shape
    if N == 0:
        return np.zeros(0, np.int32)
    inv = np.float32(1.0 / voxel_size) if voxel_size > 0 else np.float32(np.inf)
    if not (math.isfinite(voxel_size) and np.isfinite(inv)):
        raise CloudError(f"voxel_size must be a positive number with a finite float32 inverse, got {voxel_size}")
    if bounds is None:
        bounds = tuple((float(a.min()), float(a.max())) for a in (x, y, z))
    lo, dims = [], []
    for axis, (amin, amax) in zip("yxz", (bounds[1], bounds[0], bounds[2])):  # key order: y, x, z
        # float32 products round monotonically: the min / max point has the min / max voxel
        with np.errstate(over="ignore", invalid="ignore"):  # inf / nan are reported below
            kmin = float(np.floor(np.float32(amin) * inv))
            kmax = float(np.floor(np.float32(amax) * inv))
        if not (math.isfinite(kmin) and math.isfinite(kmax)):
            raise CloudError(
                f"cannot voxelise {axis} in [{amin:g}, {amax:g}] at voxel_size {voxel_size:g}: "
                f"points must be finite and |{axis}| / voxel_size below the float32 maximum (3.4e38)")
        lo.append(kmin)
        dims.append(int(kmax) - int(kmin) + 1)  # exact: Python ints
    ny, nx, nz = dims
    n_cells = ny * nx * nz
    if n_cells <= dense_max_cells and max(dims) <= 2**24 and n_cells < 2**31:
        # one backward pass over the points with a bit per voxel (the first met is the last point)
        return point_kernels.voxel_last(x, y, z, inv, np.array(lo, np.float32), np.array(dims, np.int64))
    keys = []  # (N,) float32 floor(a * inv), whole numbers, per axis y, x, z
    for a in (y, x, z):
        k = a * inv
        np.floor(k, out=k)
        keys.append(k)
    key_abs_max = max(max(abs(kmin), abs(kmin + n)) for kmin, n in zip(lo, dims))
    if n_cells < 2**63 and key_abs_max < 2**62:
        lin64 = None
        for k, kmin, n in zip(keys, lo, dims):
            ki = k.astype(np.int64)  # exact: whole numbers below 2**62
            ki -= int(kmin)
            lin64 = ki if lin64 is None else lin64 * n + ki  # (N,) int64, < n_cells
        _, first_rev = np.unique(lin64[::-1], return_index=True)  # first of the reversed = last point
        return np.sort((N - 1 - first_rev).astype(np.int32))
    # keys beyond int64 (|coordinate| / voxel_size >= 2**62): sort the float32 keys themselves
    order = np.lexsort(keys[::-1])  # (N,) by y key, then x, then z; stable
    ky, kx, kz = (k[order] for k in keys)
    last = np.ones(N, bool)
    last[:-1] = (ky[1:] != ky[:-1]) | (kx[1:] != kx[:-1]) | (kz[1:] != kz[:-1])
    return np.sort(order[last].astype(np.int32))


def voxel_downsample(points: np.ndarray, voxel_size: float, dense_max_cells: int = 2**28) -> np.ndarray:
    """One point per occupied voxel of an (N, 3) cloud, in input order: float32 (N', 3).

    The voxels and the kept points are those of :func:`voxel_downsample_indices`;
    ``voxel_size`` 0 keeps every point.  The points must be finite.
    """
    pts = np.ascontiguousarray(points, dtype=np.float32)  # (N, 3)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise CloudError(f"points must have shape (N, 3), got {pts.shape}")
    if voxel_size == 0 or len(pts) == 0:
        return pts
    x, y, z = (np.ascontiguousarray(pts[:, i]) for i in range(3))
    idx = voxel_downsample_indices(x, y, z, voxel_size, dense_max_cells)  # (N',) input order
    return pts[idx]


def nests(fine: float, coarse: float) -> bool:
    """Whether down-sampling at ``coarse`` the points kept at ``fine`` keeps the points kept at
    ``coarse`` from the whole cloud: coarse = m fine with m a power of two and the float32
    inverses exact multiples (then every fine voxel lies in one coarse voxel, and the last point
    of a coarse voxel is the last point of one of its fine voxels)."""
    if not (fine > 0 and coarse > 0 and math.isfinite(fine) and math.isfinite(coarse)):
        return False
    inv_f, inv_c = np.float32(1.0 / fine), np.float32(1.0 / coarse)
    m = float(inv_f) / float(inv_c)
    return m >= 1 and m == 2.0 ** round(math.log2(m)) and np.float32(inv_c * np.float32(m)) == inv_f


class GridIndex(NamedTuple):
    """2-D (x, y) grid over points sorted by cell (row-major: cy, then cx).

    Points of cell (cy, cx) are ``start[cy*ncx + cx] : start[cy*ncx + cx + 1]``.
    """

    x0: float  # world x of the grid's lower edge
    y0: float  # world y of the grid's lower edge
    cell: float  # cell edge (m)
    ncx: int
    ncy: int
    start: np.ndarray  # (ncx*ncy + 1,) int64 cumulative counts


def choose_index_cell(n: int, area_xy: float, k: int) -> float:
    """Grid cell edge (m) of about a third of the expected radius of k neighbours."""
    density = n / max(area_xy, 1e-6)  # points per m^2 of (x, y) footprint
    r_k = math.sqrt(k / (math.pi * density))
    return float(min(max(r_k / 3.0, 0.02), 10.0))


def build_grid_index(
    x: np.ndarray, y: np.ndarray, cell: float, max_cells: int = 4_000_000
) -> tuple[GridIndex, np.ndarray]:
    """Build the grid; return (index, order) where ``x[order]`` is cell-sorted."""
    (N,) = x.shape
    x0, y0 = float(x.min()), float(y.min())
    span_x, span_y = float(x.max()) - x0, float(y.max()) - y0
    while (math.floor(span_x / cell) + 1) * (math.floor(span_y / cell) + 1) > max_cells:
        cell *= 1.5
    ncx = math.floor(span_x / cell) + 1
    ncy = math.floor(span_y / cell) + 1
    inv = np.float32(1.0 / cell)
    cx = ((x - np.float32(x0)) * inv).astype(np.int32)
    np.minimum(cx, ncx - 1, out=cx)
    cy = ((y - np.float32(y0)) * inv).astype(np.int32)
    np.minimum(cy, ncy - 1, out=cy)
    cid = cy * np.int32(ncx)
    cid += cx  # (N,) cell id, row-major
    order, start = point_kernels.grid_order(cid, ncx * ncy)  # a counting sort: stable, O(N + cells)
    return GridIndex(x0, y0, cell, ncx, ncy, start), order


def grid_block_slices(index: GridIndex, rx: float, ry: float, R: int) -> tuple[list[tuple[int, int]], bool]:
    """Contiguous point ranges of the cells within R cells (Chebyshev) of the root's cell.

    Every point outside the block is farther than ``R * cell`` from (rx, ry)
    in x or y.  Returns (ranges, covers_all) where covers_all says the block
    holds the whole grid.
    """
    c = index.cell
    cx0 = math.floor((rx - index.x0) / c)
    cy0 = math.floor((ry - index.y0) / c)
    xa, xb = max(cx0 - R, 0), min(cx0 + R, index.ncx - 1)
    ya, yb = max(cy0 - R, 0), min(cy0 + R, index.ncy - 1)
    covers_all = cx0 - R <= 0 and cx0 + R >= index.ncx - 1 and cy0 - R <= 0 and cy0 + R >= index.ncy - 1
    if xa > xb or ya > yb:
        return [], covers_all
    start = index.start
    ncx = index.ncx
    if xa == 0 and xb == ncx - 1:  # full rows: one contiguous range
        return [(int(start[ya * ncx]), int(start[yb * ncx + ncx]))], covers_all
    ranges = []
    for cy in range(ya, yb + 1):  # loop over grid rows (<= 2R+1), not points
        s, e = int(start[cy * ncx + xa]), int(start[cy * ncx + xb + 1])
        if e > s:
            ranges.append((s, e))
    return ranges, covers_all


# ---------------------------------------------------------------------------
# state: one ingested cloud


class Neighbours(NamedTuple):
    """k nearest points of one query, in no particular order."""

    x: np.ndarray  # (k,) float32
    y: np.ndarray  # (k,) float32
    z: np.ndarray  # (k,) float32
    d2: np.ndarray  # (k,) float32 squared distance to the root
    radius: float  # distance of the k-th nearest point; inf when the cloud has < k points


class SceneCloud:
    """One scene cloud, down-sampled and indexed for per-tick k-nearest queries.

    Build it once per incoming cloud (``SceneCloud.from_points(pts, cfg)``),
    then query it every tick.  ``x, y, z`` are the kept points (float32,
    contiguous, sorted by index cell); ``n_input`` is the number of points
    given, ``n_finite`` those that were finite.  Non-finite points are
    dropped; a finite coordinate beyond ``cfg.max_coordinate`` rejects the
    whole cloud (CloudError): it is a decoding error, not a scene point.
    """

    def __init__(self, x: np.ndarray, y: np.ndarray, z: np.ndarray, cfg: PerceptionConfig | None = None):
        cfg = cfg if cfg is not None else PerceptionConfig()
        x, y, z = as_soa(x=x, y=y, z=z)
        (N,) = x.shape
        self.cfg = cfg
        self.n_input = N
        bounds = None
        if N:
            # min/max propagate NaN and show inf: a free finiteness check
            bounds = tuple((float(a.min()), float(a.max())) for a in (x, y, z))
            if not all(math.isfinite(v) for b in bounds for v in b):
                keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
                x, y, z = x[keep], y[keep], z[keep]
                bounds = tuple((float(a.min()), float(a.max())) for a in (x, y, z)) if keep.any() else None
        if bounds is not None:
            check_coordinate_range(bounds, cfg.max_coordinate)
        self.n_finite = x.shape[0]
        if cfg.voxel_size > 0 and x.shape[0]:
            idx = voxel_downsample_indices(x, y, z, cfg.voxel_size, cfg.voxel_dense_max_cells, bounds)
            x, y, z = point_kernels.gather_xyz(x, y, z, idx)
        (n,) = x.shape
        if n:
            area = max(float(x.max()) - float(x.min()), 1e-3) * max(float(y.max()) - float(y.min()), 1e-3)
            cell = cfg.index_cell_size or choose_index_cell(n, area, cfg.K2)
            self.index, order = build_grid_index(x, y, cell)
            x, y, z = point_kernels.gather_xyz(x, y, z, order)
            # initial block half-width (cells) expected to hold K2 points
            density = n / area
            r_k2 = math.sqrt(min(cfg.K2, n) / (math.pi * density))
            self._R0 = max(1, math.ceil(r_k2 / self.index.cell))
        else:
            self.index = None
            self._R0 = 1
        self.x, self.y, self.z = x, y, z

    @classmethod
    def from_points(cls, points, cfg: PerceptionConfig | None = None) -> "SceneCloud":
        """Ingest an (N,3) array (any float dtype)."""
        x, y, z = as_soa(points=points)
        return cls(x, y, z, cfg)

    def __len__(self) -> int:
        return self.x.shape[0]

    @property
    def points(self) -> np.ndarray:
        """Kept points as a new (N,3) float32 array (for display and tests)."""
        return np.stack([self.x, self.y, self.z], axis=1)

    def knn(self, root, k: int) -> Neighbours:
        """The k points nearest to ``root`` (3,) (all points when fewer than k).

        Exact up to float32 rounding of squared distances; ties at the k-th
        distance are broken arbitrarily.
        """
        rx, ry, rz = (float(v) for v in root)
        n = len(self)
        if n == 0 or k <= 0:
            e = np.zeros(0, np.float32)
            return Neighbours(e, e, e, e, math.inf)
        k_eff = min(k, n)
        cell = self.index.cell
        R = self._R0
        while True:
            ranges, covers_all = grid_block_slices(self.index, rx, ry, R)
            count = sum(e - s for s, e in ranges)
            if count < k_eff and not covers_all:
                R *= 2
                continue
            if covers_all:
                cx, cy, cz = self.x, self.y, self.z
            elif len(ranges) == 1:
                s, e = ranges[0]
                cx, cy, cz = self.x[s:e], self.y[s:e], self.z[s:e]
            else:
                cx = np.concatenate([self.x[s:e] for s, e in ranges])
                cy = np.concatenate([self.y[s:e] for s, e in ranges])
                cz = np.concatenate([self.z[s:e] for s, e in ranges])
            d2 = cx - np.float32(rx)
            d2 *= d2
            t = cy - np.float32(ry)
            t *= t
            d2 += t
            np.subtract(cz, np.float32(rz), out=t)
            t *= t
            d2 += t  # (n_cand,) float32 squared distances
            if d2.shape[0] > k_eff:
                sel = np.argpartition(d2, k_eff - 1)[:k_eff]
                kth = float(d2[sel].max())
            else:
                sel = None
                kth = float(d2.max())
            if covers_all or kth <= (R * cell) ** 2:
                break
            # every point within sqrt(kth) of the root lies in the larger block
            R = max(R + 1, math.ceil(math.sqrt(kth) / cell))
        if sel is not None:
            cx, cy, cz, d2 = cx[sel], cy[sel], cz[sel], d2[sel]
        radius = math.sqrt(kth) if k_eff == k else math.inf
        return Neighbours(cx, cy, cz, d2, radius)

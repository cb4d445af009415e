"""Scanned-looking test scenes as point clouds: a floor patch and box surfaces."""
import numpy as np


def floor_cloud(x=(-1.5, 7.0), y=(-1.0, 1.0), step=0.02, z=0.0) -> np.ndarray:
    """(N, 3) grid of points on the plane z over the x, y ranges."""
    gx, gy = np.meshgrid(np.arange(*x, step), np.arange(*y, step), indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], -1)


def box_surface_cloud(lo, hi, step=0.02) -> np.ndarray:
    """(N, 3) points on the top and the four sides of an axis-aligned box (a scanned piece of furniture)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    xs, ys, zs = (np.arange(lo[i], hi[i] + 1e-9, step) for i in range(3))
    top = np.stack(np.meshgrid(xs, ys, [hi[2]], indexing="ij"), -1).reshape(-1, 3)
    sx = np.stack(np.meshgrid([lo[0], hi[0]], ys, zs, indexing="ij"), -1).reshape(-1, 3)
    sy = np.stack(np.meshgrid(xs, [lo[1], hi[1]], zs, indexing="ij"), -1).reshape(-1, 3)
    return np.concatenate([top, sx, sy])

"""BEV Elevation Perception (BEP, paper §3.2): elevation map around the root.

Conventions (world frame REP-103, z up; yaw psi = body heading):

* Axes: heading-aligned (default) u = forward = (cos psi, sin psi),
  v = left = (-sin psi, cos psi); world-aligned u = +x, v = +y.  Offsets
  d = p - root are projected: u = d . forward, v = d . left.
* Square: side S centred on the root, cell c = S / M.  Bin (a, b) with
  a = floor((u + S/2) / c), b = floor((v + S/2) / c), 0 <= a, b < M, covers
  u in [-S/2 + a c, -S/2 + (a+1) c) and likewise for v (half-open; a point
  on an edge belongs to the bin above it; values within 1e-9 bins below an
  edge count as on it).  With odd M the root is at the centre of bin
  (M // 2, M // 2).
* Padding ring (paper: L3 = M + 2): points with a or b outside [0, M) go to
  the ring, which is discarded.  That is exactly "points outside the square
  are ignored"; the ring is not materialised.
* Virtual top-down camera: a horizontal plane at z_cam = z_root + camera_offset.
  BEV depth of a point D = z_cam - z (positive below the camera).
  Points above the plane: those with z > z_cam + clearance are ignored
  (ceilings, lamps, lintels cannot blind the map); those with
  z_cam < z <= z_cam + clearance are obstacles at head height and get D = 0.
* Bin depth D = min over the bin's points (the highest surface); elevation
  B = C0 - D, so B <= C0.  Empty bins: D = empty_depth
  (B = C0 - empty_depth) and mask False.

Map layout: ``bep[..., a, b]``: a = forward (or world +x) index, increasing
ahead of the body; b = left (or world +y) index, increasing to the body's
left.  For a ``nav_msgs/OccupancyGrid`` (row = grid y, column = grid x, x
fastest) with grid x = forward and grid y = left, publish ``bep[a, b]`` at
row b, column a, i.e. ``bep.T`` in row-major order.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.perception.spherical import EDGE_EPS


def bev_cells(
    d: np.ndarray, yaw: np.ndarray, S: float, M: int, heading_aligned: bool
) -> tuple[np.ndarray, np.ndarray]:
    """BEV bin (a, b) of each offset; values outside [0, M) mean the padding ring.

    d: (B, K, 3) float64 offsets; yaw: (B,).  Returns (a, b): (B, K) int64.
    """
    B, K, _ = d.shape
    dx, dy = d[..., 0], d[..., 1]  # (B, K)
    if heading_aligned:
        c = np.cos(yaw)[:, None]  # (B, 1)
        s = np.sin(yaw)[:, None]
        u = c * dx + s * dy
        v = c * dy - s * dx
    else:
        u, v = dx, dy
    scale = M / S  # 1 / cell
    off = M / 2.0 + EDGE_EPS
    a = np.floor(u * scale + off).astype(np.int64)
    b = np.floor(v * scale + off).astype(np.int64)
    return a, b


def bev_elevation(
    d: np.ndarray,
    yaw: np.ndarray,
    S: float,
    M: int,
    C0: float,
    heading_aligned: bool = True,
    camera_offset: float = 0.0,
    clearance: float = 0.9,
    empty_depth: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    """BEP elevation map B = C0 - D.

    d: (B, K, 3) float64 offsets p - root of the K2 nearest points; yaw: (B,).
    Returns elevation (B, M, M) float32 and mask (B, M, M) bool (True where
    at least one point was rendered).
    """
    B, K, _ = d.shape
    depth = np.full(B * M * M, np.inf, np.float64)  # (B*M*M,) z-buffer of D
    if K:
        a, b = bev_cells(d, yaw, S, M, heading_aligned)
        D = camera_offset - d[..., 2]  # (B, K) depth below the camera plane
        keep = (a >= 0) & (a < M) & (b >= 0) & (b < M) & (D >= -clearance)  # drop ring + high points
        np.maximum(D, 0.0, out=D)  # head-height obstacles: D = 0
        flat = (np.arange(B)[:, None] * M + a) * M + b  # (B, K) flat bin id
        np.minimum.at(depth, flat[keep], D[keep])  # scatter-min
    depth = depth.reshape(B, M, M)  # (B, M, M)
    mask = np.isfinite(depth)
    depth[~mask] = empty_depth
    return (C0 - depth).astype(np.float32), mask


def bin_centres(root, yaw: float, S: float, M: int, heading_aligned: bool = True) -> np.ndarray:
    """World (x, y) of the BEV bin centres, (M, M, 2), indexed like the map."""
    t = -S / 2 + (np.arange(M) + 0.5) * (S / M)  # (M,) body-frame coordinate
    u, v = np.meshgrid(t, t, indexing="ij")  # (M, M): u along a, v along b
    if heading_aligned:
        c, s = np.cos(yaw), np.sin(yaw)
        wx, wy = c * u - s * v, s * u + c * v
    else:
        wx, wy = u, v
    return np.stack([wx + root[0], wy + root[1]], axis=-1)

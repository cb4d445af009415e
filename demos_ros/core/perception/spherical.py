"""Spherical Angular Perception (SAP, paper §3.2): angular depth around the root.

Conventions (world frame REP-103: x forward/east, y left/north, z up; yaw
psi is the body heading, counter-clockwise from world +x about +z):

* Body-relative direction of a point p seen from the root r, d = p - r:
  forward component u = cos(psi) dx + sin(psi) dy, left component
  v = -sin(psi) dx + cos(psi) dy.
* Longitude lambda = atan2(v, u) in [-180, 180] deg: 0 = heading, +90 = body
  left, +-180 = behind.  Longitude bin i (0 <= i < L1) covers
  [-180 + i*360/L1, -180 + (i+1)*360/L1) deg, so with L1 = 36 bin 17 is
  [-10, 0) (just right of the heading), bin 18 is [0, 10) (just left of it),
  bin 0 starts directly behind; +180 deg is the same direction as -180 and
  falls in bin 0.
* Latitude phi = atan2(dz, sqrt(u^2 + v^2)) in [-90, 90] deg about world z
  (not tilted with the body).  Latitude bin j (0 <= j < L2) covers
  [-90 + j*180/L2, -90 + (j+1)*180/L2) deg; j = 0 looks straight down,
  j = L2 - 1 straight up and includes +90 deg.
* Bins are half-open [lower, upper): a point exactly on an edge belongs to
  the bin above it.  Values within 1e-9 bin widths below an edge count as on
  the edge (absorbs float64 rounding of atan2 for exactly-on-edge points).
* Poles: a point straight above or below the root (u = v = 0) has no
  longitude; it is given longitude 0 (the heading), i.e. bin L1 // 2 when L1
  is even.  A point at the root itself (d = 0) gets longitude 0 and
  latitude 0 (bin (L1 // 2, L2 // 2)) and depth 0.
* Angular depth of a bin = min |d| over its points (z-buffer).  Empty bins
  hold ``empty_depth`` and are False in the mask.

Map layout: ``sap[..., i, j]`` with i = longitude bin, j = latitude bin.
"""
from __future__ import annotations

import numpy as np

#: Fraction of a bin width below an edge that still counts as on the edge.
EDGE_EPS = 1e-9


def spherical_bins(d: np.ndarray, yaw: np.ndarray, L1: int, L2: int) -> tuple[np.ndarray, np.ndarray]:
    """Longitude and latitude bin of each offset.

    d: (B, K, 3) float64 offsets p - root; yaw: (B,) heading in radians.
    Returns (i, j): (B, K) int64 longitude and latitude bins.
    """
    B, K, _ = d.shape
    c = np.cos(yaw)[:, None]  # (B, 1)
    s = np.sin(yaw)[:, None]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]  # (B, K) each
    u = c * dx + s * dy  # forward
    v = c * dy - s * dx  # left
    h = np.hypot(u, v)  # (B, K) horizontal distance
    lon = np.arctan2(v, u)
    lon[h == 0.0] = 0.0  # poles and the root itself: longitude of the heading
    lat = np.arctan2(dz, h)  # h >= 0 so lat is in [-pi/2, pi/2]
    i = np.floor(lon * (L1 / (2.0 * np.pi)) + (L1 / 2.0 + EDGE_EPS)).astype(np.int64)
    i %= L1  # +180 deg wraps to bin 0
    j = np.floor(lat * (L2 / np.pi) + (L2 / 2.0 + EDGE_EPS)).astype(np.int64)
    np.clip(j, 0, L2 - 1, out=j)  # +90 deg belongs to the top bin
    return i, j


def spherical_depth(
    d: np.ndarray, yaw: np.ndarray, L1: int, L2: int, empty_depth: float
) -> tuple[np.ndarray, np.ndarray]:
    """SAP angular depth map (z-buffer of distances on the unit sphere).

    d: (B, K, 3) float64 offsets p - root of the K1 nearest points;
    yaw: (B,) heading (rad).  Returns depth (B, L1, L2) float32 (empty bins
    = empty_depth) and mask (B, L1, L2) bool (True where a point fell).
    """
    B, K, _ = d.shape
    depth = np.full(B * L1 * L2, np.inf, np.float64)  # (B*L1*L2,) z-buffer
    if K:
        i, j = spherical_bins(d, yaw, L1, L2)
        flat = (np.arange(B)[:, None] * L1 + i) * L2 + j  # (B, K) flat bin id
        dist = np.sqrt(np.einsum("bkc,bkc->bk", d, d))  # (B, K) |p - root|
        np.minimum.at(depth, flat.ravel(), dist.ravel())  # scatter-min
    depth = depth.reshape(B, L1, L2)  # (B, L1, L2)
    mask = np.isfinite(depth)
    depth[~mask] = empty_depth
    return depth.astype(np.float32), mask


def bin_centre_directions(yaw: float, L1: int, L2: int) -> np.ndarray:
    """World-frame unit vectors (L1, L2, 3) through the centres of the SAP bins."""
    lon = -np.pi + (np.arange(L1) + 0.5) * (2.0 * np.pi / L1) + yaw  # (L1,) world azimuth
    lat = -np.pi / 2 + (np.arange(L2) + 0.5) * (np.pi / L2)  # (L2,)
    cl = np.cos(lat)[None, :]
    out = np.empty((L1, L2, 3))
    out[..., 0] = np.cos(lon)[:, None] * cl
    out[..., 1] = np.sin(lon)[:, None] * cl
    out[..., 2] = np.broadcast_to(np.sin(lat)[None, :], (L1, L2))
    return out

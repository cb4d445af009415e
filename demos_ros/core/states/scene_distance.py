"""Scene distance functions for the anchor annotation: points (N, 3) -> distances (N,).

The annotator only needs "how far is this vertex from the scene"; these
helpers build that callable from the two scene forms the project has: a
point cloud (unsigned distance to the nearest point) and a signed distance
grid in the layout PROX ships (negative inside objects).  Any other callable
with the same signature works too, e.g. an analytic SDF of a synthetic scene.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.spatial import cKDTree

SceneDistance = Callable[[np.ndarray], np.ndarray]


class SceneDistanceError(ValueError):
    """A scene given to a distance helper is empty or malformed."""


def point_cloud_distance(
    points: np.ndarray, workers: int = 1, max_distance: float | None = None
) -> SceneDistance:
    """Distance to the nearest scene point, via a cKDTree built once here.

    ``points`` (N, 3) world coordinates.  The returned function maps (M, 3)
    query points to (M,) float64 unsigned distances.  With ``max_distance``
    (e.g. the annotation's ``contact_distance``) distances beyond it come
    back as +inf, which lets the tree stop early: several times faster for
    bodies mostly away from the scene.  A scanned cloud
    samples surfaces, so the distance of a vertex lying on a surface is at
    most about half the sample spacing: keep that spacing well below the
    contact threshold (5 cm by default; a 1-2 cm scan is fine).
    """
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise SceneDistanceError(f"point_cloud_distance: points must be (N, 3), got {P.shape}")
    if max_distance is not None and not max_distance > 0:
        raise SceneDistanceError(f"point_cloud_distance: max_distance must be > 0, got {max_distance}")
    P = P[np.isfinite(P).all(axis=1)]
    if len(P) == 0:
        raise SceneDistanceError("point_cloud_distance: the scene has no finite point")
    tree = cKDTree(P)

    def distance(q: np.ndarray) -> np.ndarray:
        Q = np.asarray(q, dtype=np.float64).reshape(-1, 3)  # (M, 3)
        if max_distance is None:
            d, _ = tree.query(Q, k=1, workers=workers)
        else:
            d, _ = tree.query(Q, k=1, workers=workers, distance_upper_bound=max_distance)
        return d

    return distance


def grid_sdf_distance(
    sdf: np.ndarray, bbox_min, bbox_max, outside_value: float = np.inf
) -> SceneDistance:
    """Signed distance by trilinear interpolation in a regular grid (PROX layout).

    ``sdf`` (D, D, D) (or (Dx, Dy, Dz)) holds the signed distance at the grid
    nodes, indexed ``sdf[ix, iy, iz]``; node ``i`` along an axis sits at
    ``bbox_min + i * (bbox_max - bbox_min) / (D - 1)`` (the PROX ``.json``
    gives ``min``, ``max`` and ``dim``).  Negative inside objects.  Queries
    outside the box return ``outside_value`` (default +inf: not in contact).
    """
    G = np.asarray(sdf, dtype=np.float64)
    if G.ndim != 3 or min(G.shape) < 2:
        raise SceneDistanceError(f"grid_sdf_distance: sdf must be a 3-D grid with dim >= 2, got {G.shape}")
    lo = np.asarray(bbox_min, dtype=np.float64).reshape(3)
    hi = np.asarray(bbox_max, dtype=np.float64).reshape(3)
    if not np.all(hi > lo):
        raise SceneDistanceError(f"grid_sdf_distance: bbox_max {hi} must exceed bbox_min {lo}")
    dims = np.array(G.shape)
    step = (hi - lo) / (dims - 1)

    def distance(q: np.ndarray) -> np.ndarray:
        Q = np.asarray(q, dtype=np.float64).reshape(-1, 3)  # (M, 3)
        u = (Q - lo) / step  # (M, 3) continuous grid index
        inside = np.all((u >= 0) & (u <= dims - 1), axis=1)
        i0 = np.clip(np.floor(u).astype(np.int64), 0, dims - 2)  # (M, 3)
        f = np.clip(u - i0, 0.0, 1.0)
        out = np.zeros(len(Q))
        for dx in (0, 1):  # 8 corners of the cell
            wx = f[:, 0] if dx else 1.0 - f[:, 0]
            for dy in (0, 1):
                wy = f[:, 1] if dy else 1.0 - f[:, 1]
                for dz in (0, 1):
                    wz = f[:, 2] if dz else 1.0 - f[:, 2]
                    out += wx * wy * wz * G[i0[:, 0] + dx, i0[:, 1] + dy, i0[:, 2] + dz]
        out[~inside] = outside_value
        return out

    return distance

"""Stateless geometry of scene primitives: analytic signed distances, footprints.

All functions are vectorised over points.  Signed distance: negative inside,
positive outside, metres.
"""
from __future__ import annotations

import numpy as np

from demos_ros.core.world.scene import Primitive, Scene


def yaw_matrix(yaw: float) -> np.ndarray:
    """(3, 3) rotation about z by ``yaw``."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def to_local(points: np.ndarray, center, yaw: float) -> np.ndarray:
    """World points (N, 3) into a primitive's local frame (N, 3)."""
    c, s = np.cos(yaw), np.sin(yaw)
    d = np.asarray(points, dtype=np.float64) - np.asarray(center, dtype=np.float64)
    x = c * d[:, 0] + s * d[:, 1]
    y = -s * d[:, 0] + c * d[:, 1]
    return np.stack([x, y, d[:, 2]], axis=1)


def box_sdf(points: np.ndarray, center, size, yaw: float = 0.0) -> np.ndarray:
    """Exact signed distance (N,) from points (N, 3) to an oriented box."""
    q = np.abs(to_local(points, center, yaw)) - 0.5 * np.asarray(size, dtype=np.float64)  # (N, 3)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return outside + inside


def cylinder_sdf(points: np.ndarray, center, size) -> np.ndarray:
    """Exact signed distance (N,) to a vertical cylinder ``size=(diam, diam, height)``."""
    d = np.asarray(points, dtype=np.float64) - np.asarray(center, dtype=np.float64)
    q = np.stack([np.hypot(d[:, 0], d[:, 1]) - 0.5 * size[0], np.abs(d[:, 2]) - 0.5 * size[2]], axis=1)
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def primitive_sdf(points: np.ndarray, prim: Primitive) -> np.ndarray:
    """Signed distance (N,) to one primitive."""
    if prim.shape == "box":
        return box_sdf(points, prim.center, prim.size, prim.yaw)
    return cylinder_sdf(points, prim.center, prim.size)


def scene_sdf_analytic(scene: Scene, points: np.ndarray) -> np.ndarray:
    """Signed distance (N,) to the union of all primitives (min over primitives)."""
    out = np.full(len(points), np.inf)
    for prim in scene.primitives():
        np.minimum(out, primitive_sdf(points, prim), out=out)
    return out


def footprint_sdf(xy: np.ndarray, prim: Primitive) -> np.ndarray:
    """Signed 2-D distance (N,) from points (N, 2) to a primitive's footprint."""
    xy = np.asarray(xy, dtype=np.float64)
    d = xy - np.asarray(prim.center[:2])
    if prim.shape == "cylinder":
        return np.hypot(d[:, 0], d[:, 1]) - 0.5 * prim.size[0]
    c, s = np.cos(prim.yaw), np.sin(prim.yaw)
    q = np.stack([np.abs(c * d[:, 0] + s * d[:, 1]), np.abs(-s * d[:, 0] + c * d[:, 1])], axis=1)
    q -= 0.5 * np.asarray(prim.size[:2])
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def primitive_aabb(prim: Primitive) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned bounds (lo (3,), hi (3,)) of a primitive."""
    cx, cy, cz = prim.center
    sx, sy, sz = prim.size
    if prim.shape == "cylinder":
        hx = hy = 0.5 * sx
    else:
        c, s = abs(np.cos(prim.yaw)), abs(np.sin(prim.yaw))
        hx = 0.5 * (c * sx + s * sy)
        hy = 0.5 * (s * sx + c * sy)
    lo = np.array([cx - hx, cy - hy, cz - 0.5 * sz])
    hi = np.array([cx + hx, cy + hy, cz + 0.5 * sz])
    return lo, hi

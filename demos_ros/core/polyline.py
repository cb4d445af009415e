"""Arc-length arithmetic on polylines (paths, trajectories, waypoint lists).

Pure numpy, vectorised over query distances.  Shapes: P points of dimension
D (2 for floor paths, 3 with heights), N query arc lengths.  Points between
vertices come from ``np.interp`` on every coordinate (one rounding rule for
every user: the planner's resampled paths, which feed the dataset, depend on
it bit for bit).
"""
from __future__ import annotations

import numpy as np


def arc_lengths(points: np.ndarray) -> np.ndarray:
    """(P, D) points -> (P,) cumulative arc length at each point, starting at 0."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)      # (P-1,)
    return np.concatenate([[0.0], np.cumsum(seg)])


def locate(cum: np.ndarray, s) -> tuple[np.ndarray, np.ndarray]:
    """Segment index (N,) and fraction along it (N,) of arc lengths ``s`` (N,).

    ``cum`` (P,) from :func:`arc_lengths`, P >= 2.  Distances are clamped to
    ``[0, cum[-1]]``; a zero-length segment gives fraction 0.
    """
    s = np.clip(np.asarray(s, dtype=np.float64), 0.0, cum[-1])
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(cum) - 2)  # (N,)
    seg = cum[i + 1] - cum[i]
    f = np.where(seg > 0, (s - cum[i]) / np.where(seg > 0, seg, 1.0), 0.0)
    return i, f


def point_at(points: np.ndarray, s, cum: np.ndarray | None = None) -> np.ndarray:
    """(N, D) points at arc lengths ``s`` (N,) along ``points`` (P >= 2, D), clamped to the ends."""
    cum = arc_lengths(points) if cum is None else cum
    s = np.atleast_1d(np.asarray(s, dtype=np.float64))
    return np.stack([np.interp(s, cum, points[:, d]) for d in range(points.shape[1])], axis=-1)


def tangent_at(points: np.ndarray, s, cum: np.ndarray | None = None) -> np.ndarray:
    """(N, D) unit direction of the segment holding each arc length ``s`` (N,)."""
    cum = arc_lengths(points) if cum is None else cum
    i, _ = locate(cum, s)
    d = points[i + 1] - points[i]
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """(M, D) points at equal arc-length steps of at most ``spacing`` along ``points`` (P, D).

    Both ends are kept (M >= 2); a polyline of zero length gives its first
    point alone (M = 1).
    """
    if spacing <= 0:
        raise ValueError(f"resample: spacing must be > 0, got {spacing}")
    cum = arc_lengths(points)
    if cum[-1] <= 0:
        return points[:1].copy()
    m = max(2, int(np.ceil(cum[-1] / spacing)) + 1)
    return point_at(points, np.linspace(0.0, cum[-1], m), cum)

"""Per-tick entry point of projection-based local scene perception (PBLSP).

    cloud = SceneCloud.from_points(points_xyz, cfg)   # once per cloud message
    p = perceive(cloud, root, yaw, cfg)               # every tick
    p.sap   # (L1, L2) float32 angular depth, [longitude bin, latitude bin]
    p.bep   # (M, M) float32 elevation, [forward bin, left bin]

See ``spherical.py`` and ``bev.py`` for the exact bin conventions.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from demos_ros.core.perception.bev import bev_elevation
from demos_ros.core.perception.cloud import SceneCloud
from demos_ros.core.perception.config import PerceptionConfig
from demos_ros.core.perception.spherical import spherical_depth


class PoseError(ValueError):
    """A query pose (root or yaw) is malformed."""


@dataclasses.dataclass(frozen=True)
class Perception:
    """PBLSP output for one body pose."""

    sap: np.ndarray  # (L1, L2) float32 angular depth (m) [longitude bin i, latitude bin j]
    sap_mask: np.ndarray  # (L1, L2) bool, True where a point was seen
    bep: np.ndarray  # (M, M) float32 elevation B = C0 - D (m) [forward bin a, left bin b]
    bep_mask: np.ndarray  # (M, M) bool, True where a point was rendered
    r1: float  # radius (m) covered by the K1 neighbourhood (inf: cloud has < K1 points)
    r2: float  # radius (m) covered by the K2 neighbourhood (inf: cloud has < K2 points)
    n1: int  # points used for SAP (min(K1, len(cloud)))
    n2: int  # points used for BEP (min(K2, len(cloud)))


@dataclasses.dataclass(frozen=True)
class PerceptionBatch:
    """PBLSP output for B body poses (same layout as ``Perception`` plus a leading B)."""

    sap: np.ndarray  # (B, L1, L2) float32
    sap_mask: np.ndarray  # (B, L1, L2) bool
    bep: np.ndarray  # (B, M, M) float32
    bep_mask: np.ndarray  # (B, M, M) bool
    r1: np.ndarray  # (B,) float64
    r2: np.ndarray  # (B,) float64
    n1: int
    n2: int

    def __len__(self) -> int:
        return self.sap.shape[0]

    def __getitem__(self, b: int) -> Perception:
        return Perception(
            self.sap[b], self.sap_mask[b], self.bep[b], self.bep_mask[b],
            float(self.r1[b]), float(self.r2[b]), self.n1, self.n2,
        )


def _check_poses(roots, yaws, max_coordinate: float) -> tuple[np.ndarray, np.ndarray]:
    roots = np.asarray(roots, dtype=np.float64)
    yaws = np.asarray(yaws, dtype=np.float64)
    if roots.ndim != 2 or roots.shape[1] != 3:
        raise PoseError(f"roots must have shape (B, 3), got {roots.shape}")
    if yaws.shape != (roots.shape[0],):
        raise PoseError(f"yaws must have shape ({roots.shape[0]},), got {yaws.shape}")
    if not (np.isfinite(roots).all() and np.isfinite(yaws).all()):
        raise PoseError("root position and yaw must be finite")
    if roots.size and not np.abs(roots).max() <= max_coordinate:
        raise PoseError(
            f"root coordinate {np.abs(roots).max():g} m is beyond +-{max_coordinate:g} m "
            "(PerceptionConfig.max_coordinate)")
    return roots, yaws


def _neighbour_offsets(cloud: SceneCloud, root: np.ndarray, K1: int, K2: int):
    """Offsets p - root of the K2 and of the K1 nearest points, and their radii.

    Returns (off2 (k2, 3), off1 (k1, 3)) float64, r1, r2 (inf when the cloud
    has fewer than K1 / K2 points).
    """
    nb = cloud.knn(root, K2)
    (k2,) = nb.d2.shape
    off2 = np.empty((k2, 3))  # (k2, 3) float64 offsets p - root
    for c, a in enumerate((nb.x, nb.y, nb.z)):
        off2[:, c] = a
        off2[:, c] -= root[c]
    k1 = min(K1, k2)
    if k1 < k2:  # the K1 nearest are the K1 nearest of the K2 nearest
        sel = np.argpartition(nb.d2, k1 - 1)[:k1]
        off1, d2_1 = off2[sel], nb.d2[sel]
    else:
        off1, d2_1 = off2, nb.d2
    r1 = math.sqrt(float(d2_1.max())) if len(cloud) >= K1 else math.inf
    return off2, off1, r1, nb.radius


def perceive_batch(cloud: SceneCloud, roots, yaws, cfg: PerceptionConfig | None = None) -> PerceptionBatch:
    """SAP + BEP for B poses: roots (B, 3) world positions, yaws (B,) headings (rad).

    Raises PoseError for malformed poses: wrong shapes, non-finite values, or a
    root coordinate beyond ``cfg.max_coordinate``.
    """
    cfg = cfg if cfg is not None else cloud.cfg
    roots, yaws = _check_poses(roots, yaws, cfg.max_coordinate)
    (B,) = yaws.shape
    n = len(cloud)
    k1, k2 = min(cfg.K1, n), min(cfg.K2, n)
    D1 = np.empty((B, k1, 3))  # (B, k1, 3) offsets of the K1 nearest
    D2 = np.empty((B, k2, 3))  # (B, k2, 3) offsets of the K2 nearest
    r1 = np.empty(B)
    r2 = np.empty(B)
    for b in range(B):  # kNN per pose (a loop over poses, not points)
        D2[b], D1[b], r1[b], r2[b] = _neighbour_offsets(cloud, roots[b], cfg.K1, cfg.K2)
    sap, sap_mask = spherical_depth(D1, yaws, cfg.L1, cfg.L2, cfg.sap_empty_depth)
    bep, bep_mask = bev_elevation(
        D2, yaws, cfg.S, cfg.M, cfg.C0, cfg.heading_aligned_bev,
        cfg.bev_camera_offset, cfg.bev_clearance, cfg.bep_empty_depth,
    )
    return PerceptionBatch(sap, sap_mask, bep, bep_mask, r1, r2, k1, k2)


def perceive(cloud: SceneCloud, root, yaw: float, cfg: PerceptionConfig | None = None) -> Perception:
    """SAP + BEP for one pose: root (3,) world position of the body root, yaw heading (rad).

    ``cfg`` defaults to the configuration the cloud was built with.
    """
    root = np.asarray(root, dtype=np.float64)
    if root.shape != (3,):
        raise PoseError(f"root must have shape (3,), got {root.shape}")
    return perceive_batch(cloud, root[None], np.array([float(yaw)]), cfg)[0]

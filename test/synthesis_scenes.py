"""Scanned-looking clouds for the synthesis tests: a furnished floor, a wall with or without a doorway,
a procedural room.

Built from :mod:`scene_clouds` (points on a floor patch and on box surfaces) with the
procedural scans' sensor noise (5 mm).  Coordinates in metres, floor at z = 0.
"""
import numpy as np

from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.layout import generate_scene
from demos_ros.core.world.scan import sample_scan
from demos_ros.core.world.semantics import build_semantics
from scene_clouds import box_surface_cloud, floor_cloud

NOISE = 0.005
BOX = ((0.4, -0.5, 0.0), (1.0, 0.5, 0.8))          # an obstacle 0.8 m high
SEAT = ((-2.0, 1.0, 0.0), (-1.5, 1.5, 0.45))        # a chair-height block, 0.5 x 0.5 m
BED = ((-2.5, -2.6, 0.0), (-0.5, -1.6, 0.5))        # a bed-sized block, 2.0 x 1.0 m, 0.5 m high
TABLE_TOP = ((1.6, 1.4, 0.72), (2.6, 2.2, 0.75))    # a table top at 0.75 m with the floor under it
CEILING_Z = 2.5
WALL_X = (-0.06, 0.06)                              # the wall of :func:`wall_cloud`, across y
DOOR_Y = (-0.5, 0.5)                                # its doorway


def noisy(points: np.ndarray, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (points + rng.normal(0.0, NOISE, points.shape)).astype(np.float32)


def top_cloud(lo, hi, z, step=0.04) -> np.ndarray:
    """(N, 3) points on a horizontal rectangle at height z (a thin slab seen from above)."""
    xs, ys = np.arange(lo[0], hi[0] + 1e-9, step), np.arange(lo[1], hi[1] + 1e-9, step)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], -1)


def furnished_cloud(seed: int = 0, ceiling: bool = True) -> np.ndarray:
    """A 6 x 6 m floor (x, y in [-3, 3]) with BOX, SEAT, BED, a table top and a ceiling at 2.5 m."""
    parts = [floor_cloud(x=(-3.0, 3.0), y=(-3.0, 3.0), step=0.04),
             box_surface_cloud(BOX[0], BOX[1], step=0.04),
             box_surface_cloud(SEAT[0], SEAT[1], step=0.04),
             box_surface_cloud(BED[0], BED[1], step=0.04),
             top_cloud(TABLE_TOP[0], TABLE_TOP[1], TABLE_TOP[1][2])]
    if ceiling:
        parts.append(top_cloud((-3.0, -3.0), (3.0, 3.0), CEILING_Z, step=0.08))
    return noisy(np.concatenate(parts), seed)


def wall_cloud(door: bool = True, seed: int = 0) -> np.ndarray:
    """A 6 x 4 m floor (x in [-3, 3], y in [-2, 2]) cut in two by a 2.2 m wall at x = 0 that
    spans the whole floor, with a 1 m doorway (y in DOOR_Y, lintel from 2.0 m) or without."""
    parts = [floor_cloud(x=(-3.0, 3.0), y=(-2.0, 2.0), step=0.04)]
    if door:
        parts += [box_surface_cloud((WALL_X[0], -2.0, 0.0), (WALL_X[1], DOOR_Y[0], 2.2), step=0.04),
                  box_surface_cloud((WALL_X[0], DOOR_Y[1], 0.0), (WALL_X[1], 2.0, 2.2), step=0.04),
                  box_surface_cloud((WALL_X[0], DOOR_Y[0], 2.0), (WALL_X[1], DOOR_Y[1], 2.2), step=0.04)]
    else:
        parts.append(box_surface_cloud((WALL_X[0], -2.0, 0.0), (WALL_X[1], 2.0, 2.2), step=0.04))
    return noisy(np.concatenate(parts), seed)


def inside(xy: np.ndarray, box, margin: float = 0.0) -> np.ndarray:
    """(N,) whether points (N, 2) lie in the footprint of ``box`` grown by ``margin``."""
    lo, hi = np.asarray(box[0][:2]) - margin, np.asarray(box[1][:2]) + margin
    return np.all((xy >= lo) & (xy <= hi), axis=1)


def dense(points: np.ndarray, spacing: float = 0.02) -> np.ndarray:
    """(M, 2) points every ``spacing`` along a polyline (P, 2)."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a * (1 - t) + b * t)
    return np.concatenate(out)


def procedural_room(seed: int):
    """(scene, its semantics (seats, beds: ground truth for the asserts only), scan points (N, 3))
    of procedural room ``seed`` with the default scan (~80-140 k points)."""
    cfg = WorldConfig()
    scene = generate_scene(seed, "room", cfg)
    semantics = build_semantics(scene, cfg.grid, cfg.planner.snap_radius)
    return scene, semantics, sample_scan(scene, cfg.scan, seed=seed).points

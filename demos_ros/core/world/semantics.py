"""Semantic labels of a scene: walkable floor grid, seats, beds.

The floor grid is a 2-D raster over ``scene.bounds``: cell (i, j) covers
x in [x0 + j*res, x0 + (j+1)*res), y in [y0 + i*res, y0 + (i+1)*res)
(rows along y, columns along x; shape (H, W)).  ``floor_z`` is the height
of the walkable surface under the cell centre (NaN where there is none);
``walkable`` marks cells a point-sized walker may stand on: floor present,
no obstacle between ``step_max`` and ``head_clearance`` above it, and no
height jump over ``step_max`` to a neighbouring cell.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from demos_ros.core.world.config import GridConfig
from demos_ros.core.world.geometry import footprint_sdf
from demos_ros.core.world.scene import SEAT_KINDS, Scene, SceneObject

#: Distance from a seat's front edge (or a bed's side) to its approach point.
APPROACH_CLEARANCE = 0.35


@dataclass(frozen=True)
class FloorGrid:
    """Walkable floor raster; see the module docstring for the layout."""

    walkable: np.ndarray      # (H, W) bool
    floor_z: np.ndarray       # (H, W) float32, NaN without floor
    origin: tuple[float, float]  # (x0, y0) corner of cell (0, 0)
    resolution: float

    @property
    def shape(self) -> tuple[int, int]:
        return self.walkable.shape

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """Integer cells (N, 2) as (row i, col j) of points (N, 2); may lie outside."""
        xy = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        j = np.floor((xy[:, 0] - self.origin[0]) / self.resolution).astype(np.int64)
        i = np.floor((xy[:, 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return np.stack([i, j], axis=1)

    def cell_center(self, ij: np.ndarray) -> np.ndarray:
        """World xy (N, 2) of cell centres (N, 2) given as (row, col)."""
        ij = np.atleast_2d(np.asarray(ij))
        x = self.origin[0] + (ij[:, 1] + 0.5) * self.resolution
        y = self.origin[1] + (ij[:, 0] + 0.5) * self.resolution
        return np.stack([x, y], axis=1)

    def inside(self, ij: np.ndarray) -> np.ndarray:
        ij = np.atleast_2d(ij)
        H, W = self.shape
        return (ij[:, 0] >= 0) & (ij[:, 0] < H) & (ij[:, 1] >= 0) & (ij[:, 1] < W)

    def clearance(self) -> np.ndarray:
        """(H, W) float: distance from each cell centre to the nearest non-walkable cell centre."""
        padded = np.pad(self.walkable, 1, constant_values=False)   # the outside is not walkable
        return ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * self.resolution

    def free_space(self, body_radius: float) -> np.ndarray:
        """(H, W) bool: cells where a disc of ``body_radius`` fits (inflated obstacles)."""
        return self.clearance() > body_radius

    def floor_height(self, xy: np.ndarray) -> np.ndarray:
        """Floor height (N,) under points (N, 2) (nearest cell; NaN off the floor)."""
        ij = self.cell_of(xy)
        ok = self.inside(ij)
        out = np.full(len(ij), np.nan, dtype=np.float64)
        out[ok] = self.floor_z[ij[ok, 0], ij[ok, 1]]
        return out


def build_floor_grid(scene: Scene, cfg: GridConfig = GridConfig(),
                     objects: tuple[SceneObject, ...] | None = None) -> FloorGrid:
    """Rasterise the walkable floor of ``scene`` (or of ``objects`` within its bounds)."""
    objs = scene.objects if objects is None else objects
    res = cfg.resolution
    x0, y0, x1, y1 = scene.bounds
    W = int(np.ceil((x1 - x0) / res - 1e-9))
    H = int(np.ceil((y1 - y0) / res - 1e-9))
    jj, ii = np.meshgrid(np.arange(W), np.arange(H))
    centers = np.stack([x0 + (jj.ravel() + 0.5) * res, y0 + (ii.ravel() + 0.5) * res], axis=1)  # (H*W, 2)

    floor = np.full(H * W, -np.inf)
    for obj in objs:
        if not obj.walkable:
            continue
        for prim in obj.parts:
            inside = footprint_sdf(centers, prim) <= 1e-9
            floor = np.where(inside, np.maximum(floor, prim.z_range[1]), floor)
    has_floor = np.isfinite(floor)

    blocked = np.zeros(H * W, dtype=bool)
    for obj in objs:
        if obj.walkable:
            continue
        for prim in obj.parts:
            zlo, zhi = prim.z_range
            near = footprint_sdf(centers, prim) <= 0.5 * res          # conservative for thin parts
            base = np.where(has_floor, floor, 0.0)
            blocked |= near & (zlo < base + cfg.head_clearance) & (zhi > base + cfg.step_max)

    floor_z = np.where(has_floor, floor, np.nan).reshape(H, W)
    # Height jumps over step_max to any 8-neighbour with floor are not walkable.
    padded = np.pad(floor_z, 1, constant_values=np.nan)
    jump = np.zeros((H, W), dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == 0 and dj == 0:
                continue
            nb = padded[1 + di:1 + di + H, 1 + dj:1 + dj + W]
            with np.errstate(invalid="ignore"):
                jump |= np.abs(nb - floor_z) > cfg.step_max
    walkable = has_floor.reshape(H, W) & ~blocked.reshape(H, W) & ~jump
    return FloorGrid(walkable, floor_z.astype(np.float32), (float(x0), float(y0)), float(res))


@dataclass(frozen=True)
class Seat:
    """A place to sit: ``position`` is the centre of the seat surface (z = seat
    height), ``yaw`` the direction a seated person faces, ``approach`` a floor
    point in front of the seat to walk to before turning and sitting down."""

    object_id: int
    kind: str
    position: tuple[float, float, float]
    height: float
    yaw: float
    approach: tuple[float, float]
    reachable: bool = True


@dataclass(frozen=True)
class Bed:
    """A bed: ``center`` of the mattress top (z = height), ``yaw`` points from
    the head end to the foot end, ``size`` = (length, width); ``approach``
    holds the floor points beside the middle of each long side."""

    object_id: int
    center: tuple[float, float, float]
    height: float
    yaw: float
    size: tuple[float, float]
    approach: tuple[tuple[float, float], ...]
    reachable: tuple[bool, ...] = ()


def _rot2(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def seats_of(obj: SceneObject) -> list[Seat]:
    """Seat places of a chair, sofa or bench (empty for other kinds)."""
    if obj.kind not in SEAT_KINDS or obj.seat_height is None:
        return []
    depth, width = obj.size[0], obj.size[1]
    R = _rot2(obj.yaw)
    if obj.kind == "chair":
        offsets = [0.0]
        seat_x = 0.05 * depth
    else:  # sofa / bench: several places between the arms
        usable = width - 0.4 if obj.kind == "sofa" else width - 0.1
        n = max(1, int(usable // 0.6))
        offsets = list((np.arange(n) - (n - 1) / 2) * (usable / n))
        seat_x = 0.1 * depth
    seats = []
    for dy in offsets:
        c = np.asarray(obj.position[:2]) + R @ np.array([seat_x, dy])
        a = np.asarray(obj.position[:2]) + R @ np.array([depth / 2 + APPROACH_CLEARANCE, dy])
        seats.append(Seat(obj.id, obj.kind, (float(c[0]), float(c[1]), obj.seat_height),
                          obj.seat_height, obj.yaw, (float(a[0]), float(a[1]))))
    return seats


def bed_of(obj: SceneObject) -> Bed | None:
    if obj.kind != "bed" or obj.seat_height is None:
        return None
    length, width = obj.size[0], obj.size[1]
    R = _rot2(obj.yaw)
    p = np.asarray(obj.position[:2])
    sides = tuple(tuple(float(v) for v in p + R @ np.array([0.0, s * (width / 2 + APPROACH_CLEARANCE)]))
                  for s in (1.0, -1.0))
    return Bed(obj.id, (obj.position[0], obj.position[1], obj.seat_height), obj.seat_height, obj.yaw,
               (length, width), sides)


@dataclass(frozen=True)
class SceneSemantics:
    """Walkable floor grid, seats and beds of one scene."""

    grid: FloorGrid
    free: np.ndarray                  # (H, W) bool, free space after body-radius inflation
    seats: tuple[Seat, ...]
    beds: tuple[Bed, ...]


def nearest_free_cell(free: np.ndarray, grid: FloorGrid, xy, radius: float) -> np.ndarray | None:
    """(row, col) of the free cell nearest to ``xy`` within ``radius``, or None."""
    ij = grid.cell_of(np.asarray(xy, dtype=np.float64)[None])[0]
    r = int(np.ceil(radius / grid.resolution))
    H, W = free.shape
    i0, i1 = max(ij[0] - r, 0), min(ij[0] + r + 1, H)
    j0, j1 = max(ij[1] - r, 0), min(ij[1] + r + 1, W)
    if i0 >= i1 or j0 >= j1:
        return None
    win = free[i0:i1, j0:j1]
    if not win.any():
        return None
    ci, cj = np.nonzero(win)
    cells = np.stack([ci + i0, cj + j0], axis=1)
    d = np.linalg.norm(grid.cell_center(cells) - np.asarray(xy)[None], axis=1)
    k = int(np.argmin(d))
    return cells[k] if d[k] <= radius + 0.5 * grid.resolution * np.sqrt(2) else None


def main_component(free: np.ndarray) -> np.ndarray:
    """(H, W) int labels of 8-connected free components (0 = not free)."""
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    return labels


def build_semantics(scene: Scene, cfg: GridConfig = GridConfig(), snap_radius: float = 0.4) -> SceneSemantics:
    """Floor grid, free space and seat/bed labels.  A place is reachable when
    its approach point (snapped within ``snap_radius``) lies in the free
    component of a door (just inside it), or of the largest free region in a
    scene without doors."""
    grid = build_floor_grid(scene, cfg)
    free = grid.free_space(cfg.body_radius)
    labels = main_component(free)
    main: set[int] = set()
    for d in scene.doors:
        inner = np.asarray(d.center) - 0.6 * np.array([np.cos(d.yaw), np.sin(d.yaw)])
        c = nearest_free_cell(free, grid, inner, snap_radius)
        if c is not None:
            main.add(int(labels[c[0], c[1]]))
    if not main:
        counts = np.bincount(labels.ravel())
        counts[0] = 0
        if counts.size > 1 and counts.max() > 0:
            main.add(int(np.argmax(counts)))

    def ok(xy) -> bool:
        c = nearest_free_cell(free, grid, xy, snap_radius)
        return c is not None and int(labels[c[0], c[1]]) in main

    seats, beds = [], []
    for obj in scene.objects:
        for s in seats_of(obj):
            seats.append(Seat(**{**s.__dict__, "reachable": bool(ok(s.approach))}))
        b = bed_of(obj)
        if b is not None:
            beds.append(Bed(**{**b.__dict__, "reachable": tuple(bool(ok(a)) for a in b.approach)}))
    return SceneSemantics(grid, free, tuple(seats), tuple(beds))

"""Elevation graph of a perceived point cloud and A* routes on it (DEMOS §3.3).

GoalNet's goal is filtered by the elevation map ("we also utilize the
elevation map to filter out impossible areas in BEV ... the transition
between idle to sit is usually accompanied by an elevation transition of
0.3-0.6 meters").  This module turns a scan into that map and a walking
graph from the points alone (no ground truth of the scene) and the floor
height z_floor under the body, which the caller knows from the pelvis.

* **Grid**: world-aligned, cell c (0.2 m = PerceptionConfig S / M), over a
  window of ``half_size`` around the body (or explicit bounds).  Cell
  (i, j) covers x in [x0 + i c, x0 + (i+1) c), y in [y0 + j c, y0 + (j+1) c);
  the origin (x0, y0) is a multiple of c, so graphs built around different
  body positions share their cells.
* **Surface height** h of a cell: the highest of its points with
  z <= z_floor + max_height (1.9 m).  Points above that (ceilings, lamps
  over head height, door lintels) are walked under and ignored.  Below it the
  highest point decides the cell: a table top at 0.75 m makes its cell an
  OBSTACLE, the floor under it included, and so does a lamp hanging at
  1.5 m; a seat under a table top is no seat.  **Coverage**: the points
  within ``top_band`` below h are the top surface; their count over the
  most of the 3 x 3 neighbourhood is the share of the cell the surface
  covers (density-free: neighbours see the same sampling).  An unknown cell
  (no point) with at least ``fill_min_known`` of its 8 neighbours known and
  within ``step`` of each other is a sampling hole and gets their mean height.
* **Classes** from r = h - z_floor: FLOOR |r| <= step, and |r| <= kerb (0.2 m)
  over a flat region (8-connected, |Δh| <= step between neighbours) of at
  least kerb_min_area: the road 0.15 m below the pavement the body stands
  on, or the pavement seen from the road, is floor one kerb away, a
  0.15 m crate is not; surface candidates
  seat_height[0] <= r <= bed_height[1], grouped into regions (8-connected,
  |Δh| <= step between neighbours).  A region is a BED when a body can lie
  on it: its principal extents sqrt(12 λ + c²) (λ the eigenvalues of the
  covariance of its cell centres, from one bincount per moment, no loop
  over regions; the extent of a filled rectangle of cells, whatever its
  turn) reach bed_size and it has at least L W / c² cells.  The other
  candidate cells with r <= seat_height[1] are SEAT, the rest and every
  known cell outside those bands (drops included) OBSTACLE; cells without
  points UNKNOWN.  An elevation map cannot tell a sofa seat of bed size
  (procedural sofas: 1.2-1.8 x 0.65-0.75 m) from a bed, nor a raised
  platform at 0.26-0.36 m from a low bed: those read as BED (SITTING goals
  accept BED cells as low as a seat, see goals.py).
* **Walkable**: FLOOR cells whose centre is at least body_radius from what
  blocks in every blocked cell (every class but FLOOR; UNKNOWN too with
  ``unknown_blocks``): the extent (box) of the cell's obstacle points
  (|z - z_floor| > step), the whole cell where it has none (unknown ground,
  a filled hole).  A table edge 0.05 m into a cell blocks those 0.05 m, not
  the 0.2 m cell, so a 0.58 m gap between two tables (the world planner's
  0.5 m body passes) stays open to a 0.25 m body whose cell centre lies
  mid-gap.  Unknown ground inside the window blocks: it is a drop, an
  occlusion shadow or the outside of the scan.  Where the scan ends inside
  a floor cell (coverage < min_coverage next to unknown ground) that cell
  blocks as well, or a body would stand up to a cell beyond the last floor
  point.  The window's border blocks nothing (the floor may go on beyond
  it).  A gap of width w between obstacles is walkable for sure from
  w >= 2 body_radius + c (0.7 m: doors of 0.8 m and more pass), from
  2 body_radius where a cell centre lies mid-gap.
* **Edges**: 8-connected between walkable cells with |Δh| <= kerb (walkable
  cells are FLOOR, so an edge steps at most a kerb between flat regions;
  a 0.3 m edge joins floor to a seat, never two floor cells);
  diagonal moves need both orthogonal neighbours walkable (no corner
  cutting).  Connected components once per graph (``grid_kernels.label_grid``).

Routes (:func:`plan`): the start is snapped to the nearest walkable cell
within ``snap_radius``.  A FLOOR goal is kept where it is clear by
body_radius (:meth:`ElevationGraph.point_clearance`, to the blocked cells'
squares) and on a walkable cell, refused where it is closer than
body_radius to a blocked cell and off walkable cells, else moved to the
nearest walkable cell within ``goal_snap_radius``.  A* (heapq, octile
heuristic) runs over the edges, the cell path is shortcut greedily along
free lines (a straight segment sampled every c/4 must stay on walkable
cells with |Δh| <= kerb between successive samples) and resampled at c.
For a SEAT or BED goal the search ends on the nearest (by path) walkable
cell within ``reach`` (``bed_reach`` for a bed) of the goal cell from which
the straight last step onto it crosses only FLOOR, SEAT or BED cells; the
route ends with that step.  Problems raise :class:`Unreachable`, whose
``kind`` and message say why.

Costs (1 thread, OMP_NUM_THREADS=1, a 2-core host; medians of bench/tick.py's stage profile):
:meth:`ElevationGraph.build` on the 300 k-point room of bench/tick.py (default window clipped
to the scan, 42 x 40 cells) 4-5 ms of thread CPU, the per-point passes compiled
(``point_kernels.bin_tops`` and ``cell_extents``, ≈ 1.3 and 0.9 ms) and the labelling too
(``grid_kernels.label_grid``); 21 ms when those were numpy (binning, ``ufunc.at`` scatters)
and scipy (a sparse matrix per labelling); :func:`plan` 0.4 ms for a typical route in that
room, 1.1 ms for the longest (6.8 m; A* 0.4 ms, the rest shortcutting and resampling);
:func:`approachable` 0.3 ms with reach 0.6 m, 1.2 ms with bed_reach 1.0 m.
"""
from __future__ import annotations

import enum
import heapq
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Optional

import numpy as np

from demos_ros.core import grid_kernels, point_kernels
from demos_ros.core.polyline import arc_lengths, resample
from demos_ros.core.synthesis.stages import drain

__all__ = ["BUILD_STAGES", "CellClass", "ElevationGraph", "ElevationGraphConfig", "ElevationGraphError", "Route",
           "Unreachable", "approach_cells", "approachable", "nearest_cell",
           "plan", "plan_towards", "start_cell"]

_SQRT2 = math.sqrt(2.0)
#: the 8 neighbour moves (di, dj); the first four are orthogonal
_MOVES = np.array([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)], dtype=np.int64)
_MOVE_COST = (1.0, 1.0, 1.0, 1.0, _SQRT2, _SQRT2, _SQRT2, _SQRT2)


class CellClass(enum.IntEnum):
    """What the top surface of a cell is, for a body."""

    UNKNOWN = 0     # no scan point in the cell: never walkable, never a goal
    FLOOR = 1       # |h - z_floor| <= step
    SEAT = 2        # h - z_floor in seat_height (paper: idle -> sit is a 0.3-0.6 m elevation change)
    BED = 3         # a lying surface: h - z_floor in bed_height over a region of at least bed_size
    OBSTACLE = 4    # everything else below max_height: walls, tables, backrests, drops


class ElevationGraphError(ValueError):
    """The cloud, floor height, window or configuration given to the graph is unusable."""


class Unreachable(ValueError):
    """No route to the goal.  ``kind`` is one of ``invalid`` (NaN/inf), ``start`` (no walkable
    cell near the start), ``outside`` (goal outside the window), ``unknown`` (goal on ground
    without scan points), ``obstacle`` (goal inside an obstacle), ``clearance`` (goal closer
    than the body radius to an obstacle), ``no_approach`` (no walkable cell from which to step
    onto the seat or bed) and ``disconnected`` (start and goal in different walkable regions)."""

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class ElevationGraphConfig:
    """Elevation grid, cell classes, walkability and routing."""

    cell: float = 0.2                # c, m, cell side (PerceptionConfig S / M = 8.2 / 41, the paper's BEV bin)
    half_size: float = 12.0          # m, largest window half side around the body (the synthesiser clips it to the scan)
    max_height: float = 1.9          # m above z_floor: higher points (ceilings, lamps, lintels) are walked under
    step: float = 0.12               # m, FLOOR is |h - z_floor| <= step; largest |Δh| inside a flat region (not given)
    kerb: float = 0.2                # m, largest |Δh| of an edge between two flat floor regions (a kerb, a stair
    # step: people step up ~0.2 m; MOTION_FACTS) and largest |h - z_floor| of a floor region off the body's level
    kerb_min_area: float = 1.0       # m², smallest flat region off the body's level that is FLOOR (a pavement, a
    # road, a landing); smaller raised or sunken surfaces (a box, a crate, a 0.15 m ledge) stay OBSTACLE
    seat_height: tuple[float, float] = (0.3, 0.6)   # m above z_floor, SEAT surfaces (paper: 0.3-0.6 m idle -> sit)
    bed_height: tuple[float, float] = (0.3, 0.7)    # m above z_floor, BED surfaces (not given; 0.7, not 0.8,
    # keeps 0.72-0.78 m table tops, as large as a bed, OBSTACLE)
    bed_size: tuple[float, float] = (1.6, 0.8)      # m, (length, width) a region needs to be a BED (not given)
    body_radius: float = 0.25        # m, free radius a walkable cell centre needs around it (half shoulder width
    # 0.23 x stature / 2 = 0.2 m at 1.75 m, MOTION_FACTS; = WorldConfig.grid.body_radius of the scenario paths)
    unknown_blocks: bool = True      # unknown cells inside the window keep body_radius away like obstacles
    top_band: float = 0.03           # m, points this close below a cell's top are on its top surface (noise 5 mm)
    min_coverage: float = 0.5        # share of a cell a surface must cover to hold a standing, sitting or lying
    # body: cells at the rim of a seat or bed are no goal, floor cells where the scan ends (next to unknown
    # ground) block; coverage = top-surface points / the most of the 3 x 3 neighbourhood; 0 disables
    fill_min_known: int = 6          # an unknown cell with this many of 8 neighbours on one surface is a
    # sampling hole and gets their height; 0 disables the filling
    reach: float = 0.6               # m, farthest walkable cell centre from which a body steps onto a SEAT cell
    bed_reach: float = 1.0           # m, the same for BED cells (a body lies ~0.5 m in from the edge it sat on)
    snap_radius: float = 1.2         # m, a start off walkable floor moves to the nearest walkable cell within (a
    # pelvis in the middle of a 1.6 m wide bed is ~1.2 m from walkable floor)
    goal_snap_radius: float = 0.3    # m, a floor goal off walkable cells (but body_radius clear) moves to the
    # nearest walkable cell within

    def __post_init__(self) -> None:
        positive = dict(cell=self.cell, half_size=self.half_size, max_height=self.max_height, step=self.step,
                        kerb=self.kerb, kerb_min_area=self.kerb_min_area, reach=self.reach, bed_reach=self.bed_reach)
        for name, v in positive.items():
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"ElevationGraphConfig.{name} must be a positive number, got {v}")
        for name in ("body_radius", "snap_radius", "goal_snap_radius"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"ElevationGraphConfig.{name} must be >= 0, got {v}")
        for name in ("seat_height", "bed_height", "bed_size"):
            lo, hi = getattr(self, name)
            if not (0 < lo and 0 < hi and (name == "bed_size" or lo < hi)):
                raise ValueError(f"ElevationGraphConfig.{name} must be two positive numbers"
                                 f"{'' if name == 'bed_size' else ' (low < high)'}, got {(lo, hi)}")
        if not self.step <= self.kerb < self.seat_height[0]:
            raise ValueError(f"ElevationGraphConfig: need step {self.step} <= kerb {self.kerb} < seat_height[0] "
                             f"{self.seat_height[0]}, or seats would read as floor or kerbs block flat ground")
        if not (math.isfinite(self.top_band) and self.top_band >= 0 and 0 <= self.min_coverage <= 1):
            raise ValueError(f"ElevationGraphConfig: top_band must be >= 0 and min_coverage in [0, 1], got "
                             f"{self.top_band}, {self.min_coverage}")
        if not 0 <= self.fill_min_known <= 8:
            raise ValueError(f"ElevationGraphConfig.fill_min_known must be in [0, 8], got {self.fill_min_known}")


@dataclass(frozen=True)
class Route:
    """A route: ``points`` (P, 2) world xy about one cell apart (P >= 1, the start first),
    ``length`` (m), ``yaw`` the heading of arrival (of the last segment; the caller's ``yaw0``
    when the route does not move), ``surface`` (P,) the surface height under each point,
    ``cells`` (C, 2) the raw A* cells and ``onto`` whether the last segment steps from the
    floor onto a SEAT or BED cell."""

    points: np.ndarray
    length: float
    yaw: float
    surface: np.ndarray
    cells: np.ndarray
    onto: bool = False


#: yields of :meth:`ElevationGraph.build_stages` before it returns the graph
BUILD_STAGES = 5


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _shift(a: np.ndarray, di: int, dj: int, fill) -> np.ndarray:
    """b[i, j] = a[i + di, j + dj] (``fill`` outside)."""
    H, W = a.shape
    out = np.full_like(a, fill)
    i0, i1 = max(0, -di), min(H, H - di)
    j0, j1 = max(0, -dj), min(W, W - dj)
    if i0 < i1 and j0 < j1:
        out[i0:i1, j0:j1] = a[i0 + di:i1 + di, j0 + dj:j1 + dj]
    return out


def _edges(nodes: np.ndarray, height: np.ndarray, step: float, no_corner_cut: bool) -> np.ndarray:
    """(8, H, W) bool: edge from (i, j) along move k between ``nodes`` cells with |Δh| <= step."""
    out = np.zeros((8,) + nodes.shape, dtype=bool)
    for k, (di, dj) in enumerate(_MOVES):
        ok = nodes & _shift(nodes, di, dj, False)
        ok &= np.abs(_shift(height, di, dj, np.nan) - height) <= step       # NaN compares False
        if no_corner_cut and di and dj:
            ok &= _shift(nodes, di, 0, False) & _shift(nodes, 0, dj, False)
        out[k] = ok
    return out


_UNDIRECTED = np.array([0, 2, 4, 5])    # one move of each opposite pair: the edges of an undirected grid graph


def _label(edges: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """(H, W) int32 connected-component id of every node (-1 elsewhere), ids 0.. by first cell
    (``grid_kernels.label_grid`` over the moves (1, 0), (0, 1), (1, 1), (1, -1), both ways)."""
    return grid_kernels.label_grid(edges, nodes, _MOVES, _UNDIRECTED)


def _window(center: np.ndarray, cfg: ElevationGraphConfig, bounds) -> tuple[np.ndarray, tuple[int, int]]:
    c = cfg.cell
    if bounds is None:
        lo, hi = center - cfg.half_size, center + cfg.half_size
    else:
        b = np.asarray(bounds, dtype=np.float64)
        if b.shape != (2, 2) or not np.isfinite(b).all() or (b[1] <= b[0]).any():
            raise ElevationGraphError(f"bounds must be ((x_min, y_min), (x_max, y_max)) with max > min, got {bounds}")
        lo, hi = b[0], b[1]
    i_lo = np.floor(lo / c + 1e-9).astype(np.int64)
    i_hi = np.ceil(hi / c - 1e-9).astype(np.int64)
    shape = tuple(int(v) for v in np.maximum(i_hi - i_lo, 1))
    if shape[0] * shape[1] > 4_000_000:
        raise ElevationGraphError(f"the window {lo} - {hi} at cell {c} m has {shape} cells; use a smaller "
                                  "half_size or bounds")
    return i_lo * c, shape


@dataclass(frozen=True, eq=False, repr=False)
class ElevationGraph:
    """Elevation grid and walking graph of one cloud (see the module docstring).

    Arrays are read-only, indexed [i, j] with i along world x and j along world y:
    ``height`` (H, W) top surface (m, NaN unknown), ``count`` (H, W) points per cell,
    ``coverage`` (H, W) share of the cell its top surface covers (module docstring),
    ``cls`` (H, W) :class:`CellClass`, ``blocked`` (H, W) the cells a walking body keeps
    body_radius away from, ``blocked_box`` (4, H, W) (x_lo, y_lo, x_hi, y_hi) in cell units
    (0..1 from the cell's low corner) of what blocks in a blocked cell (the extent of its
    obstacle points, the whole cell without any; lo inf / hi -inf on free cells),
    ``clearance`` (H, W) m from the cell centre to the nearest blocked box among the cells whose
    square comes closer than body_radius (inf where none does), ``walkable`` (H, W),
    ``edges`` (8, H, W) along ``_MOVES``, ``component`` (H, W) walkable-region id (-1 off
    walkable cells), ``region`` (H, W) surface-region id of SEAT/BED candidates (-1 else) with
    per-region ``region_centroid`` (R, 2), unit major ``region_axis`` (R, 2) and ``region_extent``
    (R, 2) (major, minor) m."""

    cfg: ElevationGraphConfig
    origin: np.ndarray
    shape: tuple[int, int]
    z_floor: float
    height: np.ndarray
    count: np.ndarray
    coverage: np.ndarray
    cls: np.ndarray
    blocked: np.ndarray
    blocked_box: np.ndarray
    clearance: np.ndarray
    walkable: np.ndarray
    edges: np.ndarray
    component: np.ndarray
    region: np.ndarray
    region_centroid: np.ndarray
    region_axis: np.ndarray
    region_extent: np.ndarray

    def __repr__(self) -> str:
        lo, hi = self.bounds
        return (f"ElevationGraph({self.shape[0]} x {self.shape[1]} cells of {self.cfg.cell} m over x {lo[0]:.2f}.."
                f"{hi[0]:.2f}, y {lo[1]:.2f}..{hi[1]:.2f}, z_floor {self.z_floor:.2f}, {int(self.walkable.sum())} "
                f"walkable cells in {int(self.component.max()) + 1} regions, {len(self.region_axis)} seat/bed regions)")

    # ------------------------------------------------------------------ build
    @classmethod
    def build(cls, points: np.ndarray, center, z_floor: float,
              cfg: ElevationGraphConfig = ElevationGraphConfig(), bounds=None) -> "ElevationGraph":
        """Graph of ``points`` (N, 3) (or a tuple of their (N,) x, y, z columns) around ``center``
        (x, y[, z]) for a body whose floor is at ``z_floor`` (e.g. the pelvis height minus
        GoalConfig.standing_pelvis while standing); ``bounds`` ((x_min, y_min), (x_max, y_max))
        replaces the window.  Non-finite points are dropped.  ≈ 5 ms for 300 k points (module docstring)."""
        return drain(cls.build_stages(points, center, z_floor, cfg, bounds))

    @classmethod
    def build_stages(cls, points: np.ndarray, center, z_floor: float,
                     cfg: ElevationGraphConfig = ElevationGraphConfig(), bounds=None):
        """:meth:`build` as a generator: it yields (None) :data:`BUILD_STAGES` times -- after the
        checks, the points' cells, the cells' tops and coverage, the classes and regions, and the
        blocked boxes -- and returns the graph (``StopIteration.value``;
        :func:`~demos_ros.core.synthesis.stages.drain` runs it through).  :meth:`build` runs this
        code, so a caller that advances it a stage per tick gets the same graph."""
        if isinstance(points, tuple) and len(points) == 3:                   # (x, y, z) columns
            cols = tuple(np.asarray(a) for a in points)
            if not all(a.ndim == 1 and len(a) == len(cols[0]) for a in cols):
                raise ElevationGraphError(f"points given as (x, y, z) need three (N,) arrays, got shapes "
                                          f"{[a.shape for a in cols]}")
        else:
            pts = np.asarray(points)
            if pts.ndim != 2 or pts.shape[1] != 3:
                raise ElevationGraphError(f"points must be an (N, 3) array, got shape {pts.shape}")
            cols = tuple(pts[:, k] for k in range(3))
        dt = np.result_type(*cols)
        dt = dt if dt in (np.float32, np.float64) else np.dtype(np.float64)
        x, y, z = (np.ascontiguousarray(a, dtype=dt) for a in cols)          # (N,) each, one dtype
        ctr = np.asarray(center, dtype=np.float64).ravel()
        if ctr.size not in (2, 3) or not np.isfinite(ctr[:2]).all():
            raise ElevationGraphError(f"center must be a finite (x, y) or (x, y, z), got {center}")
        if not math.isfinite(z_floor):
            raise ElevationGraphError(f"z_floor must be finite, got {z_floor}")
        z_floor = float(z_floor)
        c = cfg.cell
        origin, (H, W) = _window(ctr[:2], cfg, bounds)
        yield                                                                 # stage 1: the checks

        # --- per-point binning: top surface below max_height
        if not all(np.isfinite(a.sum()) for a in (x, y, z)):                 # a NaN or inf spoils its sum (an
            keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)          # overflow only costs this mask)
            x, y, z = x[keep], y[keep], z[keep]
        # cells, tops and top-surface counts in one compiled pass (point_kernels.bin_tops): the points
        # with z <= z_floor + max_height (compared in the points' dtype), flat cell -1 for the others
        flat, top, count, top_count = point_kernels.bin_tops(
            x, y, z, float(origin[0]), float(origin[1]), c, H, W, dt.type(z_floor + cfg.max_height), cfg.top_band)
        yield                                                                 # stage 2: the points' cells
        top = top.astype(np.float64)                                          # exact: the points' own values
        count = count.reshape(H, W)
        top_count = top_count.reshape(H, W).astype(np.float64)
        most = np.max(np.stack([_shift(top_count, int(di), int(dj), 0.0) for di, dj in _MOVES] + [top_count]), 0)
        coverage = top_count / np.maximum(most, 1.0)                           # (H, W) in [0, 1]
        height = np.where(count > 0, top.reshape(H, W), np.nan)              # (H, W)
        yield                                                                 # stage 3: tops, counts, coverage

        # --- fill one-cell sampling holes inside a surface
        if cfg.fill_min_known:
            nb = np.stack([_shift(height, di, dj, np.nan) for di, dj in _MOVES])   # (8, H, W)
            known_nb = np.isfinite(nb)
            n_known = known_nb.sum(0)
            hi = np.where(known_nb, nb, -np.inf).max(0)
            lo = np.where(known_nb, nb, np.inf).min(0)
            mean = np.where(known_nb, nb, 0.0).sum(0) / np.maximum(n_known, 1)
            hole = (count == 0) & (n_known >= cfg.fill_min_known) & (hi - lo <= cfg.step)
            height = np.where(hole, mean, height)
        known = np.isfinite(height)

        # --- classes
        r = height - z_floor                                                  # (H, W), NaN unknown
        klass = np.full((H, W), CellClass.UNKNOWN, dtype=np.int8)
        klass[known] = CellClass.OBSTACLE
        klass[known & (np.abs(r) <= cfg.step)] = CellClass.FLOOR
        klass[_level_floor(known & (np.abs(r) <= cfg.kerb), height, cfg)] = CellClass.FLOOR   # pavement, road
        cand = known & (r >= cfg.seat_height[0]) & (r <= cfg.bed_height[1])
        region = _label(_edges(cand, height, cfg.step, no_corner_cut=False), cand)
        centroid, axis, extent, is_bed = _region_shapes(region, cfg)
        centroid = centroid + origin                                          # (R, 2) world xy
        bed = cand & is_bed[np.maximum(region, 0)]
        klass[bed] = CellClass.BED
        klass[cand & ~bed & (r <= cfg.seat_height[1])] = CellClass.SEAT

        # --- walkability: body_radius clear of every blocked cell
        floor = klass == CellClass.FLOOR
        blocked = ~floor if cfg.unknown_blocks else known & ~floor
        if cfg.unknown_blocks:
            near_unknown = np.zeros((H, W), dtype=bool)
            for di, dj in _MOVES:
                near_unknown |= _shift(~known, int(di), int(dj), False)
            blocked = blocked | (floor & near_unknown & (coverage < cfg.min_coverage))
        yield                                                                 # stage 4: holes, classes, regions
        box = _blocked_boxes((x, y, z), flat, blocked, origin, z_floor, cfg)  # (4, H, W)
        yield                                                                 # stage 5: the blocked boxes
        clearance = _box_clearance(box, cfg.body_radius, c)                   # (H, W) m
        walkable = floor & ~blocked & (clearance >= cfg.body_radius - 1e-9)
        edges = _edges(walkable, height, cfg.kerb, no_corner_cut=True)       # walkable cells: all FLOOR
        component = _label(edges, walkable)
        arrays = (height, count, coverage, klass, blocked, box, clearance, walkable, edges, component, region,
                  centroid, axis, extent)
        return cls(cfg, _frozen(origin), (H, W), z_floor, *(_frozen(a) for a in arrays))

    # ------------------------------------------------------------------ cells
    def cell_of(self, xy) -> np.ndarray:
        """(N, 2) int64 cell of world points (N, 2) (may lie outside the grid)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.floor((xy - self.origin) / self.cfg.cell).astype(np.int64)

    def inside(self, ij: np.ndarray) -> np.ndarray:
        """(N,) whether cells (N, 2) lie in the grid."""
        ij = np.asarray(ij).reshape(-1, 2)
        return (ij[:, 0] >= 0) & (ij[:, 0] < self.shape[0]) & (ij[:, 1] >= 0) & (ij[:, 1] < self.shape[1])

    def centre(self, ij) -> np.ndarray:
        """(N, 2) world xy of cell centres (N, 2)."""
        return self.origin + (np.asarray(ij, dtype=np.float64).reshape(-1, 2) + 0.5) * self.cfg.cell

    def class_at(self, xy) -> np.ndarray:
        """(N,) CellClass of world points (N, 2); UNKNOWN outside the grid."""
        ij = self.cell_of(xy)
        ok = self.inside(ij)
        out = np.full(len(ij), CellClass.UNKNOWN, dtype=np.int8)
        out[ok] = self.cls[ij[ok, 0], ij[ok, 1]]
        return out

    def height_at(self, xy) -> np.ndarray:
        """(N,) surface height of world points (N, 2); NaN on unknown cells and outside."""
        ij = self.cell_of(xy)
        ok = self.inside(ij)
        out = np.full(len(ij), np.nan)
        out[ok] = self.height[ij[ok, 0], ij[ok, 1]]
        return out

    @property
    def bounds(self) -> np.ndarray:
        """(2, 2) ((x_min, y_min), (x_max, y_max)) of the window."""
        return np.stack([self.origin, self.origin + np.asarray(self.shape) * self.cfg.cell])

    def point_clearance(self, xy) -> float:
        """Distance (m) from a world point (2,) to the nearest blocked box (``blocked_box``: what blocks
        in a blocked cell; 0 inside one, inf when none lies within body_radius + c)."""
        p = np.asarray(xy, dtype=np.float64).reshape(2)
        c = self.cfg.cell
        ij0 = self.cell_of(p)[0]
        r = int(math.ceil(self.cfg.body_radius / c)) + 1
        lo = np.clip(ij0 - r, 0, self.shape)
        hi = np.clip(ij0 + r + 1, 0, self.shape)
        cells = np.argwhere(self.blocked[lo[0]:hi[0], lo[1]:hi[1]]) + lo        # (K, 2)
        if not len(cells):
            return math.inf
        b = self.blocked_box[:, cells[:, 0], cells[:, 1]]                         # (4, K) cell units
        box_lo = self.origin + (cells + b[:2].T) * c                              # (K, 2)
        box_hi = self.origin + (cells + b[2:].T) * c
        gap = np.maximum(np.maximum(box_lo - p, p - box_hi), 0.0)                 # (K, 2)
        return float(np.linalg.norm(gap, axis=1).min())

    @cached_property
    def _moves(self) -> tuple[list, list]:
        """Per flat cell the bit mask of its edges (Python ints, for the A* loop) and the flat move offsets."""
        bits = (self.edges.astype(np.int64) << np.arange(8)[:, None, None]).sum(0)       # (H, W)
        return bits.ravel().tolist(), (_MOVES[:, 0] * self.shape[1] + _MOVES[:, 1]).tolist()


def _blocked_boxes(xyz: tuple, flat: np.ndarray, blocked: np.ndarray, origin: np.ndarray, z_floor: float,
                   cfg: ElevationGraphConfig) -> np.ndarray:
    """(4, H, W) (x_lo, y_lo, x_hi, y_hi) in cell units of the obstacle points (|z - z_floor| > step,
    compared in the points' dtype) of each blocked cell, from the points ``xyz`` ((N,) x, y, z) binned in
    cells ``flat`` (N,) (-1: not binned); the whole cell (0, 0, 1, 1) where a blocked cell has none
    (unknown ground, a filled hole, where the scan ends); (inf, inf, -inf, -inf) on free cells.  A
    0.75 m table top covering 0.1 m of a cell blocks that 0.1 m: the floor beside it in the same cell
    keeps its clearance."""
    H, W = blocked.shape
    c = cfg.cell
    dt = xyz[0].dtype.type
    # the extent of the raw coordinates per cell (one compiled pass), then the cell units of the
    # extremes only: u(x) = (x - x0) / c in float64 rounds monotonically in x, so the extreme u is the
    # u of the extreme x, and u - floor(u) is the same for the cell's points as binned (one whole
    # number per cell)
    ext = point_kernels.cell_extents(*xyz, flat, blocked.ravel(), dt(z_floor - cfg.step), dt(z_floor + cfg.step),
                                     H * W)                                  # (4, H W) the points' dtype
    box = ext.astype(np.float64)                                               # (4, H W), exact
    seen = np.isfinite(box[0])                                                 # cells with obstacle points
    u = box[:, seen]                                                           # (4, S)
    u -= np.concatenate([origin, origin])[:, None]
    u /= c
    u -= np.floor(u)                                                           # in [0, 1) of the cell (as binned)
    box[:, seen] = u
    box = box.reshape(4, H, W)
    whole = blocked & ~np.isfinite(box[0])                                     # blocked without obstacle points
    box[:2, whole], box[2:, whole] = 0.0, 1.0
    return box


def _box_clearance(box: np.ndarray, radius: float, c: float) -> np.ndarray:
    """(H, W) m from each cell centre to the nearest blocked box (``box`` (4, H, W), cell units) of
    the cells whose square comes closer than ``radius`` to it (the only ones walkability needs);
    inf where there is none.  One shifted-array test per such cell offset (9 for 0.25 m at 0.2 m)."""
    out = np.full(box.shape[1:], np.inf)
    R = int(math.ceil(radius / c + 0.5))
    for di in range(-R, R + 1):
        for dj in range(-R, R + 1):
            if c * math.hypot(max(abs(di) - 0.5, 0.0), max(abs(dj) - 0.5, 0.0)) >= radius:
                continue                                                        # its square is too far
            b = [_shift(box[k], di, dj, np.inf if k < 2 else -np.inf) for k in range(4)]   # boxes of p + d
            px, py = 0.5 - di, 0.5 - dj                                         # p's centre in that cell's units
            gx = np.maximum(np.maximum(b[0] - px, px - b[2]), 0.0)             # inf off blocked cells
            gy = np.maximum(np.maximum(b[1] - py, py - b[3]), 0.0)
            np.minimum(out, c * np.hypot(gx, gy), out=out)
    return out


def _level_floor(near: np.ndarray, height: np.ndarray, cfg: ElevationGraphConfig) -> np.ndarray:
    """(H, W) bool: the ``near`` cells (known, within kerb of z_floor) in flat regions (8-connected,
    |Δh| <= step between neighbours) of at least kerb_min_area: a pavement seen from the road, the
    road seen from the pavement, a landing.  Smaller regions (a box, a crate) are no floor."""
    if not near.any():
        return near
    lab = _label(_edges(near, height, cfg.step, no_corner_cut=False), near)     # (H, W), -1 off near
    area = np.bincount(lab[near]) * cfg.cell ** 2                              # (R,) m²
    return near & (area[np.maximum(lab, 0)] >= cfg.kerb_min_area - 1e-9)


def _region_shapes(region: np.ndarray, cfg: ElevationGraphConfig):
    """Per surface region: centroid (R, 2), unit major axis (R, 2), extents (R, 2) m and is-bed (R,) bool
    (is_bed has one extra False entry so that ``is_bed[max(region, 0)]`` works without regions)."""
    c = cfg.cell
    ii, jj = np.nonzero(region >= 0)
    lab = region[ii, jj]
    R = int(region.max()) + 1 if lab.size else 0
    if R == 0:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(1, dtype=bool)
    x, y = (ii + 0.5) * c, (jj + 0.5) * c                          # (N,) grid-frame centres (no cancellation)
    n = np.bincount(lab, minlength=R).astype(np.float64)           # (R,)
    mx, my = np.bincount(lab, x, R) / n, np.bincount(lab, y, R) / n
    cxx = np.bincount(lab, x * x, R) / n - mx * mx
    cyy = np.bincount(lab, y * y, R) / n - my * my
    cxy = np.bincount(lab, x * y, R) / n - mx * my
    half_tr, root = 0.5 * (cxx + cyy), np.sqrt(0.25 * (cxx - cyy) ** 2 + cxy ** 2)
    lam = np.maximum(np.stack([half_tr + root, half_tr - root], 1), 0.0)   # (R, 2) major, minor
    theta = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)
    axis = np.stack([np.cos(theta), np.sin(theta)], 1)             # (R, 2)
    extent = np.sqrt(12.0 * lam + c * c)                           # (R, 2)
    L, Wd = max(cfg.bed_size), min(cfg.bed_size)
    is_bed = (extent[:, 0] >= L - 1e-6) & (extent[:, 1] >= Wd - 1e-6) & (n * c * c >= L * Wd - 1e-6)
    return np.stack([mx, my], 1), axis, extent, is_bed


# ---------------------------------------------------------------------- approach
@lru_cache(maxsize=16)
def _reach_offsets(reach: float, c: float):
    """Cell offsets (K, 2) within ``reach`` of a target cell (nearest first) and, per offset, the
    cells (M_k, 2) a straight step from there onto the target crosses (relative to the target)."""
    r = int(math.floor(reach / c + 1e-9))
    di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    off = np.stack([di.ravel(), dj.ravel()], 1)                    # (K0, 2)
    d = np.hypot(off[:, 0], off[:, 1]) * c
    sel = (d > 0) & (d <= reach + 1e-9)
    off, d = off[sel], d[sel]
    off = off[np.lexsort((off[:, 1], off[:, 0], d))]
    crossed = []
    for o in off:                                                  # K ~ 30 offsets, once per call
        n = int(np.ceil(np.hypot(*o) * 4)) + 1
        t = np.linspace(0.0, 1.0, n)[1:-1, None]
        cells = np.unique(np.floor(o[None] * (1.0 - t) + 0.5).astype(np.int64), axis=0)   # (M, 2)
        keep = ~(np.all(cells == 0, axis=1) | np.all(cells == o, axis=1))
        crossed.append(_frozen(cells[keep]))
    return _frozen(off), tuple(crossed)


def _step_passable(graph: ElevationGraph) -> np.ndarray:
    """(H, W) cells a last step onto a seat or bed may cross: known FLOOR, SEAT or BED."""
    return np.isin(graph.cls, (CellClass.FLOOR, CellClass.SEAT, CellClass.BED))


def approachable(graph: ElevationGraph, targets: np.ndarray, component: int, reach: float) -> np.ndarray:
    """(H, W) bool: the ``targets`` (H, W) cells a body can step onto from a walkable cell of
    walkable region ``component`` within ``reach`` m, the straight step crossing only FLOOR,
    SEAT or BED cells.  One shifted-array test per offset (28 for 0.6 m, 80 for 1.0 m): 0.3 / 1.2 ms
    at 61 x 61 cells."""
    off, crossed = _reach_offsets(reach, graph.cfg.cell)
    stand = graph.component == component
    passable = _step_passable(graph)
    out = np.zeros(graph.shape, dtype=bool)
    for o, cells in zip(off, crossed):
        ok = targets & _shift(stand, int(o[0]), int(o[1]), False)
        for m in cells:
            ok &= _shift(passable, int(m[0]), int(m[1]), False)
        out |= ok
    return out


def approach_cells(graph: ElevationGraph, target, component: int, reach: float) -> np.ndarray:
    """(K, 2) walkable cells of region ``component`` a body can step onto cell ``target`` from
    (as in :func:`approachable`), nearest first."""
    t = np.asarray(target, dtype=np.int64).reshape(2)
    off, crossed = _reach_offsets(reach, graph.cfg.cell)
    cand = t + off                                                 # (K, 2)
    ok = graph.inside(cand)
    ok[ok] = graph.component[cand[ok, 0], cand[ok, 1]] == component
    passable = _step_passable(graph)
    for k in np.flatnonzero(ok):
        m = t + crossed[k]
        ok[k] = bool(graph.inside(m).all() and passable[m[:, 0], m[:, 1]].all())
    return cand[ok]


# ---------------------------------------------------------------------- A*
def _astar(graph: ElevationGraph, start: int, goals: set, target: tuple[float, float], slack: float):
    """Flat cells from ``start`` to the first of ``goals`` reached, or None.  Heuristic: octile
    distance (in cells) to ``target`` when ``slack`` is 0, else max(0, |n - target| - slack),
    admissible for goals within ``slack`` cells of ``target``."""
    bits, offsets = graph._moves
    W = graph.shape[1]
    ti, tj = target

    def h(n: int) -> float:
        i, j = divmod(n, W)
        di, dj = abs(i - ti), abs(j - tj)
        if slack:
            return max(0.0, math.hypot(di, dj) - slack)
        return di + dj + (_SQRT2 - 2.0) * min(di, dj)

    g = {start: 0.0}
    parent = {start: -1}
    closed = set()
    heap = [(h(start), 0.0, start)]
    while heap:
        _, gc, cur = heapq.heappop(heap)
        if cur in closed:
            continue
        if cur in goals:
            path = [cur]
            while parent[path[-1]] != -1:
                path.append(parent[path[-1]])
            return path[::-1]
        closed.add(cur)
        m = bits[cur]
        for k in range(8):
            if m >> k & 1:
                n = cur + offsets[k]
                if n in closed:
                    continue
                ng = gc + _MOVE_COST[k]
                if ng < g.get(n, math.inf):
                    g[n] = ng
                    parent[n] = cur
                    heapq.heappush(heap, (ng + h(n), ng, n))
    return None


def _segments_free(graph: ElevationGraph, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,) whether straight segments from ``a`` (2,) to each of ``b`` (K, 2) stay on walkable cells
    with |Δh| <= kerb between successive samples (c/4 apart along the longest)."""
    length = np.linalg.norm(b - a, axis=1).max(initial=0.0)
    n = max(2, int(np.ceil(length / (0.25 * graph.cfg.cell))) + 1)
    t = np.linspace(0.0, 1.0, n)[None, :, None]                      # (1, n, 1)
    p = a[None, None] * (1.0 - t) + b[:, None] * t                   # (K, n, 2)
    ij = graph.cell_of(p.reshape(-1, 2))                             # (K n, 2)
    inside = graph.inside(ij)
    ij = np.where(inside[:, None], ij, 0)
    walk = (graph.walkable[ij[:, 0], ij[:, 1]] & inside).reshape(len(b), n)
    h = graph.height[ij[:, 0], ij[:, 1]].reshape(len(b), n)
    steps = np.abs(np.diff(h, axis=1)) <= graph.cfg.kerb             # (K, n-1), NaN -> False
    return walk.all(1) & steps.all(1)


def _shortcut(graph: ElevationGraph, pts: np.ndarray) -> np.ndarray:
    """Greedy shortcutting: from each kept vertex jump to the farthest one in free line of sight."""
    out = [pts[0]]
    i, n = 0, len(pts)
    while i < n - 1:
        ok = _segments_free(graph, pts[i], pts[i + 1:])              # (n - i - 1,)
        ok[0] = True                                                 # neighbouring A* cells are joined
        i = i + 1 + int(np.flatnonzero(ok)[-1])
        out.append(pts[i])
    return np.array(out)


def nearest_cell(graph: ElevationGraph, mask: np.ndarray, xy: np.ndarray, radius: float) -> Optional[np.ndarray]:
    """Cell (2,) of ``mask`` whose centre is nearest to ``xy`` within ``radius``, else None."""
    c = graph.cfg.cell
    ij0 = graph.cell_of(xy)[0]
    r = int(math.ceil(radius / c)) + 1
    lo = np.maximum(ij0 - r, 0)
    hi = np.minimum(ij0 + r + 1, graph.shape)
    if (hi <= lo).any():
        return None
    sub = np.argwhere(mask[lo[0]:hi[0], lo[1]:hi[1]]) + lo          # (K, 2)
    if not len(sub):
        return None
    d = np.linalg.norm(graph.centre(sub) - xy, axis=1)
    k = int(np.argmin(d))
    return sub[k] if d[k] <= radius + 1e-9 else None


def _fmt(xy) -> str:
    return "(" + ", ".join(f"{v:.2f}" for v in np.asarray(xy, dtype=np.float64).ravel()) + ")"


def start_cell(graph: ElevationGraph, start_xy) -> tuple[np.ndarray, np.ndarray]:
    """(start xy (2,), walkable cell (2,)) for a start; off walkable floor the nearest walkable
    cell centre within ``snap_radius``.  Raises :class:`Unreachable` (``start``)."""
    s = np.asarray(start_xy, dtype=np.float64).ravel()[:2]
    if s.size != 2 or not np.isfinite(s).all():
        raise Unreachable("invalid", f"the start {start_xy} is not a finite (x, y)")
    ij = graph.cell_of(s)[0]
    if graph.inside(ij[None])[0] and graph.walkable[ij[0], ij[1]]:
        return s, ij
    cell = nearest_cell(graph, graph.walkable, s, graph.cfg.snap_radius)
    if cell is None:
        where = "outside the graph window" if not graph.inside(ij[None])[0] else \
            f"on a {CellClass(int(graph.cls[ij[0], ij[1]])).name} cell"
        raise Unreachable("start", f"the start {_fmt(s)} is {where} and no walkable cell lies within "
                                   f"snap_radius={graph.cfg.snap_radius} m (body radius {graph.cfg.body_radius} m)")
    return graph.centre(cell)[0], cell


def plan(graph: ElevationGraph, start_xy, goal_xy, yaw0: float = 0.0, reach: Optional[float] = None) -> Route:
    """Route from ``start_xy`` to ``goal_xy`` (world xy) on ``graph`` (see the module docstring);
    a goal on a SEAT or BED cell ends with the step onto it.  ``yaw0`` is the arrival yaw of a
    route that does not move; ``reach`` replaces the config's reach (or bed_reach) for the step
    onto a seat or bed.  Raises :class:`Unreachable`.  0.4-1.1 ms in a 61 x 61-cell room."""
    cfg = graph.cfg
    s_xy, s_ij = start_cell(graph, start_xy)
    g = np.asarray(goal_xy, dtype=np.float64).ravel()
    if g.size not in (2, 3) or not np.isfinite(g).all():
        raise Unreachable("invalid", f"the goal {goal_xy} is not a finite (x, y)")
    g = g[:2]
    g_ij = graph.cell_of(g)[0]
    if not graph.inside(g_ij[None])[0]:
        lo, hi = graph.bounds
        raise Unreachable("outside", f"the goal {_fmt(g)} lies outside the elevation graph window "
                                     f"x {lo[0]:.2f}..{hi[0]:.2f}, y {lo[1]:.2f}..{hi[1]:.2f}")
    klass = CellClass(int(graph.cls[g_ij[0], g_ij[1]]))
    comp = int(graph.component[s_ij[0], s_ij[1]])
    if klass == CellClass.UNKNOWN:
        raise Unreachable("unknown", f"the goal {_fmt(g)} lies on unknown ground (no scan point in its cell)")
    if klass == CellClass.OBSTACLE:
        rel = graph.height[g_ij[0], g_ij[1]] - graph.z_floor
        raise Unreachable("obstacle", f"the goal {_fmt(g)} lies inside an obstacle (surface {rel:+.2f} m from "
                                      "the floor, neither floor, seat nor bed)")
    onto = klass in (CellClass.SEAT, CellClass.BED)
    W = graph.shape[1]
    if onto:
        if reach is None:
            reach = cfg.bed_reach if klass == CellClass.BED else cfg.reach
        stand = approach_cells(graph, g_ij, comp, reach)
        if not len(stand):
            raise Unreachable("no_approach", f"the goal {_fmt(g)} is on a {klass.name} but no walkable cell "
                                             f"connected to the start lies within reach {reach} m of it with a "
                                             "free step onto it")
        goals = set((stand[:, 0] * W + stand[:, 1]).tolist())
        slack = reach / cfg.cell
        end_xy = graph.centre(g_ij)[0]
    else:
        free = graph.point_clearance(g)
        walk = bool(graph.walkable[g_ij[0], g_ij[1]])
        if walk and free >= cfg.body_radius - 1e-9:
            t_ij, end_xy = g_ij, g
        else:
            t_ij = None if free < cfg.body_radius - 1e-9 and not walk else \
                nearest_cell(graph, graph.walkable, g, cfg.goal_snap_radius)
            if t_ij is None:
                raise Unreachable("clearance", f"the goal {_fmt(g)} is {free:.2f} m from an obstacle or unknown "
                                               f"ground, closer than the body radius {cfg.body_radius} m, or no "
                                               f"walkable cell lies within goal_snap_radius={cfg.goal_snap_radius} m")
            end_xy = graph.centre(t_ij)[0]
        g_comp = int(graph.component[t_ij[0], t_ij[1]])
        if g_comp != comp:
            n_s, n_g = int((graph.component == comp).sum()), int((graph.component == g_comp).sum())
            raise Unreachable("disconnected", f"no path from {_fmt(s_xy)} to {_fmt(end_xy)}: the goal's walkable "
                                              f"region ({n_g} cells) is not connected to the start's ({n_s} "
                                              "cells); a wall, an obstacle, a gap narrower than the body or a "
                                              f"step higher than kerb={cfg.kerb} m separates them")
        goals = {int(t_ij[0] * W + t_ij[1])}
        slack = 0.0
    target_ij = (float(g_ij[0]), float(g_ij[1]))
    path = _astar(graph, int(s_ij[0] * W + s_ij[1]), goals, target_ij, slack)
    if path is None:                                                  # components say it exists
        raise Unreachable("disconnected", f"no path from {_fmt(s_xy)} to {_fmt(g)} on the walkable graph")
    cells = np.stack(np.divmod(np.asarray(path, dtype=np.int64), W), axis=1)     # (C, 2)
    pts = graph.centre(cells)                                        # (C, 2)
    if len(pts) == 1:
        pts = s_xy[None] if onto else np.stack([s_xy, end_xy])
    else:
        pts[0] = s_xy
        if not onto:
            pts[-1] = end_xy
    pts = _shortcut(graph, pts) if len(pts) > 1 else pts
    dense = resample(pts, cfg.cell) if len(pts) > 1 else pts
    if onto:
        dense = np.vstack([dense, end_xy[None]])
    seg = np.diff(dense, axis=0)                                      # (P-1, 2)
    moving = np.flatnonzero(np.linalg.norm(seg, axis=1) > 1e-9)
    yaw = float(np.arctan2(seg[moving[-1], 1], seg[moving[-1], 0])) if len(moving) else float(yaw0)
    surface = graph.height_at(dense)
    return Route(dense, float(arc_lengths(dense)[-1]), yaw, surface, cells, onto)


def plan_towards(graph: ElevationGraph, start_xy, goal_xy, yaw0: float = 0.0) -> Route:
    """Route from ``start_xy`` to the walkable cell of the start's region nearest (in xy) to
    ``goal_xy``: where to wait while the way to a goal is cut (a person standing in a doorway, a
    car on the crossing).  The graph is rebuilt from every cloud, so once the obstacle has moved
    :func:`plan` reaches the goal again.  Raises :class:`Unreachable` (``start``, ``invalid``)."""
    s_xy, s_ij = start_cell(graph, start_xy)
    g = np.asarray(goal_xy, dtype=np.float64).ravel()[:2]
    if g.size != 2 or not np.isfinite(g).all():
        raise Unreachable("invalid", f"the goal {goal_xy} is not a finite (x, y)")
    cells = np.argwhere(graph.component == graph.component[s_ij[0], s_ij[1]])     # (K, 2), holds s_ij
    end = cells[int(np.argmin(np.linalg.norm(graph.centre(cells) - g, axis=1)))]
    return plan(graph, s_xy, graph.centre(end)[0], yaw0)

"""A* paths on the walkable floor grid, shortcut, smoothed and resampled.

Grid preparation (once per scene, vectorised): the walkable raster is
inflated by the body radius with a Euclidean distance transform.  Search:
8-connected A* with octile heuristic; diagonal moves may not cut the corner
of a blocked cell.  Post-processing: greedy shortcutting (a vertex is
dropped while the straight segment stays in free space), a few
corner-cutting passes (Chaikin) kept only when still collision-free, and
resampling at a fixed spacing (:func:`demos_ros.core.polyline.resample`).
Every segment of the result is checked against the inflated grid at a
quarter-cell step.
"""
from __future__ import annotations

import heapq
import logging
import math
from dataclasses import dataclass

import numpy as np

from demos_ros.core.polyline import resample
from demos_ros.core.world.config import GridConfig, PlannerConfig
from demos_ros.core.world.scene import Scene
from demos_ros.core.world.semantics import FloorGrid, build_floor_grid, nearest_free_cell

log = logging.getLogger(__name__)

_SQRT2 = math.sqrt(2.0)


class NoPathError(ValueError):
    """No collision-free path exists; the message says whether the start or the
    goal is blocked or the two lie in disconnected free regions."""


@dataclass(frozen=True)
class PlannedPath:
    """A collision-free polyline: points (P, 2) at ~``spacing``, heading ``yaw``
    (P,) along the path, floor height ``z`` (P,), total ``length`` (m), and the
    raw A* cells (C, 2) as (row, col)."""

    points: np.ndarray
    yaw: np.ndarray
    z: np.ndarray
    length: float
    cells: np.ndarray


def astar(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray | None:
    """8-connected A* on a boolean grid; cells (C, 2) from start to goal or None."""
    H, W = free.shape
    s = start[0] * W + start[1]
    g_goal = goal[0] * W + goal[1]
    flat_free = free.ravel()
    g = np.full(H * W, np.inf)
    parent = np.full(H * W, -1, dtype=np.int64)
    closed = np.zeros(H * W, dtype=bool)
    g[s] = 0.0
    gi, gj = goal

    def h(i, j):
        di, dj = abs(i - gi), abs(j - gj)
        return (di + dj) + (_SQRT2 - 2.0) * min(di, dj)

    heap = [(h(*start), 0.0, s)]
    moves = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
             (-1, -1, _SQRT2), (-1, 1, _SQRT2), (1, -1, _SQRT2), (1, 1, _SQRT2)]
    while heap:
        _, gc, cur = heapq.heappop(heap)
        if closed[cur]:
            continue
        if cur == g_goal:
            break
        closed[cur] = True
        ci, cj = divmod(cur, W)
        for di, dj, cost in moves:
            ni, nj = ci + di, cj + dj
            if ni < 0 or nj < 0 or ni >= H or nj >= W:
                continue
            n = ni * W + nj
            if not flat_free[n] or closed[n]:
                continue
            if di and dj and not (flat_free[ci * W + nj] and flat_free[ni * W + cj]):
                continue                                   # no corner cutting
            ng = gc + cost
            if ng < g[n]:
                g[n] = ng
                parent[n] = cur
                heapq.heappush(heap, (ng + h(ni, nj), ng, n))
    if not np.isfinite(g[g_goal]):
        return None
    path = [g_goal]
    while path[-1] != s:
        path.append(int(parent[path[-1]]))
    idx = np.array(path[::-1])
    return np.stack([idx // W, idx % W], axis=1)


def segment_free(free: np.ndarray, grid: FloorGrid, a: np.ndarray, b: np.ndarray) -> bool:
    """True when the straight segment a-b (world xy) stays on free cells."""
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / (0.25 * grid.resolution))) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    ij = grid.cell_of(a[None] * (1 - t) + b[None] * t)            # (n, 2)
    if not grid.inside(ij).all():
        return False
    return bool(free[ij[:, 0], ij[:, 1]].all())


def polyline_free(free: np.ndarray, grid: FloorGrid, pts: np.ndarray) -> bool:
    return all(segment_free(free, grid, pts[k], pts[k + 1]) for k in range(len(pts) - 1))


def shortcut(free: np.ndarray, grid: FloorGrid, pts: np.ndarray) -> np.ndarray:
    """Greedy shortcutting: from each kept vertex jump to the farthest visible one."""
    out = [pts[0]]
    i = 0
    n = len(pts)
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not segment_free(free, grid, pts[i], pts[j]):
            j -= 1
        out.append(pts[j])
        i = j
    return np.array(out)


def chaikin(pts: np.ndarray) -> np.ndarray:
    """One corner-cutting pass; end points kept."""
    if len(pts) < 3:
        return pts
    a, b = pts[:-1], pts[1:]
    q = 0.75 * a + 0.25 * b
    r = 0.25 * a + 0.75 * b
    mid = np.stack([q, r], axis=1).reshape(-1, 2)[1:-1]           # (2*(P-1)-2, 2)
    return np.vstack([pts[:1], mid, pts[-1:]])


def headings(pts: np.ndarray) -> np.ndarray:
    """Yaw (P,) of the path tangent at every point."""
    if len(pts) < 2:
        return np.zeros(len(pts))
    d = np.gradient(pts, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


class Planner:
    """Holds a scene's floor grid and inflated free space; plans paths on it."""

    def __init__(self, grid: FloorGrid, body_radius: float = 0.25, cfg: PlannerConfig = PlannerConfig()):
        self.grid = grid
        self.cfg = cfg
        self.body_radius = float(body_radius)
        self.free = grid.free_space(self.body_radius)             # (H, W) bool, inflated

    @classmethod
    def from_scene(cls, scene: Scene, grid_cfg: GridConfig = GridConfig(),
                   cfg: PlannerConfig = PlannerConfig()) -> "Planner":
        return cls(build_floor_grid(scene, grid_cfg), grid_cfg.body_radius, cfg)

    def with_blocked(self, blocked: np.ndarray) -> "Planner":
        """A planner whose free space also excludes ``blocked`` (H, W) cells."""
        p = object.__new__(Planner)
        p.grid, p.cfg, p.body_radius = self.grid, self.cfg, self.body_radius
        p.free = self.free & ~blocked
        return p

    def is_free(self, xy: np.ndarray) -> np.ndarray:
        """(N,) whether points (N, 2) lie in inflated free space."""
        ij = self.grid.cell_of(xy)
        ok = self.grid.inside(ij)
        out = np.zeros(len(ij), dtype=bool)
        out[ok] = self.free[ij[ok, 0], ij[ok, 1]]
        return out

    def _endpoint(self, xy, what: str) -> tuple[np.ndarray, np.ndarray]:
        xy = np.asarray(xy, dtype=np.float64).reshape(2)
        if self.is_free(xy[None])[0]:
            return xy, self.grid.cell_of(xy[None])[0]
        cell = nearest_free_cell(self.free, self.grid, xy, self.cfg.snap_radius)
        if cell is None:
            raise NoPathError(f"the {what} {tuple(np.round(xy, 3))} is blocked: no free cell within "
                              f"snap_radius={self.cfg.snap_radius} m (body radius {self.body_radius} m)")
        return self.grid.cell_center(cell[None])[0], cell

    def plan(self, start, goal) -> PlannedPath:
        """Collision-free path from ``start`` to ``goal`` (world xy); raises
        :class:`NoPathError` when there is none."""
        a, ca = self._endpoint(start, "start")
        b, cb = self._endpoint(goal, "goal")
        cells = astar(self.free, (int(ca[0]), int(ca[1])), (int(cb[0]), int(cb[1])))
        if cells is None:
            raise NoPathError(f"no path from {tuple(np.round(a, 2))} to {tuple(np.round(b, 2))}: they lie in "
                              "disconnected free regions of the inflated floor grid")
        pts = self.grid.cell_center(cells)
        pts[0], pts[-1] = a, b
        pts = shortcut(self.free, self.grid, pts)
        for _ in range(self.cfg.smoothing_iterations):
            smooth = chaikin(pts)
            if not polyline_free(self.free, self.grid, smooth):
                break
            pts = smooth
        dense = resample(pts, self.cfg.spacing)
        length = float(np.linalg.norm(np.diff(dense, axis=0), axis=1).sum())
        return PlannedPath(dense, headings(dense), self.grid.floor_height(dense), length, cells)

    def try_plan(self, start, goal) -> PlannedPath | None:
        """Like :meth:`plan` but returns None (and logs why) when there is no path."""
        try:
            return self.plan(start, goal)
        except NoPathError as exc:
            log.info("planner: %s", exc)
            return None

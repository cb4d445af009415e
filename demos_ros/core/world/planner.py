"""A* paths on the walkable floor grid, shortcut, smoothed and resampled.

Grid preparation (once per scene, vectorised): the walkable raster is
inflated by the body radius with a Euclidean distance transform.  Search:
8-connected A* with octile heuristic; diagonal moves may not cut the corner
of a blocked cell.  Post-processing: greedy shortcutting (a vertex is
dropped while the straight segment stays in free space), corners rounded
by circular arcs of up to ``turn_radius`` (each the widest that stays in
free space: a walker turns over steps, not on the spot at a vertex), a few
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


def fillet(a: np.ndarray, p: np.ndarray, b: np.ndarray, radius: float, reach: tuple[float, float] = (0.5, 0.5),
           step: float = 0.05) -> np.ndarray:
    """(M, 2) circular arc rounding the corner ``p`` between the segments from ``a`` and to ``b``.

    The arc is tangent to both segments, of ``radius`` or less where its
    tangent points would lie further from ``p`` than ``reach`` (shares of the
    segment lengths before and after ``p``); points every ``step`` m, first and
    last the tangent points.  A straight corner gives ``p`` alone.
    """
    u1, u2 = p - a, b - p
    l1, l2 = float(np.linalg.norm(u1)), float(np.linalg.norm(u2))
    u1, u2 = u1 / max(l1, 1e-12), u2 / max(l2, 1e-12)
    cross = u1[0] * u2[1] - u1[1] * u2[0]
    phi = math.atan2(abs(cross), float(u1 @ u2))                   # turn angle, 0 = straight on
    if phi < 1e-3:
        return p[None].copy()
    d = min(radius * math.tan(0.5 * phi), reach[0] * l1, reach[1] * l2)   # tangent length
    r = d / math.tan(0.5 * phi)
    side = 1.0 if cross > 0 else -1.0                                # left (+) or right turn
    t1 = p - u1 * d
    c = t1 + side * r * np.array([-u1[1], u1[0]])                    # arc centre
    a0 = math.atan2(t1[1] - c[1], t1[0] - c[0])
    ang = a0 + side * np.linspace(0.0, phi, max(2, int(math.ceil(r * phi / step)) + 1))   # (M,)
    return c + r * np.stack([np.cos(ang), np.sin(ang)], -1)


def round_corners(free: np.ndarray, grid: FloorGrid, pts: np.ndarray, radius: float,
                  min_radius: float = 0.1) -> np.ndarray:
    """The polyline ``pts (P, 2)`` with every corner replaced by the widest collision-free
    :func:`fillet` of at most ``radius`` (halved down to ``min_radius``; a corner where none
    fits stays).  A walker follows it without turning on the spot at a vertex."""
    if len(pts) < 3 or radius <= 0:
        return pts
    out = [pts[:1]]
    last = len(pts) - 2
    for i in range(1, len(pts) - 1):
        reach = (0.5 if i > 1 else 0.9, 0.5 if i < last else 0.9)   # end segments belong to one corner
        r, arc = radius, pts[i][None]
        while r >= min_radius:
            cand = fillet(pts[i - 1], pts[i], pts[i + 1], r, reach)
            if polyline_free(free, grid, cand):
                arc = cand
                break
            r *= 0.5
        out.append(arc)
    out.append(pts[-1:])
    return np.vstack(out)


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
        pts = round_corners(self.free, self.grid, pts, self.cfg.turn_radius)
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

"""Elevation graph of a perceived cloud: cell classes, walkability, A* routes and why a route is refused."""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.synthesis.elevation_graph import (CellClass, ElevationGraph, ElevationGraphConfig,
                                                      ElevationGraphError, Unreachable, plan)
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.planner import Planner
from synthesis_scenes import (BOX, DOOR_Y, SEAT, WALL_X, dense, furnished_cloud, inside, noisy, procedural_room,
                              top_cloud, wall_cloud)
from scene_clouds import floor_cloud

CFG = ElevationGraphConfig()


@pytest.fixture(scope="module")
def room():
    return ElevationGraph.build(furnished_cloud(), (0.0, 0.0), 0.0)


@pytest.fixture(scope="module")
def world_room():
    return procedural_room(0)


@pytest.fixture(scope="module")
def door():
    return ElevationGraph.build(wall_cloud(door=True), (0.0, 0.0), 0.0)


def _cls(g, x, y):
    return CellClass(int(g.class_at(np.array([[x, y]]))[0]))


def _blocked_distance(g, xy, points):
    """(N,) distance from points (N, 2) to the nearest obstacle point of the cloud ``points`` (above
    the floor band, below max_height) or the square of a cell blocked without one (unknown ground,
    the scan's end)."""
    z = points[:, 2] - g.z_floor
    obst = points[(np.abs(z) > g.cfg.step) & (z <= g.cfg.max_height), :2].astype(np.float64)   # (M, 2)
    d_pts = np.array([np.linalg.norm(obst - p, axis=1).min() for p in xy])
    whole = np.argwhere(g.blocked & np.isin(g.cls, (CellClass.UNKNOWN, CellClass.FLOOR)))
    lo = g.origin + whole * g.cfg.cell                                          # (K, 2)
    gap = np.maximum(np.maximum(lo[None] - xy[:, None], xy[:, None] - (lo[None] + g.cfg.cell)), 0.0)  # (N, K, 2)
    return np.minimum(d_pts, np.linalg.norm(gap, axis=2).min(axis=1))


def test_cell_classes_follow_the_surface_height(room):
    assert _cls(room, 2.5, -2.0) == CellClass.FLOOR
    assert _cls(room, 0.7, 0.0) == CellClass.OBSTACLE                       # the 0.8 m box
    assert _cls(room, -1.75, 1.25) == CellClass.SEAT                        # 0.45 m: idle -> sit height
    assert _cls(room, -1.5, -2.1) == CellClass.BED                          # 0.5 m, 2.0 x 1.0 m
    assert _cls(room, 2.1, 1.8) == CellClass.OBSTACLE                       # under a 0.75 m table top
    assert _cls(room, 4.5, 0.0) == CellClass.UNKNOWN                        # no points beyond the floor
    assert room.height_at(np.array([[-1.75, 1.25]]))[0] == pytest.approx(0.45, abs=0.02)
    assert not room.walkable[room.cls != CellClass.FLOOR].any()


def test_a_ceiling_is_walked_under_but_a_lamp_blocks():
    lamp = ((1.8, -2.2), (2.2, -1.8))
    pts = np.concatenate([furnished_cloud(ceiling=True), noisy(top_cloud(*lamp, 1.5))])
    g = ElevationGraph.build(pts, (0.0, 0.0), 0.0)
    assert _cls(g, -2.0, 0.0) == CellClass.FLOOR and g.walkable[tuple(g.cell_of([[-2.0, 0.0]])[0])]
    assert _cls(g, 2.0, -2.0) == CellClass.OBSTACLE
    assert g.height_at(np.array([[0.0, 2.0]]))[0] < 0.05                    # not the ceiling at 2.5 m


def test_a_bed_needs_a_lying_sized_region_also_when_turned():
    small = ((0.0, 0.0, 0.0), (1.0, 0.6, 0.5))                               # 1.0 x 0.6 m at bed height
    g = ElevationGraph.build(noisy(np.concatenate([floor_cloud(x=(-3, 3), y=(-3, 3), step=0.04),
                                                   top_cloud(small[0], small[1], 0.5)])), (0.0, 0.0), 0.0)
    assert _cls(g, 0.5, 0.3) == CellClass.SEAT
    # a 2.0 x 1.0 m bed turned by 40 degrees
    u, v = np.meshgrid(np.arange(-1.0, 1.0, 0.04), np.arange(-0.5, 0.5, 0.04), indexing="ij")
    a = np.deg2rad(40.0)
    top = np.stack([np.cos(a) * u.ravel() - np.sin(a) * v.ravel(), np.sin(a) * u.ravel() + np.cos(a) * v.ravel(),
                    np.full(u.size, 0.55)], -1)
    g = ElevationGraph.build(noisy(np.concatenate([floor_cloud(x=(-3, 3), y=(-3, 3), step=0.04), top])),
                             (0.0, 0.0), 0.0)
    assert _cls(g, 0.0, 0.0) == CellClass.BED
    k = g.region[tuple(g.cell_of([[0.0, 0.0]])[0])]
    assert abs(np.dot(g.region_axis[k], (np.cos(a), np.sin(a)))) > 0.98      # the long axis is found


def test_walkable_cells_keep_the_body_radius_from_obstacles(room):
    centres = room.centre(np.argwhere(room.walkable))
    assert len(centres) > 200
    assert _blocked_distance(room, centres, furnished_cloud()).min() >= CFG.body_radius - 1e-9
    xy = np.array([[1.15, 0.0], [1.6, 0.0]])                                 # 0.15 m and 0.6 m from the box
    assert not room.walkable[tuple(room.cell_of(xy[:1])[0])] and room.walkable[tuple(room.cell_of(xy[1:])[0])]
    wide = ElevationGraph.build(furnished_cloud(), (0.0, 0.0), 0.0, dataclasses.replace(CFG, body_radius=0.5))
    assert not (wide.walkable & ~room.walkable).any() and wide.walkable.sum() < room.walkable.sum()
    assert _blocked_distance(wide, wide.centre(np.argwhere(wide.walkable)), furnished_cloud()).min() >= 0.5 - 1e-9


def test_a_sampling_hole_is_filled_but_unscanned_ground_blocks():
    pts = furnished_cloud()
    hole = inside(pts[:, :2], ((2.01, -0.19), (2.19, -0.01)))                # one empty cell in open floor
    g = ElevationGraph.build(pts[~hole], (0.0, 0.0), 0.0)
    assert g.walkable[tuple(g.cell_of([[2.1, -0.1]])[0])]
    gap = inside(pts[:, :2], ((1.6, -2.0), (2.6, -1.0)))                     # a 1 x 1 m patch never scanned
    g = ElevationGraph.build(pts[~gap], (0.0, 0.0), 0.0)
    assert _cls(g, 2.1, -1.5) == CellClass.UNKNOWN
    assert not g.walkable[tuple(g.cell_of([[2.1, -0.85]])[0])]              # 0.15 m from the unknown patch
    with pytest.raises(Unreachable, match="unknown ground") as e:
        plan(g, (-0.5, 0.5), (2.1, -1.5))
    assert e.value.kind == "unknown"


def test_a_path_goes_around_an_obstacle(room):
    r = plan(room, (-0.3, 0.0), (2.0, 0.0))
    assert np.allclose(r.points[0], (-0.3, 0.0)) and np.allclose(r.points[-1], (2.0, 0.0))
    line = dense(r.points)
    assert not inside(line, BOX, margin=CFG.body_radius - 0.15).any()
    assert room.walkable[tuple(room.cell_of(line).T)].all()
    assert r.length > 2.3 + 0.2                                              # a detour, not the straight line
    assert np.allclose(np.linalg.norm(np.diff(r.points, axis=0), axis=1).max(), CFG.cell, atol=0.02)
    assert abs(r.yaw) < np.pi / 2                                            # arriving in +x


def test_a_path_goes_through_a_doorway(door):
    r = plan(door, (-2.0, 1.5), (2.0, 1.5))
    line = dense(r.points)
    at_wall = np.abs(line[:, 0]) <= WALL_X[1] + 0.1
    assert at_wall.any() and np.all((line[at_wall, 1] > DOOR_Y[0]) & (line[at_wall, 1] < DOOR_Y[1]))
    assert door.walkable[tuple(door.cell_of(line).T)].all()


def test_a_goal_behind_a_wall_without_a_door_is_unreachable():
    g = ElevationGraph.build(wall_cloud(door=False), (0.0, 0.0), 0.0)
    with pytest.raises(Unreachable, match="not connected") as e:
        plan(g, (-2.0, 1.5), (2.0, 1.5))
    assert e.value.kind == "disconnected"


@pytest.mark.parametrize("goal, kind, words", [
    ((0.7, 0.0), "obstacle", "inside an obstacle"),
    ((1.05, 0.62), "clearance", "closer than the body radius"),      # 0.13 m from the BOX corner
    ((4.5, 0.0), "unknown", "unknown ground"),
    ((30.0, 0.0), "outside", "outside the elevation graph window"),
    ((np.nan, 0.0), "invalid", "not a finite"),
])
def test_bad_goals_are_refused_with_the_reason(room, goal, kind, words):
    with pytest.raises(Unreachable, match=words) as e:
        plan(room, (-0.3, 0.0), goal)
    assert e.value.kind == kind


def test_a_start_off_walkable_floor_is_snapped_or_refused(room):
    r = plan(room, (1.05, 0.0), (2.0, -2.0))                                 # 0.05 m from the box
    assert room.walkable[tuple(room.cell_of(r.points[:1])[0])]
    assert np.linalg.norm(r.points[0] - (1.05, 0.0)) <= CFG.snap_radius
    far = ElevationGraph.build(furnished_cloud(), (0.0, 0.0), 0.0, dataclasses.replace(CFG, snap_radius=0.2))
    with pytest.raises(Unreachable, match="start") as e:
        plan(far, (0.7, 0.0), (2.0, -2.0))
    assert e.value.kind == "start"


def test_a_seat_goal_ends_with_a_step_onto_the_seat(room):
    seat = np.array([-1.7, 1.3])
    r = plan(room, (1.5, -1.0), seat)
    assert r.onto and _cls(room, *r.points[-1]) == CellClass.SEAT
    before = r.points[-2]
    assert room.walkable[tuple(room.cell_of(before[None])[0])]
    assert np.linalg.norm(r.points[-1] - before) <= CFG.reach + 1e-9
    assert inside(r.points[-1:], SEAT).all()
    rb = plan(room, (1.5, -1.0), (-1.5, -2.1))                              # the bed: within bed_reach
    assert rb.onto and _cls(room, *rb.points[-1]) == CellClass.BED
    assert np.linalg.norm(rb.points[-1] - rb.points[-2]) <= CFG.bed_reach + 1e-9


def test_bad_clouds_and_configs_are_refused():
    with pytest.raises(ElevationGraphError, match=r"\(N, 3\)"):
        ElevationGraph.build(np.zeros((10, 2)), (0, 0), 0.0)
    with pytest.raises(ElevationGraphError, match="z_floor"):
        ElevationGraph.build(np.zeros((10, 3)), (0, 0), float("nan"))
    with pytest.raises(ValueError, match="seat_height"):
        ElevationGraphConfig(seat_height=(0.1, 0.6))
    pts = furnished_cloud()
    pts[:50] = np.nan                                                        # dropped, not fatal
    g = ElevationGraph.build(pts, (0.0, 0.0), 0.0, bounds=((-3.0, -3.0), (3.0, 3.0)))
    assert g.shape == (30, 30) and np.allclose(g.bounds, [[-3, -3], [3, 3]])


def test_a_procedural_room_scan_matches_its_furniture(world_room):
    scene, semantics, pts = world_room
    g = ElevationGraph.build(pts, pts[:, :2].mean(0), 0.0)
    # walkable cells are free floor in the scene's ground truth (radius 0.25 m there, 0.3 m here)
    truth = Planner.from_scene(scene, WorldConfig().grid, WorldConfig().planner)
    assert truth.is_free(g.centre(np.argwhere(g.walkable))).mean() > 0.97
    chairs = [s for s in semantics.seats if s.kind == "chair"]
    on_seat = [_cls(g, *s.position[:2]) == CellClass.SEAT for s in chairs]
    assert sum(on_seat) >= len(chairs) - 1
    for s, ok in zip(chairs, on_seat):
        if ok:
            assert g.height_at(np.array([s.position[:2]]))[0] == pytest.approx(s.height, abs=0.03)
    for b in semantics.beds:
        assert _cls(g, *b.center[:2]) == CellClass.BED
    for d in scene.doors:                                                    # through every door to its landing
        out = np.array([np.cos(d.yaw), np.sin(d.yaw)])
        r = plan(g, np.asarray(d.center) - 0.8 * out, np.asarray(d.center) + 0.8 * out)
        assert r.length == pytest.approx(1.6, abs=0.25)


def _binning_reference(pts, g):
    """Height, count and top-surface count per cell, point by point as the module docstring says
    (float64 cell coordinates; the straightforward formulation the graph's binning must equal)."""
    H, W = g.shape
    u = (pts[:, 0].astype(np.float64) - g.origin[0]) / g.cfg.cell
    v = (pts[:, 1].astype(np.float64) - g.origin[1]) / g.cfg.cell
    keep = (u >= 0) & (u < H) & (v >= 0) & (v < W) & (pts[:, 2] <= g.z_floor + g.cfg.max_height)
    flat = u[keep].astype(np.int64) * W + v[keep].astype(np.int64)
    zk = pts[keep, 2].astype(np.float64)
    top = np.full(H * W, -np.inf)
    np.maximum.at(top, flat, zk)
    count = np.bincount(flat, minlength=H * W).reshape(H, W)
    on_top = zk >= top[flat] - g.cfg.top_band
    top_count = np.bincount(flat[on_top], minlength=H * W).reshape(H, W)
    return np.where(count > 0, top.reshape(H, W), np.nan), count, top_count


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_binning_equals_the_point_by_point_definition(seed):
    rng = np.random.default_rng(seed)
    pts = noisy(furnished_cloud(), seed)
    edges = np.stack([rng.integers(-10, 10, 400) * CFG.cell, rng.integers(-10, 10, 400) * CFG.cell,
                      rng.uniform(0.0, 2.2, 400)], 1)                          # on cell borders (float32-rounded)
    far = np.array([[1e4, 0.0, 0.1], [-1e4, 0.0, 0.1], [0.0, 3e9, 0.1], [0.5, 0.5, 5.0]])
    pts = np.concatenate([pts, edges, far]).astype(np.float32)
    for cloud in (pts, pts.astype(np.float64)):
        g = ElevationGraph.build(cloud, (0.3, -0.2), 0.0, dataclasses.replace(CFG, fill_min_known=0))  # no hole filling
        height, count, top_count = _binning_reference(cloud, g)
        np.testing.assert_array_equal(g.count, count)
        np.testing.assert_array_equal(g.height, height)
        most = np.max(np.stack([np.roll(np.pad(top_count, 1), (di, dj), (0, 1))[1:-1, 1:-1]
                                for di in (-1, 0, 1) for dj in (-1, 0, 1)]), 0)
        np.testing.assert_array_equal(g.coverage, top_count / np.maximum(most, 1.0))

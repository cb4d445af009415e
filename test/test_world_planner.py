"""A* planner on the walkable grid: collision-free, reaches the goal, clear failures."""
import numpy as np
import pytest

from demos_ros.core.world.config import GridConfig, PlannerConfig
from demos_ros.core.world.layout import generate_room, generate_street
from demos_ros.core.world.planner import NoPathError, Planner, segment_free
from demos_ros.core.world.scene import Primitive, Scene, SceneObject
from demos_ros.core.world.semantics import build_floor_grid, build_semantics


def _corridor(gap: bool) -> Scene:
    """6 x 4 m floor split by a wall at x = 3 with (or without) a 1 m gap at y in [2.8, 3.8]."""
    prims = [("floor", Primitive("box", (3.0, 2.0, -0.05), (6.0, 4.0, 0.1)))]
    if gap:
        prims.append(("wall", Primitive("box", (3.0, 1.4, 1.25), (0.1, 2.8, 2.5))))
        prims.append(("wall", Primitive("box", (3.0, 3.9, 1.25), (0.1, 0.2, 2.5))))
    else:
        prims.append(("wall", Primitive("box", (3.0, 2.0, 1.25), (0.1, 4.0, 2.5))))
    objs = tuple(SceneObject(i, k, p.center, 0.0, p.size, (p,)) for i, (k, p) in enumerate(prims))
    return Scene("corridor", "room", 0, (0, 0, 6, 4), 2.5, objs)


def _check_path(planner: Planner, path, start, goal):
    assert np.allclose(path.points[0], start) and np.allclose(path.points[-1], goal)
    assert planner.is_free(path.points).all()
    for a, b in zip(path.points[:-1], path.points[1:]):
        assert segment_free(planner.free, planner.grid, a, b)
    steps = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    assert steps.max() <= planner.cfg.spacing + 1e-9
    assert path.yaw.shape == (len(path.points),) and np.isfinite(path.z).all()


def test_path_goes_through_the_gap_collision_free():
    planner = Planner.from_scene(_corridor(gap=True))
    start, goal = np.array([1.0, 1.0]), np.array([5.0, 1.0])
    path = planner.plan(start, goal)
    _check_path(planner, path, start, goal)
    assert path.points[:, 1].max() > 2.9, "the path detours through the gap"
    assert path.length > 4.5
    turn = np.abs(np.angle(np.exp(1j * np.diff(path.yaw)))).sum()
    assert turn > 1.0, "the path turns"
    # the inflated grid keeps the body radius off the wall
    wall_dist = np.abs(path.points[:, 0] - 3.0)
    near = (path.points[:, 1] < 2.7)
    assert (wall_dist[near] > 0.25).all()


def test_unreachable_goal_raises_clear_error_and_try_plan_returns_none():
    planner = Planner.from_scene(_corridor(gap=False))
    with pytest.raises(NoPathError, match="disconnected"):
        planner.plan((1.0, 1.0), (5.0, 1.0))
    assert planner.try_plan((1.0, 1.0), (5.0, 1.0)) is None
    tight = Planner(planner.grid, 0.25, PlannerConfig(snap_radius=0.1))
    with pytest.raises(NoPathError, match="goal"):
        tight.plan((1.0, 1.0), (3.0, 1.0))                # inside the wall, beyond the snap radius
    with pytest.raises(NoPathError, match="start"):
        tight.plan((3.0, 1.0), (1.0, 1.0))


def test_blocked_cells_force_a_replan():
    scene = _corridor(gap=True)
    planner = Planner.from_scene(scene)
    grid = planner.grid
    gap = grid.cell_of(np.array([[3.0, y] for y in np.arange(2.6, 4.0, 0.05)]))
    blocked = np.zeros(grid.shape, dtype=bool)
    blocked[gap[:, 0], gap[:, 1]] = True
    assert planner.with_blocked(blocked).try_plan((1.0, 1.0), (5.0, 1.0)) is None


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_room_paths_from_door_to_every_seat(seed):
    scene = generate_room(seed)
    sem = build_semantics(scene)
    planner = Planner.from_scene(scene)
    d = scene.doors[0]
    start = np.asarray(d.center) + 0.9 * np.array([np.cos(d.yaw), np.sin(d.yaw)])   # on the landing
    for seat in sem.seats:
        path = planner.plan(start, seat.approach)
        assert planner.is_free(path.points).all()
        assert np.linalg.norm(path.points[-1] - np.asarray(seat.approach)) <= PlannerConfig().snap_radius + 0.1


def test_street_path_and_floor_heights():
    scene = generate_street(0)
    planner = Planner.from_scene(scene)
    x0, y0, x1, y1 = scene.bounds
    path = planner.plan((x0 + 1.0, y1 - 1.2), (x1 - 1.0, y0 + 1.2))      # sidewalk to other sidewalk
    assert planner.is_free(path.points).all()
    assert set(np.round(np.unique(path.z), 3)) <= {0.0, 0.15}


def test_grid_marks_steps_and_obstacles():
    scene = generate_room(2)                                # has a platform with a step
    grid = build_floor_grid(scene, GridConfig())
    plat = scene.objects_of("platform")
    assert plat, "seed 2 has a platform"
    h = plat[0].parts[0].z_range[1]
    assert np.nanmax(grid.floor_z) == pytest.approx(h)
    # a table's footprint is not walkable
    for t in scene.objects_of("table"):
        ij = grid.cell_of(np.array([t.position[:2]]))[0]
        assert not grid.walkable[ij[0], ij[1]]


def test_platform_is_reached_over_its_step():
    scene = generate_room(2)
    plat = scene.objects_of("platform")[0]
    step = scene.objects_of("step")[0]
    planner = Planner.from_scene(scene)
    d = scene.doors[0]
    start = np.asarray(d.center) + 0.9 * np.array([np.cos(d.yaw), np.sin(d.yaw)])
    path = planner.plan(start, plat.position[:2])
    assert path.z.max() == pytest.approx(plat.parts[0].z_range[1])
    assert np.any(np.isclose(path.z, step.parts[0].z_range[1])), "the path climbs the step"
    assert np.abs(np.diff(path.z)).max() <= GridConfig().step_max + 1e-6

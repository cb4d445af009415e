"""Elevation graph: a kerb between two flat floor regions is a step a body takes; higher edges,
small raised surfaces and walls still separate the floor."""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.synthesis.elevation_graph import CellClass, ElevationGraph, ElevationGraphConfig, Unreachable, plan
from demos_ros.core.synthesis.goals import GoalConfig, check_goal
from scene_clouds import box_surface_cloud, floor_cloud
from synthesis_scenes import noisy

CFG = ElevationGraphConfig()
PAVEMENT, ROAD = (0.5, 3.0), (-3.0, 0.5)            # y ranges of a 6 m long street (x in [-3, 3])


def street(kerb: float, seed: int = 0) -> np.ndarray:
    """Pavement ``kerb`` m above the road along x, its edge a vertical face at y = 0.5."""
    xs = np.arange(-3.0, 3.0 + 1e-9, 0.04)
    zs = np.arange(0.0, kerb + 1e-9, 0.03)
    face = np.stack(np.meshgrid(xs, [PAVEMENT[0]], zs, indexing="ij"), -1).reshape(-1, 3)
    return noisy(np.concatenate([floor_cloud(x=(-3.0, 3.0), y=PAVEMENT, step=0.04, z=kerb),
                                 floor_cloud(x=(-3.0, 3.0), y=ROAD, step=0.04), face]), seed)


def _cls(g, x, y):
    return CellClass(int(g.class_at(np.array([[x, y]]))[0]))


@pytest.mark.parametrize("kerb", [0.15, 0.18])
def test_a_kerb_up_to_a_step_of_a_person_joins_pavement_and_road(kerb):
    for z_floor, start, goal in ((kerb, (0.0, 2.0), (0.0, -2.0)), (0.0, (0.0, -2.0), (0.0, 2.0))):
        g = ElevationGraph.build(street(kerb), start, z_floor)
        assert _cls(g, 0.0, -1.5) == CellClass.FLOOR and _cls(g, 0.0, 1.5) == CellClass.FLOOR
        route = plan(g, start, goal)
        assert route.length == pytest.approx(4.0, abs=0.2)
        assert np.nanmax(route.surface) - np.nanmin(route.surface) == pytest.approx(kerb, abs=0.02)
        check = check_goal(g, start, goal)
        assert check.ok, check.reason
        far_floor = 0.0 if goal[1] < 0 else kerb
        assert check.goal.t[2] - GoalConfig().standing_pelvis == pytest.approx(far_floor, abs=0.02)


def test_a_step_higher_than_a_kerb_still_separates_the_floor():
    g = ElevationGraph.build(street(0.26), (0.0, 2.0), 0.26)
    assert _cls(g, 0.0, -1.5) == CellClass.OBSTACLE                              # a 0.26 m drop
    with pytest.raises(Unreachable) as e:
        plan(g, (0.0, 2.0), (0.0, -2.0))
    assert e.value.kind == "obstacle"
    assert not check_goal(g, (0.0, 2.0), (0.0, -2.0)).ok
    low = dataclasses.replace(CFG, kerb=CFG.step)                                # kerb = step: the old rule
    assert not check_goal(ElevationGraph.build(street(0.15), (0.0, 2.0), 0.15, low), (0.0, 2.0), (0.0, -2.0)).ok


def test_a_small_raised_surface_is_an_obstacle_not_floor():
    crate = box_surface_cloud((-0.3, -0.3, 0.0), (0.3, 0.3, 0.15), step=0.04)    # 0.6 x 0.6 x 0.15 m
    pts = noisy(np.concatenate([floor_cloud(x=(-3.0, 3.0), y=(-3.0, 3.0), step=0.04), crate]))
    g = ElevationGraph.build(pts, (-2.0, 0.0), 0.0)
    assert _cls(g, 0.0, 0.0) == CellClass.OBSTACLE
    assert not check_goal(g, (-2.0, 0.0), (0.0, 0.0)).ok
    assert check_goal(g, (-2.0, 0.0), (2.0, 0.0)).ok                             # around the crate


def test_a_room_behind_a_wall_stays_unreachable_across_a_kerb():
    wall = box_surface_cloud((-0.06, -3.0, 0.0), (0.06, 3.0, 2.2), step=0.04)      # across the whole street
    g = ElevationGraph.build(np.concatenate([street(0.15), noisy(wall)]), (-2.0, 2.0), 0.15)
    assert check_goal(g, (-2.0, 2.0), (-2.0, -2.0)).ok                           # down the kerb, same side
    check = check_goal(g, (-2.0, 2.0), (2.0, -2.0))
    assert not check.ok and "not connected" in check.reason


def test_kerb_must_lie_between_step_and_seat_height():
    with pytest.raises(ValueError, match="kerb"):
        ElevationGraphConfig(kerb=0.1)
    with pytest.raises(ValueError, match="kerb"):
        ElevationGraphConfig(kerb=0.3)


def two_tables(gap: float) -> np.ndarray:
    """Two 0.75 m table tops (with legs) side by side along x, ``gap`` m apart around x = 0.1 (the
    middle of a cell), on a 6 x 6 m floor: the way from y < -1 to y > 1 leads between them or round."""
    parts = [floor_cloud(x=(-3.0, 3.0), y=(-3.0, 3.0), step=0.04)]
    wall = [box_surface_cloud((-3.0, -0.1, 0.0), (-1.6, 0.1, 2.2), step=0.04),      # walls close the sides
            box_surface_cloud((1.7, -0.1, 0.0), (3.0, 0.1, 2.2), step=0.04)]
    for x0, x1 in ((-1.6, 0.1 - gap / 2), (0.1 + gap / 2, 1.7)):
        parts.append(box_surface_cloud((x0, -0.6, 0.72), (x1, 0.6, 0.75), step=0.04))
    return noisy(np.concatenate(parts + wall))


def test_a_gap_between_tables_wider_than_the_body_is_walked_through():
    g = ElevationGraph.build(two_tables(0.58), (0.0, -2.0), 0.0)
    assert CFG.body_radius == pytest.approx(0.25)
    route = plan(g, (0.1, -2.0), (0.1, 2.0))
    assert route.length == pytest.approx(4.0, abs=0.1)
    assert np.abs(route.points[:, 0] - 0.1).max() < 0.11                         # straight through the gap
    assert check_goal(g, (0.1, -2.0), (0.1, 2.0)).ok


def test_a_gap_narrower_than_the_body_still_separates_the_floor():
    g = ElevationGraph.build(two_tables(0.4), (0.0, -2.0), 0.0)
    with pytest.raises(Unreachable) as e:
        plan(g, (0.1, -2.0), (0.1, 2.0))
    assert e.value.kind == "disconnected"
    centres = g.centre(np.argwhere(g.walkable))
    tops = two_tables(0.4)
    tops = tops[tops[:, 2] > 0.5, :2]
    d = np.sqrt(((centres[:, None] - tops[None]) ** 2).sum(-1)).min(1)         # (K,) to the table points
    assert d.min() >= CFG.body_radius - 1e-6


def test_plan_towards_leads_to_the_nearest_reachable_point_while_the_way_is_cut():
    from demos_ros.core.synthesis.elevation_graph import plan_towards
    from synthesis_scenes import wall_cloud
    closed = ElevationGraph.build(wall_cloud(door=False), (0.0, 0.0), 0.0)
    with pytest.raises(Unreachable):
        plan(closed, (-2.0, 0.0), (1.5, 0.0))
    route = plan_towards(closed, (-2.0, 0.0), (1.5, 0.0))
    end = route.points[-1]
    assert -0.6 < end[0] < -0.2 and abs(end[1]) < 0.25                            # before the wall, facing the goal
    assert closed.walkable[tuple(closed.cell_of(route.points).T)].all()
    opened = ElevationGraph.build(wall_cloud(door=True), (0.0, 0.0), 0.0)
    np.testing.assert_allclose(plan_towards(opened, (-2.0, 0.0), (1.5, 0.0)).points[-1], (1.5, 0.0), atol=0.11)

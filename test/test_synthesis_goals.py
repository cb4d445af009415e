"""Goal sampling from N(t̂_g, σ_t² I) × F on the elevation graph, and the checks of user goals."""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.constants import AnchorState
from demos_ros.core.rotations import rot6d_to_matrix, yaw_of_matrix
from demos_ros.core.synthesis.elevation_graph import CellClass, ElevationGraph
from demos_ros.core.synthesis.goals import GoalConfig, GoalError, check_goal, goal_filter, sample_goal
from synthesis_scenes import BED, SEAT, furnished_cloud, inside, procedural_room, wall_cloud

CFG = GoalConfig()
START = np.array([1.5, -1.0, 0.92])


@pytest.fixture(scope="module")
def room():
    return ElevationGraph.build(furnished_cloud(), (0.0, 0.0), 0.0)


def _cells(g, xy):
    ij = g.cell_of(xy)
    return ij[:, 0], ij[:, 1]


def _draw(g, t_hat, state, n, cfg=CFG, seed=0, start=START):
    rng = np.random.default_rng(seed)
    return [sample_goal(g, start, np.asarray(t_hat, float), state, rng, cfg) for _ in range(n)]


def test_floor_goals_are_walkable_reachable_cells_at_standing_height(room):
    goals = _draw(room, (0.0, 2.0, 0.9), AnchorState.IDLE, 60)
    xy = np.array([g.t[:2] for g in goals])
    comp = room.component[tuple(room.cell_of(START[:2])[0])]
    assert (room.component[_cells(room, xy)] == comp).all()
    surface = room.height[_cells(room, xy)]
    assert np.allclose([g.t[2] for g in goals], surface + CFG.standing_pelvis, atol=1e-9)
    assert all(g.state == AnchorState.IDLE and g.note == "" for g in goals)
    for g in goals[:10]:                                                   # the yaw is the route's arrival
        assert np.allclose(g.route.points[-1], g.t[:2]) and g.yaw == pytest.approx(g.route.yaw)
        assert yaw_of_matrix(rot6d_to_matrix(g.r6)) == pytest.approx(g.yaw)
    scaled = _draw(room, (0.0, 2.0, 0.9), AnchorState.LOCOMOTION, 1, dataclasses.replace(CFG, height_scale=1.1))[0]
    assert scaled.t[2] == pytest.approx(room.height_at(scaled.t[None, :2])[0] + 1.1 * CFG.standing_pelvis)
    assert scaled.state == AnchorState.LOCOMOTION


def test_samples_centre_on_the_prediction_when_it_is_free(room):
    t_hat = np.array([1.8, -2.0, 0.9])
    goals = _draw(room, t_hat, AnchorState.IDLE, 300, dataclasses.replace(CFG, sigma_t=0.5))
    xy = np.array([g.t[:2] for g in goals])
    assert np.linalg.norm(xy.mean(0) - t_hat[:2]) < 0.1
    assert 0.3 < xy.std(0).mean() < 0.6                                    # spread ~ sigma_t
    far = _draw(room, (100.0, 0.0, 0.0), AnchorState.IDLE, 5)               # far outside the window
    assert all(g.t[0] > 2.0 for g in far)                                  # the F cells nearest to it


def test_only_cells_reachable_from_the_start_are_drawn():
    g = ElevationGraph.build(wall_cloud(door=False), (0.0, 0.0), 0.0)
    goals = _draw(g, (2.0, 0.0, 0.9), AnchorState.IDLE, 40, start=np.array([-2.0, 1.0, 0.9]))
    assert all(goal.t[0] < 0.0 for goal in goals)                          # never behind the wall


def test_sitting_goals_land_on_the_seat_facing_away(room):
    cfg = dataclasses.replace(CFG, sit_on_beds=False)
    goals = _draw(room, (-1.75, 1.25, 0.6), AnchorState.SITTING, 30, cfg)
    xy = np.array([g.t[:2] for g in goals])
    assert (room.cls[_cells(room, xy)] == CellClass.SEAT).all() and inside(xy, SEAT).all()
    assert np.allclose([g.t[2] for g in goals], SEAT[1][2] + CFG.sitting_pelvis, atol=0.02)
    for g in goals:
        assert g.state == AnchorState.SITTING and g.route.onto
        away = g.route.points[-2] - g.route.points[-1]                      # from the seat back to the floor
        assert np.dot(away / np.linalg.norm(away), (np.cos(g.yaw), np.sin(g.yaw))) > 0.99
    mixed = _draw(room, (-1.75, 1.25, 0.6), AnchorState.SITTING, 30)       # beds no higher than a seat too
    assert all(room.cls[_cells(room, g.t[None, :2])][0] in (CellClass.SEAT, CellClass.BED) for g in mixed)


def test_lying_goals_land_on_the_bed_along_it(room):
    goals = _draw(room, (-1.5, -2.1, 0.6), AnchorState.LYING, 20)
    xy = np.array([g.t[:2] for g in goals])
    assert (room.cls[_cells(room, xy)] == CellClass.BED).all() and inside(xy, BED).all()
    assert np.allclose([g.t[2] for g in goals], BED[1][2] + CFG.lying_pelvis, atol=0.02)
    assert all(abs(np.cos(g.yaw)) > 0.99 for g in goals)                   # the bed's long axis is x


def test_no_seat_falls_back_to_floor_and_says_so(door_graph):
    g = _draw(door_graph, (-1.0, 0.0, 0.5), AnchorState.SITTING, 1, start=np.array([-2.0, 1.0, 0.9]))[0]
    assert g.state == AnchorState.IDLE and "fell back" in g.note
    assert door_graph.walkable[tuple(door_graph.cell_of(g.t[None, :2])[0])]


def test_sampling_is_deterministic_for_a_seed(room):
    a = _draw(room, (0.0, 0.0, 0.9), AnchorState.IDLE, 5, seed=3)
    b = _draw(room, (0.0, 0.0, 0.9), AnchorState.IDLE, 5, seed=3)
    c = _draw(room, (0.0, 0.0, 0.9), AnchorState.IDLE, 5, seed=4)
    assert all(np.array_equal(x.t, y.t) and x.yaw == y.yaw for x, y in zip(a, b))
    assert any(not np.array_equal(x.t, y.t) for x, y in zip(a, c))


def test_sampling_refuses_nan_and_invalid_hints(room):
    rng = np.random.default_rng(0)
    with pytest.raises(GoalError, match="NaN"):
        sample_goal(room, START, (np.nan, 0.0, 0.0), AnchorState.IDLE, rng)
    with pytest.raises(GoalError, match="state hint"):
        sample_goal(room, START, (0.0, 0.0, 0.0), AnchorState.INVALID, rng)
    with pytest.raises(ValueError, match="sigma_t"):
        GoalConfig(sigma_t=0.0)


@pytest.fixture(scope="module")
def door_graph():
    return ElevationGraph.build(wall_cloud(door=True), (0.0, 0.0), 0.0)


@pytest.mark.parametrize("goal, hint, words", [
    ((np.nan, 0.0), None, "NaN"),
    ((0.0, np.inf, 0.9), None, "NaN or inf"),
    ((30.0, 0.0), None, "outside the elevation graph window"),
    ((4.5, 0.0), None, "unknown ground"),
    ((0.7, 0.0), None, "inside an obstacle"),
    ((1.05, 0.62), None, "closer than the body radius"),           # 0.13 m from the BOX corner
    ((-1.75, 1.25), AnchorState.IDLE, "asks for floor"),
    ((2.5, 2.5), AnchorState.SITTING, "no seat surface"),
])
def test_bad_user_goals_are_refused_with_a_reason(room, goal, hint, words):
    check = check_goal(room, START, goal, hint)
    assert not check.ok and check.goal is None and words in check.reason


def test_a_goal_behind_a_wall_is_refused():
    g = ElevationGraph.build(wall_cloud(door=False), (0.0, 0.0), 0.0)
    check = check_goal(g, (-2.0, 1.0, 0.9), (2.0, 1.0, 0.9))
    assert not check.ok and "not connected" in check.reason


def test_good_user_goals_are_snapped_and_routed(room, door_graph):
    ok = check_goal(door_graph, (-2.0, 1.0, 0.9), (2.0, 1.0, 5.0))          # z is recomputed
    assert ok.ok and np.allclose(ok.goal.t, (2.0, 1.0, door_graph.height_at(np.array([[2.0, 1.0]]))[0] + 0.92))
    assert np.allclose(ok.goal.route.points[-1], (2.0, 1.0))
    near_seat = check_goal(room, START, (-1.4, 1.25), AnchorState.SITTING)  # 0.1 m in front of the seat
    assert near_seat.ok and inside(near_seat.goal.t[None, :2], SEAT).all()
    assert near_seat.goal.state == AnchorState.SITTING
    on_bed = check_goal(room, START, (-1.5, -2.1))                          # no hint: the bed says LYING
    assert on_bed.ok and on_bed.goal.state == AnchorState.LYING


def test_goal_filter_follows_the_state(room):
    comp = int(room.component[tuple(room.cell_of(START[None, :2])[0])])
    floor = goal_filter(room, comp, AnchorState.IDLE)
    sit = goal_filter(room, comp, AnchorState.SITTING, dataclasses.replace(CFG, sit_on_beds=False))
    lie = goal_filter(room, comp, AnchorState.LYING)
    assert (room.cls[floor] == CellClass.FLOOR).all() and (room.cls[sit] == CellClass.SEAT).all()
    assert (room.cls[lie] == CellClass.BED).all() and sit.any() and lie.any()
    assert lie.sum() < (room.cls == CellClass.BED).sum()                   # only within bed_reach of the floor


def test_procedural_room_goals_sit_on_its_seats():
    scene, semantics, pts = procedural_room(1)
    g = ElevationGraph.build(pts, pts[:, :2].mean(0), 0.0)
    start = g.centre(np.argwhere(g.walkable & (g.component == 0))[:1])[0]
    seats = np.array([s.position for s in semantics.seats])                 # ground truth, asserts only
    beds = [b for b in semantics.beds]
    for goal in _draw(g, np.r_[start, 0.5], AnchorState.SITTING, 15, start=np.r_[start, 0.92]):
        d = np.linalg.norm(seats[:, :2] - goal.t[:2], axis=1)
        on_bed = any(np.all(np.abs(goal.t[:2] - b.center[:2]) < np.array(b.size).max() / 2 + 0.1) for b in beds)
        assert d.min() < 0.6 or on_bed
        surface = seats[np.argmin(d), 2] if d.min() < 0.6 else beds[0].height
        assert goal.t[2] == pytest.approx(surface + CFG.sitting_pelvis, abs=0.04)


def test_near_floor_goals_are_shown_ahead_on_the_line_to_them():
    from demos_ros.core.synthesis.goals import approach_goal
    body = np.array([[0.0, 0.0, 0.93], [0.0, 0.0, 0.93], [1.0, 1.0, 0.93], [2.0, 0.0, 0.93], [0.0, 0.0, 0.9]])
    goal = np.array([[0.6, 0.0, 0.92], [3.0, 4.0, 0.92], [1.0, 1.3, 0.5], [2.0, 0.0, 0.92], [0.0, -0.3, 0.92]])
    floor = np.array([True, True, False, True, True])
    out = approach_goal(body, goal, floor, 1.5)
    np.testing.assert_allclose(out[0], [1.5, 0.0, 0.92])            # 0.6 m ahead -> 1.5 m ahead, z kept
    np.testing.assert_array_equal(out[1], goal[1])                   # 5 m away: the goal itself
    np.testing.assert_array_equal(out[2], goal[2])                   # a seat goal is never moved
    np.testing.assert_array_equal(out[3], goal[3])                   # on the goal: no direction, kept
    np.testing.assert_allclose(out[4], [0.0, -1.5, 0.92])            # any direction
    np.testing.assert_array_equal(approach_goal(body, goal, floor, 0.0), goal)   # 0: off
    with pytest.raises(ValueError, match="approach_distance"):
        GoalConfig(approach_distance=-0.1)

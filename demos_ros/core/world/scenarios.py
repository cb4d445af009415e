"""Scenario presets: a scene, the body's start and goal, moving obstacles, goal changes.

Every preset plans the body's reference path with the A* planner and times
its obstacles against a body walking that path at ``body_speed``:

* ``person_crossing``   - a person walks across the body's path and reaches
  its midpoint when the body does (hall).
* ``two_people_towards``- two people walk from the goal towards the body,
  half a metre left and right of its path (hall).
* ``forklift_across``   - a forklift drives across the hall through the
  middle of the body's path, timed to cross it when the body gets there.
* ``doorway_blocked``   - the body leaves a room through a door in which a
  person stands for a few seconds.
* ``goal_moved``        - the goal jumps to another place part-way (room).
* ``street_traffic``    - the body crosses a street while a car drives along it.

Start and goal are ``(x, y, yaw)``; ``goal_change`` gives the time and the
new goal.  ``Scenario.dynamic(static_points)`` returns the per-frame cloud
stream.

The presets say where people go; their bodies come from the ``people``
factory the caller passes (:data:`WITH_PEOPLE` names the presets that need
one), e.g. the procedural walk on the body model::

    people = Pedestrians(BodyModel.from_config(), MotionConfig.from_config(), cfg.dynamic.density)
    scenario = build_scenario("person_crossing", seed, cfg, people=people)

(``Pedestrians`` from :mod:`demos_ros.core.procedural.pedestrian`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from demos_ros.core.constants import FPS
from demos_ros.core import polyline
from demos_ros.core.world import dynamic as dyn
from demos_ros.core.world.config import WorldConfig
from demos_ros.core.world.layout import generate_hall, generate_room, generate_street
from demos_ros.core.world.planner import NoPathError, PlannedPath, Planner
from demos_ros.core.world.scene import Scene

BODY_SPEED = 1.2          # m/s, comfortable walking (MOTION_FACTS: 1.2-1.4)


class ScenarioError(RuntimeError):
    """A scenario cannot be built: an unknown preset, a preset with people and no
    ``people`` factory, or no path for this seed (try another seed)."""


@dataclass(frozen=True)
class GoalChange:
    time: float                                  # seconds after the start
    goal: tuple[float, float, float]             # new (x, y, yaw)


@dataclass
class Scenario:
    name: str
    scene: Scene
    start: tuple[float, float, float]            # body (x, y, yaw) at t = 0
    goal: tuple[float, float, float]             # (x, y, yaw) the body walks to
    obstacles: list = field(default_factory=list)   # MovingObstacle
    goal_change: Optional[GoalChange] = None
    duration: float = 10.0                       # seconds worth simulating
    body_speed: float = BODY_SPEED
    reference_path: Optional[PlannedPath] = None  # body path to the (first) goal, static scene

    def goal_at(self, t: float) -> tuple[float, float, float]:
        if self.goal_change is not None and t >= self.goal_change.time:
            return self.goal_change.goal
        return self.goal

    def dynamic(self, static_points: np.ndarray, rate: float = FPS) -> dyn.DynamicScene:
        return dyn.DynamicScene(static_points, list(self.obstacles), rate)


# ---------------------------------------------------------------- helpers
def _pose(xy, yaw) -> tuple[float, float, float]:
    return (float(xy[0]), float(xy[1]), float(yaw))


def _plan(planner: Planner, a, b, what: str) -> PlannedPath:
    try:
        return planner.plan(a, b)
    except NoPathError as exc:
        raise ScenarioError(f"{what}: {exc}") from exc


def _point_at(path: PlannedPath, s: float) -> tuple[np.ndarray, np.ndarray]:
    """Point (2,) and unit tangent (2,) at arc length ``s`` along ``path``."""
    return polyline.point_at(path.points, [s])[0], polyline.tangent_at(path.points, [s])[0]


def _ray_extent(planner: Planner, origin, direction, max_len: float) -> np.ndarray:
    """Farthest free point from ``origin`` along ``direction`` (contiguous free run)."""
    steps = np.arange(0.0, max_len, planner.grid.resolution / 2)
    pts = np.asarray(origin)[None] + steps[:, None] * np.asarray(direction)[None]
    free = planner.is_free(pts)
    if not free[0]:
        return np.asarray(origin, dtype=np.float64)
    stop = np.argmin(free) if not free.all() else len(free)
    return pts[max(stop - 1, 0)]


def _door_points(scene: Scene, k: int, out: float):
    d = scene.doors[k]
    n = np.array([np.cos(d.yaw), np.sin(d.yaw)])               # leads out of the room
    return np.asarray(d.center) + out * n, d.yaw


def _hall_crossing(seed: int, cfg: WorldConfig):
    scene = generate_hall(seed, cfg)
    planner = Planner.from_scene(scene, cfg.grid, cfg.planner)
    a, yaw_in = _door_points(scene, 0, 0.9)
    b, yaw_out = _door_points(scene, 1, 0.9)
    path = _plan(planner, a, b, f"hall {seed}: body path")
    return scene, planner, path, _pose(a, yaw_in + np.pi), _pose(b, yaw_out)


# ---------------------------------------------------------------- presets
def person_crossing(seed: int = 0, cfg: WorldConfig = WorldConfig(), *, people: dyn.PersonFactory) -> Scenario:
    rng = np.random.default_rng(seed)
    scene, planner, path, start, goal = _hall_crossing(seed, cfg)
    m, tan = _point_at(path, 0.5 * path.length)
    n = np.array([-tan[1], tan[0]])
    p0 = _ray_extent(planner, m, n, 5.0)
    p1 = _ray_extent(planner, m, -n, 5.0)
    ppath = _plan(planner, p0, p1, "crossing person")
    v = cfg.dynamic.person_speed
    s_m = float(np.linalg.norm(m - p0))                          # straight crossing: m is |m - p0| along
    t_meet = 0.5 * path.length / BODY_SPEED
    traj = dyn.Trajectory(ppath.points, v, start_time=t_meet - s_m / v)
    obs = [dyn.person("crossing_person", traj, people, rng)]
    return Scenario("person_crossing", scene, start, goal, obs, None, path.length / BODY_SPEED + 3.0,
                    BODY_SPEED, path)


def two_people_towards(seed: int = 0, cfg: WorldConfig = WorldConfig(), *, people: dyn.PersonFactory) -> Scenario:
    rng = np.random.default_rng(seed)
    scene, planner, path, start, goal = _hall_crossing(seed, cfg)
    obs = []
    rev = path.points[::-1]
    for k, side in enumerate((0.5, -0.5)):
        d = np.gradient(rev, axis=0)
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        offset = rev + side * np.stack([-d[:, 1], d[:, 0]], axis=1)
        ok = planner.is_free(offset)
        pts = offset[ok] if ok.sum() >= 2 else rev
        traj = dyn.Trajectory(pts, cfg.dynamic.person_speed * (1.0 + 0.08 * k), start_time=0.0)
        obs.append(dyn.person(f"oncoming_person_{k}", traj, people, rng))
    return Scenario("two_people_towards", scene, start, goal, obs, None, path.length / BODY_SPEED + 3.0,
                    BODY_SPEED, path)


def forklift_across(seed: int = 0, cfg: WorldConfig = WorldConfig()) -> Scenario:
    rng = np.random.default_rng(seed)
    scene, planner, path, start, goal = _hall_crossing(seed, cfg)
    m, tan = _point_at(path, 0.5 * path.length)
    n = np.array([-tan[1], tan[0]])
    wide = Planner(planner.grid, 0.6, cfg.planner)                # forklift half-width 0.55 m
    p0 = _ray_extent(wide, m, n, 12.0)
    p1 = _ray_extent(wide, m, -n, 12.0)
    if np.linalg.norm(p1 - p0) < 2.0:
        raise ScenarioError(f"hall {seed}: no room for a forklift across the body's path")
    v = cfg.dynamic.forklift_speed
    t_meet = 0.5 * path.length / BODY_SPEED
    traj = dyn.Trajectory(np.stack([p0, p1]), v, start_time=t_meet - float(np.linalg.norm(m - p0)) / v)
    obs = [dyn.forklift("forklift", traj, cfg.dynamic.density, rng)]
    return Scenario("forklift_across", scene, start, goal, obs, None, path.length / BODY_SPEED + 3.0,
                    BODY_SPEED, path)


def _room_far_start(scene: Scene, planner: Planner, target, rng) -> np.ndarray:
    """A free point in the room interior far (by path) from ``target``."""
    free = np.argwhere(planner.free)
    xy = planner.grid.cell_center(free)
    inside = np.array([_inside_room(scene, p) for p in xy])
    xy = xy[inside]
    if len(xy) == 0:
        raise ScenarioError(f"{scene.scene_id}: no free interior floor")
    d = np.linalg.norm(xy - np.asarray(target)[None], axis=1)
    far = xy[d >= np.percentile(d, 80)]
    return far[int(rng.integers(len(far)))]


def _inside_room(scene: Scene, p) -> bool:
    floor = scene.objects_of("floor")[0]
    fx, fy, _ = floor.parts[0].center
    sx, sy, _ = floor.parts[0].size
    return abs(p[0] - fx) < sx / 2 - 0.3 and abs(p[1] - fy) < sy / 2 - 0.3


def _walk_out_of_room(seed: int, cfg: WorldConfig):
    """A room, its planner, and a body path from a far point of the room out through door 0.

    Returns (rng, scene, planner, start_xy, goal_xy, goal_yaw, path); ``rng`` has
    drawn the start and goes on to draw the preset's own choices.
    """
    rng = np.random.default_rng(seed)
    scene = generate_room(seed, cfg)
    planner = Planner.from_scene(scene, cfg.grid, cfg.planner)
    goal_xy, out_yaw = _door_points(scene, 0, 1.0)
    start_xy = _room_far_start(scene, planner, goal_xy, rng)
    path = _plan(planner, start_xy, goal_xy, f"room {seed}: body path")
    return rng, scene, planner, start_xy, goal_xy, out_yaw, path


def doorway_blocked(seed: int = 0, cfg: WorldConfig = WorldConfig(), *, people: dyn.PersonFactory,
                    block: tuple[float, float] | None = None) -> Scenario:
    """``block`` = (start, end) seconds the person stands in the door (default: from 0.5 s for 3-5 s)."""
    rng, scene, planner, start_xy, goal_xy, out_yaw, path = _walk_out_of_room(seed, cfg)
    if block is None:
        t0 = 0.5
        block = (t0, t0 + float(rng.uniform(3.0, 5.0)))
    door = scene.doors[0]
    stand = dyn.Trajectory(np.asarray(door.center)[None], yaw=door.yaw + np.pi)   # faces into the room
    obs = [dyn.person("person_in_doorway", stand, people, rng, active=block)]
    yaw0 = float(path.yaw[0])
    return Scenario("doorway_blocked", scene, _pose(start_xy, yaw0), _pose(goal_xy, out_yaw), obs, None,
                    path.length / BODY_SPEED + block[1] - block[0] + 3.0, BODY_SPEED, path)


def goal_moved(seed: int = 0, cfg: WorldConfig = WorldConfig(), fraction: float = 0.4) -> Scenario:
    """The goal jumps after ``fraction`` of the walk to the first goal."""
    rng, scene, planner, start_xy, goal_xy, out_yaw, path = _walk_out_of_room(seed, cfg)
    t_change = fraction * path.length / BODY_SPEED
    mid, _ = _point_at(path, fraction * path.length)
    new_xy = _room_far_start(scene, planner, mid, rng)
    new_path = _plan(planner, mid, new_xy, f"room {seed}: path to the moved goal")
    change = GoalChange(float(t_change), _pose(new_xy, float(new_path.yaw[-1])))
    return Scenario("goal_moved", scene, _pose(start_xy, float(path.yaw[0])), _pose(goal_xy, out_yaw), [], change,
                    t_change + new_path.length / BODY_SPEED + 3.0, BODY_SPEED, path)


def street_traffic(seed: int = 0, cfg: WorldConfig = WorldConfig()) -> Scenario:
    rng = np.random.default_rng(seed)
    scene = generate_street(seed, cfg)
    planner = Planner.from_scene(scene, cfg.grid, cfg.planner)
    x0, y0, x1, y1 = scene.bounds
    road = scene.objects_of("road")[0].parts[0]
    rw = road.size[1]
    x = float(rng.uniform(x0 + 0.35 * (x1 - x0), x0 + 0.65 * (x1 - x0)))
    a = np.array([x, rw / 2 + 1.2])
    b = np.array([x, -rw / 2 - 1.2])
    path = _plan(planner, a, b, f"street {seed}: crossing path")
    lane_y = -rw / 4                                         # driving lane, clear of parked cars
    v = cfg.dynamic.car_speed
    s_cross = 0.6 * path.length / BODY_SPEED                  # body reaches the far lane
    traj = dyn.Trajectory(np.array([[x0 - 5.0, lane_y], [x1 + 5.0, lane_y]]), v,
                          start_time=s_cross - (x - (x0 - 5.0)) / v + 1.5)   # passes 1.5 s after
    obs = [dyn.car("car", traj, cfg.dynamic.density, rng)]
    return Scenario("street_traffic", scene, _pose(a, float(path.yaw[0])), _pose(b, float(path.yaw[-1])), obs, None,
                    path.length / BODY_SPEED + 4.0, BODY_SPEED, path)


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "person_crossing": person_crossing,
    "two_people_towards": two_people_towards,
    "forklift_across": forklift_across,
    "doorway_blocked": doorway_blocked,
    "goal_moved": goal_moved,
    "street_traffic": street_traffic,
}


#: Presets with moving people: they need a ``people`` factory.
WITH_PEOPLE = frozenset({"person_crossing", "two_people_towards", "doorway_blocked"})


def build_scenario(name: str, seed: int = 0, cfg: WorldConfig = WorldConfig(),
                   people: Optional[dyn.PersonFactory] = None, **kwargs) -> Scenario:
    """Build preset ``name`` (see :data:`SCENARIOS`) for ``seed``.

    ``people`` makes the bodies of the preset's people (required for the
    presets in :data:`WITH_PEOPLE`, ignored by the others); ``kwargs`` go
    to the preset.  Raises :class:`ScenarioError` for an unknown name, a
    missing ``people`` factory, or a seed the preset cannot be built for.
    """
    if name not in SCENARIOS:
        raise ScenarioError(f"unknown scenario {name!r}; choose one of {sorted(SCENARIOS)}")
    if name in WITH_PEOPLE:
        if people is None:
            raise ScenarioError(
                f"scenario {name!r} has moving people: pass people=, e.g. "
                "demos_ros.core.procedural.pedestrian.Pedestrians(body_model)")
        kwargs["people"] = people
    return SCENARIOS[name](seed, cfg, **kwargs)

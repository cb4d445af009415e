"""Moving obstacles sampled to points, merged with the static scene cloud per frame.

Every obstacle has a trajectory (a polyline walked at constant speed, or a
single standing pose) and a *surface*: an object whose ``points_at(t)``
gives its points in the world at time ``t`` (:class:`BodySurface`).

* Vehicles and boxes are rigid (:class:`RigidPoints`): their points are
  sampled once in their own frame (+x = the way they move, z = 0 their base)
  and per frame only transformed, ``x_world = R(yaw(t)) @ x_local + p(t)``.
* People are bodies that walk: this module knows only where they go (their
  trajectory) and takes their surface from a :class:`PersonFactory` passed in
  by whoever builds the scenario (the procedural walk posed on the body model
  is :class:`demos_ros.core.procedural.pedestrian.Pedestrians`).

``DynamicScene.cloud_at(t)`` is the static scan plus every obstacle active
at ``t``, float32 (N, 3), at a cost of one concatenation per frame.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, Sequence

import numpy as np

from demos_ros.core.constants import FPS
from demos_ros.core import polyline
from demos_ros.core.world import furniture as fb
from demos_ros.core.world.scan import sample_primitives
from demos_ros.core.world.scene import Primitive


class TrajectoryError(ValueError):
    """A trajectory is malformed (too few waypoints, non-positive speed...)."""


@dataclass(frozen=True)
class Trajectory:
    """Motion along a polyline at constant ``speed`` from ``start_time``.

    Before ``start_time`` the obstacle waits at the first waypoint, after
    the end it stays at the last one (``loop=True``: starts over).  A single
    waypoint with ``yaw`` gives a standing obstacle.
    """

    waypoints: np.ndarray                # (P, 2) world xy
    speed: float = 1.0
    start_time: float = 0.0
    z: float = 0.0                       # base height
    yaw: float = 0.0                     # heading of a single-waypoint (standing) trajectory
    loop: bool = False

    def __post_init__(self) -> None:
        w = np.asarray(self.waypoints, dtype=np.float64).reshape(-1, 2)
        if len(w) < 1:
            raise TrajectoryError("a trajectory needs at least one waypoint")
        if len(w) > 1 and self.speed <= 0:
            raise TrajectoryError(f"speed must be > 0, got {self.speed}")
        object.__setattr__(self, "waypoints", w)
        object.__setattr__(self, "_cum", polyline.arc_lengths(w))          # (P,)

    @property
    def length(self) -> float:
        return float(self._cum[-1])

    @property
    def duration(self) -> float:
        """Seconds from ``start_time`` to the end of the path."""
        return self.length / self.speed if self.length > 0 else 0.0

    def distance_at(self, t) -> np.ndarray:
        """Arc length travelled (T,) at times ``t``."""
        s = np.maximum(np.asarray(t, dtype=np.float64) - self.start_time, 0.0) * self.speed
        if self.length <= 0:
            return np.zeros_like(s)
        return np.mod(s, self.length) if self.loop else np.minimum(s, self.length)

    def pose_at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (T, 2), heading yaw (T,), travelled distance (T,) at times (T,)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        w = self.waypoints
        if len(w) == 1 or self.length <= 0:
            return np.repeat(w[:1], len(t), axis=0), np.full(len(t), self.yaw), np.zeros(len(t))
        s = self.distance_at(t)
        # travelled distance (not wrapped)
        travelled = np.maximum(t - self.start_time, 0.0) * self.speed
        if not self.loop:
            travelled = np.minimum(travelled, self.length)
        pos = polyline.point_at(w, s, self._cum)                              # (T, 2)
        tan = polyline.tangent_at(w, s, self._cum)                            # (T, 2)
        return pos, np.arctan2(tan[:, 1], tan[:, 0]), travelled


class BodySurface(Protocol):
    """The surface of a moving obstacle."""

    def points_at(self, t: float) -> np.ndarray:
        """World points (M, 3) float32 at time ``t`` (s); M is the same at every ``t``."""


class PersonFactory(Protocol):
    """Makes the body of a person who follows ``trajectory`` (draws from ``rng``)."""

    def __call__(self, trajectory: Trajectory, rng: np.random.Generator) -> BodySurface: ...


@dataclass(frozen=True)
class RigidPoints:
    """A rigid obstacle's points ``local (M, 3)`` in its own frame, carried along ``trajectory``."""

    local: np.ndarray
    trajectory: Trajectory

    def __post_init__(self) -> None:
        object.__setattr__(self, "local", np.ascontiguousarray(self.local, dtype=np.float32).reshape(-1, 3))

    def points_at(self, t: float) -> np.ndarray:
        pos, yaw, _ = self.trajectory.pose_at(t)
        c, sn = np.cos(yaw[0]), np.sin(yaw[0])
        R = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]], dtype=np.float32)
        out = self.local @ R.T                                                # (M, 3)
        out += np.array([pos[0, 0], pos[0, 1], self.trajectory.z], dtype=np.float32)
        return out


@dataclass
class MovingObstacle:
    """One obstacle: its trajectory, its surface, and when it exists.

    ``pose_at`` is the trajectory's nominal pose (for planners and timing); a
    walking person's body follows it within a step (see its surface).
    """

    name: str
    kind: str                                  # "person", "car", "forklift", "box"
    trajectory: Trajectory
    surface: BodySurface
    active: tuple[float, float] = (-np.inf, np.inf)
    footprint: tuple[float, float] = (0.5, 0.5)   # (length, width) in its frame, for planners/tests

    def is_active(self, t: float) -> bool:
        return self.active[0] <= t < self.active[1]

    def pose_at(self, t: float) -> tuple[np.ndarray, float, float]:
        """Nominal position (2,), yaw and travelled distance at time ``t``."""
        pos, yaw, s = self.trajectory.pose_at(t)
        return pos[0], float(yaw[0]), float(s[0])

    def points_at(self, t: float) -> np.ndarray:
        """World points (M, 3) float32 at time ``t`` (regardless of ``active``)."""
        return self.surface.points_at(t)


def rigid_obstacle(name: str, kind: str, parts: list, trajectory: Trajectory, density: float,
                   rng: np.random.Generator, size=None, active=(-np.inf, np.inf)) -> MovingObstacle:
    """Obstacle from local parts ``(shape, center, size)`` (see ``furniture``)."""
    prims = [Primitive(sh, c, s) for sh, c, s in parts]
    pts = sample_primitives(prims, density, rng)
    fp = (float(size[0]), float(size[1])) if size is not None else (float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1])))
    return MovingObstacle(name, kind, trajectory, RigidPoints(pts, trajectory), active, fp)


def forklift(name: str, trajectory: Trajectory, density: float, rng, active=(-np.inf, np.inf)) -> MovingObstacle:
    size, parts = fb.forklift_parts()
    return rigid_obstacle(name, "forklift", parts, trajectory, density, rng, size, active)


def car(name: str, trajectory: Trajectory, density: float, rng, active=(-np.inf, np.inf)) -> MovingObstacle:
    size, parts = fb.car_parts_fixed()
    return rigid_obstacle(name, "car", parts, trajectory, density, rng, size, active)


def box_obstacle(name: str, size, trajectory: Trajectory, density: float, rng,
                 active=(-np.inf, np.inf)) -> MovingObstacle:
    parts = [("box", (0.0, 0.0, size[2] / 2), tuple(size))]
    return rigid_obstacle(name, "box", parts, trajectory, density, rng, size, active)


def person(name: str, trajectory: Trajectory, people: PersonFactory, rng: np.random.Generator,
           active=(-np.inf, np.inf)) -> MovingObstacle:
    """A person following ``trajectory``, with the body ``people`` makes for it."""
    return MovingObstacle(name, "person", trajectory, people(trajectory, rng), active, (0.35, 0.5))


@dataclass
class DynamicScene:
    """Static scene cloud plus moving obstacles, sampled at ``rate`` Hz."""

    static_points: np.ndarray                                   # (N, 3) float32
    obstacles: Sequence[MovingObstacle] = field(default_factory=list)
    rate: float = FPS

    def __post_init__(self) -> None:
        self.static_points = np.ascontiguousarray(self.static_points, dtype=np.float32).reshape(-1, 3)

    def cloud_at(self, t: float) -> np.ndarray:
        """Merged cloud (N + sum M_active, 3) float32 at time ``t`` (seconds)."""
        parts = [self.static_points] + [o.points_at(t) for o in self.obstacles if o.is_active(t)]
        return np.concatenate(parts, axis=0) if len(parts) > 1 else self.static_points.copy()

    def frame(self, k: int) -> np.ndarray:
        """Cloud of frame ``k`` (time ``k / rate``)."""
        return self.cloud_at(k / self.rate)

    def stream(self, duration: float):
        """Yield ``(t, cloud)`` for every frame in ``[0, duration)``."""
        for k in range(int(np.ceil(duration * self.rate - 1e-9))):
            yield k / self.rate, self.frame(k)

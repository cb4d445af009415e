"""Moving obstacles sampled to points, merged with the static scene cloud per frame.

An obstacle's points are sampled once in its own frame (+x = the way it
moves, z = 0 its base) - one set for a rigid vehicle, or K poses of a gait
cycle for a person - and per frame only picked and transformed:
``x_world = R(yaw(t)) @ x_local + p(t)``.  ``DynamicScene.cloud_at(t)`` is
the static scan plus every obstacle active at ``t``, float32 (N, 3), at a
cost of one concatenation per frame.

People: :class:`CapsulePerson` is a person-shaped stand-in made of
cylinders whose legs and arms swing with the gait phase;
:class:`BodyModelPerson` poses the project's SMPL-X body model
(``demos_ros.core.body.model``) over a walking cycle and samples points on
its surface.  Both give ``(frames (K, M, 3), stride)``: frame ``k`` is used
at gait phase ``k / K`` and one cycle covers ``stride`` metres.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Protocol, Sequence

import numpy as np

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
        seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
        object.__setattr__(self, "_cum", np.concatenate([[0.0], np.cumsum(seg)]))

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
        # travelled distance (not wrapped) drives the gait phase
        travelled = np.maximum(t - self.start_time, 0.0) * self.speed
        if not self.loop:
            travelled = np.minimum(travelled, self.length)
        k = np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(w) - 2)   # (T,) segment
        seg = w[k + 1] - w[k]                                                          # (T, 2)
        seg_len = np.maximum(np.linalg.norm(seg, axis=1), 1e-12)
        a = (s - self._cum[k]) / seg_len
        pos = w[k] + a[:, None] * seg
        return pos, np.arctan2(seg[:, 1], seg[:, 0]), travelled


class PersonSampler(Protocol):
    def frames(self, rng: np.random.Generator) -> tuple[np.ndarray, float]:
        """Points (K, M, 3) of K gait poses in the person's frame, and the stride (m per cycle)."""


@dataclass(frozen=True)
class CapsulePerson:
    """Person-shaped stand-in: legs, torso, arms and head as cylinders; legs and
    arms swing about hip and shoulder with the gait phase."""

    height: float = 1.72
    density: float = 400.0
    poses: int = 16
    stride: float = 1.3                  # metres per gait cycle (two steps)
    swing: float = 0.45                  # hip swing amplitude (rad)

    def frames(self, rng: np.random.Generator) -> tuple[np.ndarray, float]:
        s = self.height / 1.72
        hip, shoulder = 0.9 * s, 1.42 * s
        leg = [Primitive("cylinder", (0.0, side * 0.1 * s, hip / 2), (0.14 * s, 0.14 * s, hip)) for side in (1, -1)]
        arm = [Primitive("cylinder", (0.0, side * 0.24 * s, shoulder - 0.3 * s), (0.09 * s, 0.09 * s, 0.6 * s))
               for side in (1, -1)]
        torso = Primitive("box", (0.0, 0.0, (hip + shoulder) / 2 + 0.02 * s), (0.22 * s, 0.38 * s, shoulder - hip + 0.1 * s))
        head = Primitive("cylinder", (0.0, 0.0, 1.6 * s), (0.2 * s, 0.2 * s, 0.26 * s))
        parts = [*leg, *arm, torso, head]
        pts, labels = [], []
        for k, p in enumerate(parts):
            q = sample_primitives([p], self.density, rng)
            pts.append(q)
            labels.append(np.full(len(q), k))
        P = np.vstack(pts).astype(np.float64)                                 # (M, 3)
        lab = np.concatenate(labels)
        phase = 2 * np.pi * np.arange(self.poses) / self.poses               # (K,)
        out = np.repeat(P[None], self.poses, axis=0)                          # (K, M, 3)
        for k, (pivot, sign, amp) in enumerate([(hip, 1, self.swing), (hip, -1, self.swing),
                                                (shoulder, -1, 0.35), (shoulder, 1, 0.35)]):
            m = lab == k
            ang = sign * amp * np.sin(phase)[:, None]                       # (K, 1) forward swing
            dz = P[m, 2] - pivot                                              # below the pivot: negative
            out[:, m, 0] = P[m, 0] - np.sin(ang) * dz
            out[:, m, 2] = pivot + np.cos(ang) * dz
        return out.astype(np.float32), self.stride


@dataclass
class BodyModelPerson:
    """A walking SMPL-X body (stand-in or real model) sampled on its surface.

    The gait is a simple phase-driven cycle (hip and knee flexion, arm
    swing, arms lowered from the rest T-pose); it is a moving obstacle for
    perception, not a motion-quality reference.
    """

    model: object = None                 # demos_ros.core.body.model.BodyModel; None = from config
    betas: Optional[np.ndarray] = None   # (10,) shape; None = mean
    density: float = 400.0
    poses: int = 16
    stride: float = 1.3

    def frames(self, rng: np.random.Generator) -> tuple[np.ndarray, float]:
        import torch

        from demos_ros.core.body.model import BodyModel, BodyParams

        model = self.model if self.model is not None else BodyModel.from_config()
        K = self.poses
        phase = 2 * np.pi * np.arange(K) / K
        pose = np.zeros((K, 21, 3), dtype=np.float32)                        # joints 1..21 axis-angle
        pose[:, 0, 0] = -0.4 * np.sin(phase)                                 # left hip flexion
        pose[:, 1, 0] = 0.4 * np.sin(phase)                                  # right hip
        pose[:, 3, 0] = 0.7 * np.clip(np.sin(phase - 1.0), 0, None)          # left knee (swing)
        pose[:, 4, 0] = 0.7 * np.clip(-np.sin(phase - 1.0), 0, None)         # right knee
        pose[:, 15, 2] = -1.35                                               # left shoulder down
        pose[:, 16, 2] = 1.35                                                # right shoulder down
        pose[:, 15, 1] = 0.3 * np.sin(phase)                                 # arm swing, opposite legs
        pose[:, 16, 1] = 0.3 * np.sin(phase)
        betas = None if self.betas is None else np.tile(np.asarray(self.betas, np.float32), (K, 1))
        h = model.rest_pelvis_height(None if self.betas is None else np.asarray(self.betas, np.float32))
        with torch.no_grad():
            out = model(BodyParams(t=np.tile([0.0, 0.0, h], (K, 1)).astype(np.float32),
                                   r=np.tile(np.eye(3, dtype=np.float32), (K, 1, 1)),
                                   betas=betas, body_pose=pose))
        V = out.vertices.numpy().astype(np.float64)                          # (K, Vn, 3)
        V[..., 2] -= V[..., 2].min(axis=1, keepdims=True)                    # feet on z = 0
        F = np.asarray(model.faces)
        a, b, c = (V[0][F[:, i]] for i in range(3))
        area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
        n = int(rng.poisson(area.sum() * self.density))
        face = rng.choice(len(F), size=n, p=area / area.sum())
        r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
        w = np.stack([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)               # (M, 3) barycentric
        tri = V[:, F[face]]                                                  # (K, M, 3 corners, 3)
        pts = np.einsum("kmcd,mc->kmd", tri, w)                              # (K, M, 3)
        return pts.astype(np.float32), self.stride


@dataclass
class MovingObstacle:
    """Points of one obstacle in its own frame, a trajectory, and when it exists."""

    name: str
    kind: str                                  # "person", "car", "forklift", "box"
    frames: np.ndarray                         # (K, M, 3) float32 local points (K = 1 for rigid)
    trajectory: Trajectory
    stride: float = 0.0                        # metres per pose cycle (people); 0 = rigid
    active: tuple[float, float] = (-np.inf, np.inf)
    footprint: tuple[float, float] = (0.5, 0.5)   # (length, width) in its frame, for planners/tests

    def __post_init__(self) -> None:
        f = np.asarray(self.frames, dtype=np.float32)
        self.frames = f[None] if f.ndim == 2 else f

    def is_active(self, t: float) -> bool:
        return self.active[0] <= t < self.active[1]

    def pose_at(self, t: float) -> tuple[np.ndarray, float, float]:
        pos, yaw, s = self.trajectory.pose_at(t)
        return pos[0], float(yaw[0]), float(s[0])

    def points_at(self, t: float) -> np.ndarray:
        """World points (M, 3) float32 at time ``t`` (regardless of ``active``)."""
        pos, yaw, s = self.pose_at(t)
        K = len(self.frames)
        k = int(np.floor((s / self.stride) * K)) % K if (self.stride > 0 and K > 1) else 0
        c, sn = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]], dtype=np.float32)
        out = self.frames[k] @ R.T                                            # (M, 3)
        out += np.array([pos[0], pos[1], self.trajectory.z], dtype=np.float32)
        return out


def rigid_obstacle(name: str, kind: str, parts: list, trajectory: Trajectory, density: float,
                   rng: np.random.Generator, size=None, active=(-np.inf, np.inf)) -> MovingObstacle:
    """Obstacle from local parts ``(shape, center, size)`` (see ``furniture``)."""
    prims = [Primitive(sh, c, s) for sh, c, s in parts]
    pts = sample_primitives(prims, density, rng)
    fp = (float(size[0]), float(size[1])) if size is not None else (float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1])))
    return MovingObstacle(name, kind, pts, trajectory, 0.0, active, fp)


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


def person(name: str, trajectory: Trajectory, sampler: PersonSampler, rng,
           active=(-np.inf, np.inf)) -> MovingObstacle:
    frames, stride = sampler.frames(rng)
    return MovingObstacle(name, "person", frames, trajectory, stride, active, (0.35, 0.5))


@dataclass
class DynamicScene:
    """Static scene cloud plus moving obstacles, sampled at ``rate`` Hz."""

    static_points: np.ndarray                                   # (N, 3) float32
    obstacles: Sequence[MovingObstacle] = field(default_factory=list)
    rate: float = 30.0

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

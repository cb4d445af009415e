"""People in scenarios: the procedural walk along an obstacle trajectory, as body-surface points.

The scenario presets (:mod:`demos_ros.core.world.scenarios`) say where a
person goes (a :class:`~demos_ros.core.world.dynamic.Trajectory`) and take
the body from a factory passed in; :class:`Pedestrians` is that factory for
walking SMPL-X bodies.  For each trajectory, once:

1. measure the body's :class:`Skeleton` (mean shape unless ``betas``);
2. walk the trajectory with :func:`~demos_ros.core.procedural.walk.walk_track`
   from a standing start at its first waypoint, at its speed (capped at
   :func:`~demos_ros.core.procedural.walk.max_speed`), the first foot drawn
   from ``rng``, and solve the legs by IK -- the motion of the training
   data; a trajectory shorter than :data:`MIN_WALK` (a single waypoint
   included) is a standing body facing its first direction (or ``yaw``);
3. pose the body model on every frame and sample ``density`` points per m^2
   of its surface (faces drawn by area on the first frame, fixed barycentric
   coordinates, so each point stays on its spot of the skin).

The result is a :class:`Pedestrian`: points ``(F, M, 3)`` at ``fps``.  The
walk starts from rest, speeds up over its first steps and slows down over
its last ones (on a short path its mean speed stays below the trajectory's),
so its frames are shifted in time (by whole frames) until the walker passes
the middle of the path when the constant-speed trajectory does (the
scenarios time their encounters there).
Before its first frame the person stands at the start, after its last one at
the end.  Per stream frame :meth:`Pedestrian.points_at` only blends two stored
frames.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import torch

from demos_ros.core.constants import FPS
from demos_ros.core import polyline
from demos_ros.core.body.model import BodyModel, BodyParams
from demos_ros.core.body.parts import part_vertex_ids
from demos_ros.core.procedural.config import MotionConfig
from demos_ros.core.procedural.pose import solve_track, to_smplx_body_pose
from demos_ros.core.procedural.skeleton import Skeleton
from demos_ros.core.procedural.stand import stand_at, standing_frame
from demos_ros.core.procedural.track import Track
from demos_ros.core.procedural.walk import walk_track
from demos_ros.core.world.dynamic import Trajectory

#: m, trajectories shorter than this are a standing person (the walk needs a path)
MIN_WALK = 0.05
#: frames per body-model pass
CHUNK = 120


class PedestrianError(ValueError):
    """A trajectory a person cannot walk (e.g. a looping one)."""


@dataclass(frozen=True)
class Pedestrian:
    """Surface points of one person, frame ``k`` at scenario time ``t0 + k / fps``."""

    points: np.ndarray     # (F, M, 3) float32 world surface points
    t0: float              # s, scenario time of frame 0
    fps: float             # frames per second of ``points``

    def __post_init__(self) -> None:
        self.points.setflags(write=False)   # points_at hands out views of it

    def points_at(self, t: float) -> np.ndarray:
        """World points (M, 3) float32 at scenario time ``t`` (held before the first / after the last frame).

        Between frames the two neighbours are blended; a time on a frame
        (within 1e-6 of a frame interval) returns that stored frame itself, as
        a read-only view (no copy on the stream's path).
        """
        F = len(self.points)
        u = min(max((float(t) - self.t0) * self.fps, 0.0), F - 1.0)
        k = int(round(u))
        if abs(u - k) < 1e-6:
            return self.points[k]
        k = int(u)
        w = np.float32(u - k)
        return self.points[k] + w * (self.points[k + 1] - self.points[k])


class Pedestrians:
    """Makes the walking body of a scenario person (a ``PersonFactory`` of :mod:`...world.dynamic`).

    ``model`` is the body model, ``cfg`` the procedural motion settings,
    ``density`` the surface points per m^2 (the world's ``dynamic.density``
    for the same look as other obstacles), ``betas`` (num_betas,) the shape
    (None = mean).
    """

    def __init__(self, model: BodyModel, cfg: MotionConfig = MotionConfig(), density: float = 400.0,
                 betas: Optional[np.ndarray] = None):
        if density <= 0:
            raise ValueError(f"pedestrians: density must be > 0 points per m^2, got {density}")
        self.model, self.cfg, self.density = model, cfg, float(density)
        b = np.zeros(model.num_betas) if betas is None else np.asarray(betas, dtype=np.float64).reshape(-1)
        self.skeleton = Skeleton.from_model(model, b, part_vertex_ids(model))

    def __call__(self, trajectory: Trajectory, rng: np.random.Generator) -> Pedestrian:
        track, t0 = person_track(self.skeleton, self.cfg, trajectory, rng)
        return Pedestrian(surface_points(self.model, self.skeleton, track, self.density, rng), t0, FPS)


def person_track(sk: Skeleton, cfg: MotionConfig, trajectory: Trajectory, rng: np.random.Generator) -> tuple[Track, float]:
    """The motion of a person following ``trajectory``: (track, scenario time of its frame 0).

    Frame ``k`` of the track is at ``t0 + k / FPS``, ``t0`` a multiple of
    ``1 / FPS`` (a stream at that rate meets stored frames); frame 0 is
    the standing start.  See the module docstring for the timing.
    """
    if trajectory.loop:
        raise PedestrianError("a walking person cannot loop its trajectory (it would jump back to the start); "
                              "give it the path it walks, once")
    w = trajectory.waypoints                                                  # (P, 2)
    L = trajectory.length
    if L > 0:
        d = polyline.tangent_at(w, [0.0])[0]                                  # (2,) first direction
        yaw0 = float(np.arctan2(d[1], d[0]))
    else:
        yaw0 = float(trajectory.yaw)
    start = stand_at(sk, w[0], yaw0, trajectory.z)
    if L < MIN_WALK:
        return standing_frame(sk, cfg, start), 0.0
    walk, _ = walk_track(sk, cfg, start, w, np.full(len(w), float(trajectory.z)), trajectory.speed,
                         first_foot=int(rng.integers(2)))
    track = Track.concat([standing_frame(sk, cfg, start), walk])
    mid = polyline.point_at(w, [0.5 * L])[0]                                  # (2,)
    k_mid = int(np.argmin(np.linalg.norm(track.t[:, :2] - mid, axis=1)))
    t0 = trajectory.start_time + 0.5 * L / trajectory.speed - k_mid / FPS
    return track, round(t0 * FPS) / FPS                               # on the frame grid


def surface_points(model: BodyModel, sk: Skeleton, track: Track, density: float,
                   rng: np.random.Generator) -> np.ndarray:
    """(F, M, 3) float32 points on the posed body of every track frame, ``density`` per m^2 of skin."""
    local, _ = solve_track(track, sk)
    body_pose = to_smplx_body_pose(local)                                     # (F, 21, 3)
    F = len(track)
    faces = np.asarray(model.faces)                                           # (Fc, 3)
    out = None
    with torch.no_grad():
        for a in range(0, F, CHUNK):
            b = min(a + CHUNK, F)
            V = model(BodyParams(t=track.t[a:b], r=track.R[a:b], betas=np.tile(sk.betas, (b - a, 1)),
                                 body_pose=body_pose[a:b])).vertices.numpy().astype(np.float64)  # (B, V, 3)
            if out is None:
                face, bary = _sample_faces(V[0], faces, density, rng)
                out = np.empty((F, len(face), 3), np.float32)
            tri = V[:, faces[face]]                                           # (B, M, 3 corners, 3)
            out[a:b] = np.einsum("bmcd,mc->bmd", tri, bary)
    return out


def _sample_faces(V: np.ndarray, faces: np.ndarray, density: float,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Faces (M,) drawn by area on the mesh ``V (V, 3)`` and barycentric weights (M, 3)."""
    a, b, c = (V[faces[:, i]] for i in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)              # (Fc,)
    n = int(rng.poisson(area.sum() * density))
    face = rng.choice(len(faces), size=n, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
    return face, np.stack([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)

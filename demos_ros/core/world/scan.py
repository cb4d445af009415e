"""Point clouds sampled from a scene mesh like a scan.

Points are spread uniformly over the surface (``density`` points per m^2 of
exposed surface), faces hidden inside or against another solid (the floor
under a wall, a chair leg's foot) are dropped, and with ``occlusion`` only
points visible from one sensor position are kept: a ray from the sensor to
the point must not hit anything more than ``occlusion_tolerance`` before it,
so the far sides of objects have no points.  Gaussian sensor noise is added
last.  Deterministic for a given ``seed``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demos_ros.core.world.config import ScanConfig
from demos_ros.core.world.geometry import primitive_aabb, primitive_sdf
from demos_ros.core.world.mesh import SceneMesh, face_areas_normals, primitive_mesh, scene_mesh
from demos_ros.core.world.scene import Primitive, Scene

#: Points this far off a face are tested for lying inside another solid.
HIDDEN_FACE_PROBE = 0.002


@dataclass(frozen=True)
class ScanResult:
    """A scan: points (N, 3) float32 and the id of the object each came from (N,)."""

    points: np.ndarray
    object_ids: np.ndarray


def sample_surface(mesh: SceneMesh, density: float, rng: np.random.Generator):
    """Uniform surface samples: points (N, 3), face normals (N, 3), face index (N,)."""
    areas, normals = face_areas_normals(mesh.vertices, mesh.faces)
    n = int(rng.poisson(areas.sum() * density))
    face = rng.choice(len(areas), size=n, p=areas / areas.sum())
    r1 = np.sqrt(rng.random(n))
    r2 = rng.random(n)
    a, b, c = (mesh.vertices[mesh.faces[face, i]] for i in range(3))   # (N, 3) each
    pts = (1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b + (r1 * r2)[:, None] * c
    return pts, normals[face], face


def hidden_mask(prims: list[Primitive], points: np.ndarray, normals: np.ndarray,
                face_prim: np.ndarray) -> np.ndarray:
    """(N,) True where a surface point's outside neighbourhood is inside another primitive."""
    probe = points + HIDDEN_FACE_PROBE * normals
    hidden = np.zeros(len(points), dtype=bool)
    for k, prim in enumerate(prims):
        lo, hi = primitive_aabb(prim)
        cand = np.flatnonzero(np.all((probe >= lo) & (probe <= hi), axis=1) & (face_prim != k))
        if cand.size:
            hidden[cand[primitive_sdf(probe[cand], prim) < 0.0]] = True
    return hidden


def visible_mask(mesh: SceneMesh, points: np.ndarray, sensor, tolerance: float) -> np.ndarray:
    """(N,) True where the straight line from ``sensor`` reaches the point unblocked."""
    import open3d as o3d

    rc = o3d.t.geometry.RaycastingScene()
    rc.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                     o3d.core.Tensor(mesh.faces.astype(np.uint32)))
    s = np.asarray(sensor, dtype=np.float64)
    d = points - s                                                   # (N, 3), t = 1 at the point
    length = np.linalg.norm(d, axis=1)
    rays = np.concatenate([np.broadcast_to(s, d.shape), d], axis=1).astype(np.float32)   # (N, 6)
    t_hit = rc.cast_rays(o3d.core.Tensor(rays), nthreads=1)["t_hit"].numpy()
    return t_hit >= 1.0 - tolerance / np.maximum(length, 1e-9)


def sample_scan(scene: Scene, cfg: ScanConfig = ScanConfig(), seed: int = 0, sensor=None,
                occlusion: bool | None = None, mesh: SceneMesh | None = None) -> ScanResult:
    """Scan-like cloud of ``scene``; ``sensor`` defaults to ``scene.sensor``,
    ``occlusion`` to ``cfg.occlusion``."""
    rng = np.random.default_rng(seed)
    mesh = scene_mesh(scene) if mesh is None else mesh
    pts, nrm, face = sample_surface(mesh, cfg.density, rng)
    keep = ~hidden_mask(scene.primitives(), pts, nrm, mesh.face_primitive[face])
    keep &= pts[:, 2] >= -0.01                          # nothing is scanned below the ground
    pts, face = pts[keep], face[keep]
    if cfg.occlusion if occlusion is None else occlusion:
        vis = visible_mask(mesh, pts, scene.sensor if sensor is None else sensor, cfg.occlusion_tolerance)
        pts, face = pts[vis], face[vis]
    if cfg.noise > 0:
        pts = pts + rng.normal(0.0, cfg.noise, size=pts.shape)
    return ScanResult(np.ascontiguousarray(pts, dtype=np.float32), mesh.face_object[face])


def scan_points(scene: Scene, cfg: ScanConfig = ScanConfig(), seed: int = 0, **kwargs) -> np.ndarray:
    """Like :func:`sample_scan` but only the points (N, 3) float32."""
    return sample_scan(scene, cfg, seed, **kwargs).points


def sample_primitives(prims: list[Primitive], density: float, rng: np.random.Generator) -> np.ndarray:
    """Exposed-surface samples (N, 3) float32 of a set of primitives (hidden faces dropped)."""
    verts, faces, fprim = [], [], []
    off = 0
    for k, p in enumerate(prims):
        v, f = primitive_mesh(p)
        verts.append(v)
        faces.append(f + off)
        fprim.append(np.full(len(f), k))
        off += len(v)
    mesh = SceneMesh(np.vstack(verts), np.vstack(faces), np.concatenate(fprim), np.concatenate(fprim))
    pts, nrm, face = sample_surface(mesh, density, rng)
    keep = ~hidden_mask(prims, pts, nrm, mesh.face_primitive[face])
    return np.ascontiguousarray(pts[keep], dtype=np.float32)

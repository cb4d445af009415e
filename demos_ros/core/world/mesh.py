"""Triangle meshes of scenes, one closed mesh per primitive.

Faces are wound counter-clockwise seen from outside (outward normals).
A scene mesh keeps, for every face, the index of its primitive and the id of
its object, so signed distances can be computed per closed solid and scans
can be labelled.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demos_ros.core.world.geometry import yaw_matrix
from demos_ros.core.world.scene import Primitive, Scene

# Unit cube corners (8, 3) and its 12 outward-facing triangles.
_CUBE_V = np.array(
    [[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=np.float64) * 0.5
_CUBE_F = np.array(
    [[0, 2, 1], [0, 3, 2],      # bottom (-z)
     [4, 5, 6], [4, 6, 7],      # top (+z)
     [0, 1, 5], [0, 5, 4],      # -y
     [2, 3, 7], [2, 7, 6],      # +y
     [1, 2, 6], [1, 6, 5],      # +x
     [3, 0, 4], [3, 4, 7]],     # -x
    dtype=np.int64)

CYLINDER_SEGMENTS = 20


def primitive_mesh(prim: Primitive, segments: int = CYLINDER_SEGMENTS) -> tuple[np.ndarray, np.ndarray]:
    """Closed mesh of one primitive: vertices (V, 3) float64, faces (F, 3) int64."""
    if prim.shape == "box":
        v = (_CUBE_V * np.asarray(prim.size)) @ yaw_matrix(prim.yaw).T + np.asarray(prim.center)
        return v, _CUBE_F.copy()
    n = segments
    r, h = 0.5 * prim.size[0], prim.size[2]
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)               # (n, 2)
    bottom = np.column_stack([ring, np.full(n, -h / 2)])
    top = np.column_stack([ring, np.full(n, h / 2)])
    v = np.vstack([bottom, top, [[0, 0, -h / 2]], [[0, 0, h / 2]]]) + np.asarray(prim.center)
    i = np.arange(n)
    j = (i + 1) % n
    cb, ct = 2 * n, 2 * n + 1
    faces = np.concatenate([
        np.stack([i, j + n, i + n], axis=1), np.stack([i, j, j + n], axis=1),   # side
        np.stack([np.full(n, cb), j, i], axis=1),                               # bottom
        np.stack([np.full(n, ct), i + n, j + n], axis=1),                       # top
    ])
    return v, faces.astype(np.int64)


@dataclass(frozen=True)
class SceneMesh:
    """Triangle soup of a scene with per-face provenance.

    vertices (V, 3) float64, faces (F, 3) int64, face_primitive (F,) index
    into ``scene.primitives()``, face_object (F,) object id.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_primitive: np.ndarray
    face_object: np.ndarray

    def primitive_submesh(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Closed mesh (vertices, faces) of primitive ``index``."""
        f = self.faces[self.face_primitive == index]
        used, inv = np.unique(f, return_inverse=True)
        return self.vertices[used], inv.reshape(-1, 3)

    def to_open3d(self):
        """Legacy ``open3d.geometry.TriangleMesh`` of the whole scene."""
        import open3d as o3d

        m = o3d.geometry.TriangleMesh(
            o3d.utility.Vector3dVector(self.vertices), o3d.utility.Vector3iVector(self.faces.astype(np.int32)))
        m.compute_vertex_normals()
        return m


def scene_mesh(scene: Scene) -> SceneMesh:
    """Mesh every primitive of ``scene`` (one closed mesh each)."""
    verts, faces, fprim, fobj = [], [], [], []
    offset = 0
    k = 0
    for obj in scene.objects:
        for prim in obj.parts:
            v, f = primitive_mesh(prim)
            verts.append(v)
            faces.append(f + offset)
            fprim.append(np.full(len(f), k, dtype=np.int64))
            fobj.append(np.full(len(f), obj.id, dtype=np.int64))
            offset += len(v)
            k += 1
    return SceneMesh(np.vstack(verts), np.vstack(faces), np.concatenate(fprim), np.concatenate(fobj))


def face_areas_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Areas (F,) and unit outward normals (F, 3) of triangles."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))          # (F, 3) each
    cr = np.cross(b - a, c - a)
    norm = np.linalg.norm(cr, axis=1)
    return 0.5 * norm, cr / np.maximum(norm, 1e-12)[:, None]

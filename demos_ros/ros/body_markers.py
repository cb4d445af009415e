"""Synthesised bodies as RViz markers and as a surface cloud other robots' sensors can see.

* :class:`BodySurface` skins two fixed vertex subsets of the body model for B
  bodies of one :class:`~demos_ros.core.synthesis.synthesiser.SynthesisFrame`:
  ``points`` farthest-point vertices (the ``body_points`` PointCloud2) and a
  decimated mesh (vertex clustering of the full SMPL-X mesh onto a
  farthest-point subset, built once: faces are remapped onto the cluster
  vertices, degenerate and repeated ones dropped).
* :func:`body_markers` makes the MarkerArray of one tick: per body ``i`` the
  skeleton (namespace ``skeleton``, id i, LINE_LIST, each joint to its
  SMPL-X parent), the goal (``goal``, SPHERE at the goal pelvis position,
  green active, blue reached, red refused; deleted while there is none), the
  state text (``state``, TEXT_VIEW_FACING 0.35 m above the head) and, on the
  ticks that carry it, the mesh (``mesh``, TRIANGLE_LIST) of the bodies named
  in ``mesh_bodies`` (a mesh is ~3.7 k points per body: a node sends one
  body's per tick).  The MarkerArray comes serialised, written from the numpy
  arrays (:mod:`demos_ros.ros.cdr`): as Point objects a mesh took ~10 ms to
  build and as much for rclpy to convert.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import torch
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

from demos_ros.core import rotations
from demos_ros.core.body.joints import PARENTS
from demos_ros.core.body.model import BodyModel, smplx_to_world
from demos_ros.core.body.skinning import SkinningTables, farthest_point_subset, skin
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.body_joints import BodyJoints
from demos_ros.core.synthesis.synthesiser import GoalStatus, SynthesisFrame
from demos_ros.ros.cdr import marker_array, write_marker

__all__ = ["BodySurface", "decimate_by_clustering", "body_markers", "BONES"]

#: (54, 2) joint pairs of the skeleton: every joint with its parent.
BONES = np.array([(j, p) for j, p in enumerate(PARENTS) if p >= 0], np.int64)

_GOAL_COLOURS = {GoalStatus.ACTIVE: (0.1, 0.8, 0.2), GoalStatus.REACHED: (0.2, 0.4, 1.0),
                 GoalStatus.REFUSED: (0.9, 0.1, 0.1), GoalStatus.NONE: (0.5, 0.5, 0.5)}


def decimate_by_clustering(vertices: np.ndarray, faces: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Faces (F', 3) indexing ``keep`` (C,): every vertex (V, 3) moved to its nearest kept vertex.

    Triangles that collapse (two corners in one cluster) and repeats are dropped.
    """
    centres = vertices[keep]                                                   # (C, 3)
    d = ((vertices[:, None, :] - centres[None]) ** 2).sum(-1)                  # (V, C)
    cluster = np.argmin(d, axis=1)                                             # (V,) index into keep
    f = cluster[faces]                                                         # (F, 3)
    ok = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    f = f[ok]
    key = np.sort(f, axis=1)                                                   # (F', 3) orientation-free
    _, first = np.unique(key, axis=0, return_index=True)
    return f[np.sort(first)]


@dataclass(frozen=True)
class BodySurface:
    """Skinning tables of the body-points subset and of the decimated mesh's vertices."""

    joints_of: BodyJoints
    point_tables: SkinningTables     # (S,) vertices of body_points
    mesh_tables: SkinningTables      # (C,) vertices of the decimated mesh
    mesh_faces: np.ndarray           # (F', 3) int64 into the mesh vertices

    @classmethod
    def build(cls, body_model: BodyModel, joints_of: BodyJoints, points: int, triangles: int) -> "BodySurface":
        """``points`` surface points; a mesh of about ``triangles`` triangles (a closed mesh has F ≈ 2 V)."""
        rest, _ = body_model.rest_template()                                   # (V, 3)
        keep = farthest_point_subset(body_model, max(4, triangles // 2))
        faces = decimate_by_clustering(rest, body_model.faces, keep)
        return cls(joints_of, SkinningTables.from_body_model(body_model, farthest_point_subset(body_model, points)),
                   SkinningTables.from_body_model(body_model, keep), faces)

    @torch.no_grad()
    def _world(self, tables: SkinningTables, frame: SynthesisFrame) -> np.ndarray:
        pose = np.concatenate([frame.latent, frame.hand], 1)                   # (B, 56) θp ⊕ θh
        rot = self.joints_of.rotations(pose)                                   # (B, 55, 3, 3)
        J, V = skin(tables, torch.as_tensor(frame.betas, dtype=torch.float32), rot)   # SMPL-X frame
        R = rotations.rot6d_to_matrix(torch.as_tensor(frame.r6, dtype=torch.float32))  # (B, 3, 3)
        return smplx_to_world(V, J[:, 0], R, torch.as_tensor(frame.t, dtype=torch.float32)).numpy()

    def points(self, frame: SynthesisFrame) -> np.ndarray:
        """(B, S, 3) float32 world surface points of every body."""
        return self._world(self.point_tables, frame)

    def mesh(self, frame: SynthesisFrame) -> np.ndarray:
        """(B, C, 3) float32 world vertices of the decimated mesh of every body."""
        return self._world(self.mesh_tables, frame)


def body_markers(header: Header, frame: SynthesisFrame, body_ids: Sequence[str],
                 mesh: Optional[np.ndarray] = None, mesh_faces: Optional[np.ndarray] = None,
                 mesh_bodies: Optional[Sequence[int]] = None) -> bytes:
    """The MarkerArray of one tick (see the module docstring), serialised (:mod:`demos_ros.ros.cdr`:
    ``Publisher.publish`` takes it as it is, ``rclpy.serialization.deserialize_message`` reads it back);
    ``mesh`` (B, C, 3) with its faces, or None; the mesh markers of ``mesh_bodies`` only (default: every body)."""
    B = len(body_ids)
    meshed = set(range(B) if mesh_bodies is None else mesh_bodies) if mesh is not None and mesh_faces is not None \
        else set()
    stamp, frame_id = header.stamp, header.frame_id
    w = marker_array(3 * B + len(meshed & set(range(B))))
    joints = np.asarray(frame.joints, np.float64)                               # (B, J, 3)
    for b, body_id in enumerate(body_ids):
        write_marker(w, stamp, frame_id, "skeleton", b, Marker.LINE_LIST, Marker.ADD, scale=(0.02, 0.0, 0.0),
                     color=(1.0, 0.6, 0.1, 1.0), points=joints[b][BONES.reshape(-1)])   # (2 * 54, 3); x: line width
        status = frame.goal_status[b]
        if np.isfinite(frame.goal_t[b]).all():
            write_marker(w, stamp, frame_id, "goal", b, Marker.SPHERE, Marker.ADD, position=frame.goal_t[b],
                         scale=(0.25, 0.25, 0.25), color=(*_GOAL_COLOURS[status], 0.8))
        else:
            write_marker(w, stamp, frame_id, "goal", b, 0, Marker.DELETE)
        text = f"{body_id}: {AnchorState(int(frame.state[b])).name.lower()}, goal {status.name.lower()}"
        head = float(joints[b, :, 2].max())
        write_marker(w, stamp, frame_id, "state", b, Marker.TEXT_VIEW_FACING, Marker.ADD,
                     position=(frame.t[b, 0], frame.t[b, 1], head + 0.35), scale=(0.0, 0.0, 0.15),  # z: text height
                     color=(1.0, 1.0, 1.0, 1.0), text=text)
        if b in meshed:
            write_marker(w, stamp, frame_id, "mesh", b, Marker.TRIANGLE_LIST, Marker.ADD, scale=(1.0, 1.0, 1.0),
                         color=(0.75, 0.7, 0.65, 1.0), points=mesh[b][mesh_faces.reshape(-1)])   # (3 F', 3)
    return w.bytes()

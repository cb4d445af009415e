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
  in ``mesh_bodies`` (a mesh is ~3.7 k Point messages per body, ~10 ms each
  to build and as much to serialise: a node sends one body's per tick).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
import torch
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from demos_ros.core import rotations
from demos_ros.core.body.joints import PARENTS
from demos_ros.core.body.model import BodyModel, smplx_to_world
from demos_ros.core.body.skinning import SkinningTables, farthest_point_subset, skin
from demos_ros.core.constants import AnchorState
from demos_ros.core.synthesis.body_joints import BodyJoints
from demos_ros.core.synthesis.synthesiser import GoalStatus, SynthesisFrame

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


def _points(xyz: np.ndarray) -> list[Point]:
    return [Point(x=x, y=y, z=z) for x, y, z in np.asarray(xyz, np.float64).tolist()]


def _marker(header: Header, ns: str, i: int, kind: int, rgb: Sequence[float], alpha: float = 1.0) -> Marker:
    m = Marker(header=header, ns=ns, id=i, type=kind, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.color = ColorRGBA(r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=alpha)
    return m


def body_markers(header: Header, frame: SynthesisFrame, body_ids: Sequence[str],
                 mesh: Optional[np.ndarray] = None, mesh_faces: Optional[np.ndarray] = None,
                 mesh_bodies: Optional[Sequence[int]] = None) -> MarkerArray:
    """The MarkerArray of one tick (see the module docstring); ``mesh`` (B, C, 3) with its faces, or None;
    the mesh markers of ``mesh_bodies`` only (default: every body)."""
    out = MarkerArray()
    meshed = set(range(len(body_ids)) if mesh_bodies is None else mesh_bodies)
    for b, body_id in enumerate(body_ids):
        skel = _marker(header, "skeleton", b, Marker.LINE_LIST, (1.0, 0.6, 0.1))
        skel.scale.x = 0.02                                                    # line width, m
        skel.points = _points(frame.joints[b][BONES.reshape(-1)])              # (2 * 54, 3)
        out.markers.append(skel)
        status = frame.goal_status[b]
        if np.isfinite(frame.goal_t[b]).all():
            goal = _marker(header, "goal", b, Marker.SPHERE, _GOAL_COLOURS[status], 0.8)
            goal.pose.position.x, goal.pose.position.y, goal.pose.position.z = (float(v) for v in frame.goal_t[b])
            goal.scale.x = goal.scale.y = goal.scale.z = 0.25
        else:
            goal = Marker(header=header, ns="goal", id=b, action=Marker.DELETE)
        out.markers.append(goal)
        text = _marker(header, "state", b, Marker.TEXT_VIEW_FACING, (1.0, 1.0, 1.0))
        head = frame.joints[b, :, 2].max()
        text.pose.position.x, text.pose.position.y = float(frame.t[b, 0]), float(frame.t[b, 1])
        text.pose.position.z = float(head) + 0.35
        text.scale.z = 0.15                                                    # text height, m
        text.text = f"{body_id}: {AnchorState(int(frame.state[b])).name.lower()}, goal {status.name.lower()}"
        out.markers.append(text)
        if mesh is not None and mesh_faces is not None and b in meshed:
            tri = _marker(header, "mesh", b, Marker.TRIANGLE_LIST, (0.75, 0.7, 0.65))
            tri.scale.x = tri.scale.y = tri.scale.z = 1.0
            tri.points = _points(mesh[b][mesh_faces.reshape(-1)])              # (3 F', 3)
            out.markers.append(tri)
    return out
